#!/usr/bin/env python3
"""Would more held-out packings separate two close candidates? The spread of the gate's margin.

    .venv/bin/python benchmarks/gate_spread.py --recording NAME=CSV[=CONCEALED] [--recording ...]
        --cache DIR [--prepared DIR] [--setup calibration --set wire_guide=0]
        --work DIR [--out FILE]

Each recording is diagnosed again (`intruder-diagnose`, its held-out reruns read back from a
warm cache) with the claim gate's judge watched. At the gate's last look, for its candidate
against each competitor rerun beside it (intruder.diagnosis.gate.competitors):

- the margin: the recording's position s on the axis between the two held-out means
  (gate.Metric.position; +1 at the candidate, -1 at the competitor), its jackknife standard error
  over the h held-out packings (leave one packing out) and its t = s / se;
- the gate's own lead test: the paired t of log(d_competitor / d_candidate);
- for each, the held-out packings n at which the measured lead would pass the look's
  critical value t_crit(alpha, n - 1), the packings' scatter as measured (t growing as
  sqrt(n / h)); `-` where the lead points the other way. At the look's own level: a budget
  of more looks would have to test each at a lower one (Pocock's), so these are lower bounds.

A call whose margin fails at 8 packings and would pass at 10 is one that a third look could
decide; one that needs 40 is not decided by the load cell at any budget the gate affords.
"""
from __future__ import annotations

import argparse
import json
import math
import pickle
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np

from intruder.diagnosis import gate, stats
from intruder.tables import markdown

MAX_PACKINGS = 200  # the search for the packings a lead needs stops here (reported as > this)

COLUMNS = [
    "recording",
    "concealed",
    "diagnosed",
    "candidate",
    "held-out packings",
    "competitor",
    "position",
    "its jackknife se",
    "t of the position",
    "lead t (the gate's)",
    "bar",
    "packings for the position's t",
    "packings for the lead's t",
    "margin passed",
]


def needed(t: float, h: int, alpha: float) -> str:
    """The held-out packings at which a lead of t on h packings would pass at `alpha`."""
    if not (np.isfinite(t) and t > 0):
        return "-"
    for n in range(2, MAX_PACKINGS + 1):
        if t * math.sqrt(n / h) > stats.t_critical(alpha, n - 1):
            return str(n)
    return f"> {MAX_PACKINGS}"


