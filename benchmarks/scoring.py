"""The targets of a blind proof of intruder-diagnose, one definition for both generators
(benchmarks/rig/prove.py, the independent rig; benchmarks/bench_diagnose.py, the own generator).

A proof row is a dict with: ``truth`` (what the recording hides: an effect's name, ``a+b`` for
two at once, ``none``, or a name outside the library: ``kind`` says which), ``kind`` (``null``,
``single``, ``pair`` or ``beyond``), ``strength`` (``plain``, ``subtle`` or ""), ``got`` (the
diagnosis: an effect, a pair, ``none`` or ``unidentified``; ``failed``/``not run`` when it did not
finish), ``shown`` (does the set-up show the hidden effect at its magnitude: the diagnosis's
detectability; None when unknown), ``same`` (the fitted parameter means the truth's: scored),
``error`` (fitted / truth - 1, when scored), ``in_interval`` (the truth within the fitted
value's 90 % interval, when scored), ``bound`` (the fit sat at an edge: a bound), ``chi2``
((before, after) on the held-out packings, when named).

Outcomes: a name is *right* when its physics are the hidden ones (a pair in either order), *partly
right* when it names some of a pair's and nothing else, *wrong* when it names anything not hidden.
``none`` and ``unidentified`` are not names.
"""
from __future__ import annotations

import math

NOT_NAMED = {"none", "unidentified"}
UNFINISHED = {"failed", "not run"}


def outcome(truth: str, got: str) -> str:
    """'right', 'partly', 'wrong', 'not named' or 'unfinished' for a diagnosis `got` of a
    recording hiding `truth`."""
    if got in UNFINISHED:
        return "unfinished"
    if got in NOT_NAMED:
        return "not named"
    named, hidden = set(got.split("+")), set() if truth == "none" else set(truth.split("+"))
    if named == hidden:
        return "right"
    return "partly" if named < hidden else "wrong"


def frac(a: int, b: int) -> str:
    return f"{a} of {b}" + (f" ({100 * a / b:.0f} %)" if b else "")


def targets(rows: list[dict]) -> tuple[list[list[str]], dict]:
    """The targets of issue 34 measured on `rows` (module docstring): the table's rows [target,
    measured, verdict] and the counts behind them."""
    done = [r for r in rows if r["got"] not in UNFINISHED]
    for r in done:
        r["outcome"] = outcome(r["truth"], r["got"])
    plain = [r for r in done if r["kind"] == "single" and r["strength"] == "plain"]
    plain_shown = [r for r in plain if r.get("shown") is not False]
    hard = [
        r
        for r in done
        if r["kind"] in ("pair", "beyond") or (r["kind"] == "single" and r["strength"] == "subtle")
    ]
    nulls = [r for r in done if r["kind"] == "null"]
    intruder = [r for r in done if r["truth"].startswith("intruder_")]
    scored = [
        r for r in done if r["outcome"] == "right" and r.get("same") and r.get("error") is not None
    ]
    with_interval = [r for r in scored if r.get("in_interval") is not None]
    c = {
        "recordings": len(rows),
        "diagnosed": len(done),
        "methods": methods(done),
        "plain": len(plain),
        "plain_right": sum(r["outcome"] == "right" for r in plain),
        "plain_shown": len(plain_shown),
        "plain_shown_right": sum(r["outcome"] == "right" for r in plain_shown),
        "hard": len(hard),
        "hard_wrong": sum(r["outcome"] == "wrong" for r in hard),
        "hard_right": sum(r["outcome"] == "right" for r in hard),
        "nulls": len(nulls),
        "nulls_clean": sum(r["outcome"] == "not named" for r in nulls),
        "wrong": sum(r["outcome"] == "wrong" for r in done),
        "scored": len(scored),
        "within_25": sum(abs(r["error"]) <= 0.25 for r in scored),
        "bounds": sum(bool(r.get("bound")) for r in scored),
        "intervals": len(with_interval),
        "in_interval": sum(bool(r["in_interval"]) for r in with_interval),
        "intruder": len(intruder),
        "intruder_wrong": sum(r["outcome"] == "wrong" for r in intruder),
        "intruder_right": sum(r["outcome"] == "right" for r in intruder),
        "named": sum(r["outcome"] in ("right", "partly", "wrong") for r in done),
        "better": sum(
            r["outcome"] in ("right", "partly", "wrong")
            and r.get("chi2") is not None
            and r["chi2"][1] < r["chi2"][0]
            for r in done
        ),
    }

    def verdict(ok, n):
        return "n/a (none in the set)" if n == 0 else ("**met**" if ok else "**not met**")

    t = [
        [
            "plain magnitudes: right effect named in >= 3 of 4 (of those the set-up shows)",
            f"{frac(c['plain_shown_right'], c['plain_shown'])} ({frac(c['plain_right'], c['plain'])} of all plain)",
            verdict(c["plain_shown_right"] >= 0.75 * c["plain_shown"], c["plain_shown"]),
        ],
        [
            "subtle, paired and out-of-catalogue: a wrong name on <= 10 %",
            f"{frac(c['hard_wrong'], c['hard'])} wrong ({c['hard_right']} right, the rest not named or partly)",
            verdict(c["hard_wrong"] <= 0.10 * c["hard"], c["hard"]),
        ],
        [
            "effect-free: no effect named on >= 95 %",
            frac(c["nulls_clean"], c["nulls"]),
            verdict(c["nulls_clean"] >= 0.95 * c["nulls"], c["nulls"]),
        ],
        [
            "fitted within 25 % where the parameter means the same",
            f"{frac(c['within_25'], c['scored'])} of those named right"
            + (f" ({c['bounds']} of them a bound at the prior's edge)" if c["bounds"] else ""),
            verdict(c["within_25"] == c["scored"], c["scored"]),
        ],
        [
            "90 % intervals hold the truth in about 90 % (at least 80 %)",
            frac(c["in_interval"], c["intervals"]),
            verdict(c["in_interval"] >= 0.8 * c["intervals"], c["intervals"]),
        ],
        [
            "an intruder unlike the model's: named right or unidentified, never another effect",
            f"{c['intruder_right']} right, {c['intruder_wrong']} wrong of {c['intruder']}",
            verdict(c["intruder_wrong"] == 0, c["intruder"]),
        ],
        [
            "(not a target) named effects fit better on held-out packings than the baseline",
            frac(c["better"], c["named"]),
            "",
        ],
    ]
    return t, c


def methods(rows: list[dict]) -> list[str]:
    """The diagnosis methods a proof's rows were made by (their diagnoses' ``method_hash``,
    intruder.diagnosis.method_hash), sorted; "not recorded" for a diagnosis made before the
    method was recorded; a recording not diagnosed (failed, not run) counts none. More than
    one: a resumed proof that mixes methods."""
    return sorted({r.get("method") or "not recorded" for r in rows if r["got"] not in UNFINISHED})


def relative_error(fitted: float | None, truth: float | None) -> float | None:
    if fitted is None or truth is None or not truth or not math.isfinite(fitted):
        return None
    return fitted / truth - 1.0
