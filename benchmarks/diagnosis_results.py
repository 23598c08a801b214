#!/usr/bin/env python3
"""The proofs of intruder-diagnose in one table: every generator and channel set.

    .venv/bin/python benchmarks/diagnosis_results.py --proof runs/rig/proof-tension ...
        --out results/diagnosis/README.md

Reads each proof's counts (the ``summary.json`` that benchmarks/rig/prove.py and
benchmarks/bench_diagnose.py write into their OUT folder, and with ``--results FILE`` beside the
table as FILE with ``.json``: the counts behind the targets of benchmarks/scoring.py) and writes
one row per proof, with links to the proofs' own tables in the same folder
(``<generator>-<channels>.md``) and to the other result files there. ``--proof`` takes either:
a proof's OUT folder, or its committed counts, so that the table is regenerated from
``results/diagnosis/`` alone:

    .venv/bin/python benchmarks/diagnosis_results.py --proof results/diagnosis/rig-tension.json ...
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from intruder.diagnosis import method_hash
from intruder.tables import markdown

FILES = {
    "fit_coverage.md": "coverage of the 90 % intervals on recordings of known truth (the own generator)",
    "cost.md": "the cost of a prepared set-up and of a diagnosis cold and warm",
    "identifiability.md": "how far each effect moves the features, and which effects move them alike",
    "gate_spread.md": "the spread of the gate's margin on its narrow calls: would more held-out packings decide",
}


def frac(a: int, b: int) -> str:
    return f"{a}/{b}" if b else "-"


def method_words(methods: list[str] | None, present: str) -> str:
    """A proof's method cell: its diagnoses' method hashes, **earlier** when any is not the
    present code's (benchmarks/scoring.py methods)."""
    got = methods or ["not recorded"]
    words = ", ".join(f"`{m}`" if m != "not recorded" else m for m in got)
    return words if got == [present] else f"{words} (**earlier**)"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--proof",
        type=Path,
        action="append",
        required=True,
        help="a proof's OUT folder, or its counts (<generator>-<channels>.json), repeatable; "
        "its table is expected as <generator>-<channels>.md beside --out",
    )
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    present = method_hash()
    rows = []
    for d in a.proof:
        s = json.loads((d if d.suffix == ".json" else d / "summary.json").read_text())
        name = f"{s['generator']}-{s['channels']}.md"
        rows.append(
            [
                f"[{s['generator']}]({name})",
                f"{s.get('profile', '?')}, {s.get('recordings', '?')}",
                s["channels"],
                frac(s["plain_shown_right"], s["plain_shown"]),
                frac(s["plain_right"], s["plain"]),
                frac(s["hard_wrong"], s["hard"]),
                frac(s["wrong"], s["diagnosed"]),
                frac(s["nulls_clean"], s["nulls"]),
                frac(s["within_25"], s["scored"]),
                frac(s["in_interval"], s["intervals"]),
                frac(s["intruder_wrong"], s["intruder"]),
                method_words(s.get("methods"), present),
            ]
        )
    command = " ".join(
        [
            "benchmarks/diagnosis_results.py",
            *[x for d in a.proof for x in ("--proof", str(d))],
            "--out",
            str(a.out),
        ]
    )
    here = a.out.parent
    others = [f"- [{f}]({f}): {what}" for f, what in FILES.items() if (here / f).exists()]
    text = "\n".join(
        [
            "# intruder-diagnose: what it achieves, measured",
            "",
            "Regenerate with:",
            "",
            "```sh",
            command,
            "```",
            "",
            "Blind proofs on recordings the diagnosis has never seen: the own generator "
            "(benchmarks/bench_diagnose.py: the model's decks on packings the diagnosis never uses, its own "
            "recording chain and sensors) and the independent rig (benchmarks/rig/: stock LIGGGHTS, its own pour, "
            "sizes, spring, measuring chain and noise; docs/rig.md). Targets of issue 34, one definition for "
            "both (benchmarks/scoring.py): plain effects named right >= 3 of 4 of those the set-up shows; wrong "
            "names <= 10 % of the subtle, paired and out-of-catalogue recordings; effect-free recordings >= 95 % "
            "clean; fitted values within 25 %; 90 % intervals holding the truth in about 90 %; an intruder unlike "
            "the model's named right or unidentified.",
            "",
            *markdown(
                rows,
                columns=[
                    "generator",
                    "profile, recordings",
                    "channels",
                    "plain right (shown)",
                    "plain right (all)",
                    "wrong: subtle, pairs, beyond",
                    "wrong: all",
                    "nulls clean",
                    "within 25 %",
                    "truth in 90 % interval",
                    "intruder: wrong",
                    "method",
                ],
            ).splitlines(),
            "",
            "Profiles: `ci` is the reduced proof the test suite runs (the model's 0.6 m box, a few recordings: "
            "too few for the targets' proportions to be measured); `full` and `beyond` are the proofs the "
            "targets are set for.",
            "",
            f"Method: the hash of the diagnosis's code that made the proof's diagnoses "
            f"(intruder.diagnosis.method_hash; the present code's is `{present}`); **earlier** marks "
            "a proof made by another method, which the present one has not been proved against; "
            "`not recorded`, diagnoses made before the method was recorded.",
            "",
            "Channels: `tension`, the load cell alone; `positions`, with the tether's and the intruder's positions; "
            "`spin`, with the intruder's spin too. Each proof's table (the targets, the confusion matrix, every "
            "recording) is linked from its row.",
            *([""] + others if others else []),
        ]
    )
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