def jackknife(m: gate.Metric, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """The position of the recording (`m`'s, :class:`intruder.diagnosis.gate.Metric`) between
    the rows `a` (+1) and `b` (-1) and its jackknife standard error over the packings (NaN when
    a leave-one-out set does not tell the two apart)."""
    m = m.restrict(a, b)
    s = m.position(a, b)
    h = len(a)
    loo = np.array([m.position(np.delete(a, i, 0), np.delete(b, i, 0)) for i in range(h)])
    if h < 3 or not np.all(np.isfinite(loo)):
        return s, math.nan
    return s, float(math.sqrt((h - 1) / h * np.sum((loo - loo.mean()) ** 2)))


def watch(dump: Path, argv: list[str]) -> int:
    """Run one diagnosis with gate.judge watched; every call's arrays pickled to `dump`."""
    from intruder.diagnosis.diagnose import main

    plain, calls = gate.judge, []

    def judge(r, sd, before, after, rivals, loo, alpha=gate.LOOK_ALPHA):
        out = plain(r, sd, before, after, rivals, loo, alpha)
        calls.append(
            {"r": r, "sd": sd, "after": after, "rivals": dict(rivals), "loo": loo, "alpha": alpha}
        )
        return out

    gate.judge = judge
    try:
        return main(argv)
    finally:
        dump.write_bytes(pickle.dumps(calls))


def rows_of(name: str, concealed: str, calls: list[dict], diagnosis: dict) -> list[list[str]]:
    """The table's rows for one recording (`diagnosis`: its diagnosis.json): the single
    effect's call of its last look (the calls judged on the most packings; the first of them,
    a pair's call after it being judged against the single)."""
    single_rec = (diagnosis.get("gate") or {}).get("single") or {}
    head = [name, concealed, diagnosis["diagnosis"], single_rec.get("effect", "-")]
    if not calls:
        return [head + ["-"] * (len(COLUMNS) - len(head))]
    h = max(len(c["after"]) for c in calls)
    last = [c for c in calls if len(c["after"]) == h]
    single = last[0]  # the single effect is judged first at each look
    m = gate.metric(single["r"], single["sd"], single["loo"])
    out = []
    for rival, rows in single["rivals"].items():
        pair = m.restrict(single["after"], rows)
        s, se = jackknife(pair, single["after"], rows)
        t_pos = s / se if np.isfinite(se) and se > 0 else math.nan
        lead = stats.paired_improvement(
            pair.distances(rows), pair.distances(single["after"]), single["alpha"]
        )
        out.append(
            head
            + [
                str(h),
                rival,
                f"{s:.2f}",
                f"{se:.2f}" if np.isfinite(se) else "-",
                f"{t_pos:.2f}" if np.isfinite(t_pos) else "-",
                f"{lead['t']:.2f}",
                f"{stats.t_critical(single['alpha'], h - 1):.2f}",
                needed(t_pos, h, single["alpha"]) if s >= gate.MARGIN else "-",
                needed(lead["t"], h, single["alpha"]),
                "yes" if (s >= gate.MARGIN and lead["significant"]) else "no",
            ]
        )
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--watch"]:
        return watch(Path(argv[1]), argv[2:])
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--recording",
        action="append",
        required=True,
        help="NAME=CSV or NAME=CSV=CONCEALED (what the recording hides, for the table; repeat)",
    )
    p.add_argument("--cache", type=Path, required=True)
    p.add_argument("--prepared", type=Path)
    p.add_argument("--setup", default="calibration")
    p.add_argument("--set", action="append", default=["wire_guide=0"], dest="sets")
    p.add_argument("--work", type=Path, required=True)
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)
    table, methods = [], set()
    for item in a.recording:
        name, sep, rest = item.partition("=")
        csv, _, concealed = rest.partition("=")
        if not sep or not Path(csv).is_file():
            p.error(f"--recording {item!r}: give NAME=CSV[=CONCEALED], the CSV an existing file")
        work = a.work / name.replace("/", "_")
        work.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, __file__, "--watch", str(work / "judge.pkl"), csv]
        cmd += ["--out", str(work / "diag"), "--setup", a.setup, "--jobs", "1"]
        cmd += [x for s in a.sets for x in ("--set", s)] + ["--cache", str(a.cache)]
        cmd += ["--prepared", str(a.prepared)] if a.prepared else []
        with open(work / "log", "w") as log:
            rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
        if rc != 0:
            print(f"gate_spread: {name}: the diagnosis failed (exit {rc}): {work / 'log'}")
            return 1
        diagnosis = json.loads((work / "diag" / "diagnosis.json").read_text())
        calls = pickle.loads((work / "judge.pkl").read_bytes())
        methods.add(diagnosis.get("method_hash") or "not recorded")
        table += rows_of(name, concealed or "-", calls, diagnosis)
        print(f"gate_spread: {name}: {diagnosis['diagnosis']}", flush=True)
    text = "\n".join(
        [
            "# The spread of the gate's margin: would more held-out packings decide?",
            "",
            "Regenerate with:",
            "",
            "```sh",
            "benchmarks/gate_spread.py " + shlex.join(argv),
            "```",
            "",
            __doc__.split("\n\n", 2)[2].strip(),
            "",
            "Diagnosed by the method "
            + ", ".join(f"`{m}`" for m in sorted(methods))
            + " (intruder.diagnosis.method_hash).",
            "",
            markdown(table, columns=COLUMNS),
            "",
        ]
    )
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
