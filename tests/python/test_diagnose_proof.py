"""The reduced proof of the mismatch diagnosis (benchmarks/bench_diagnose.py --profile ci):
real LIGGGHTS drags of a shortened calibration box, concealed effects, diagnosed blind.

Targets of the issue, at CI scale (3 effects, 2 null recordings): the right effect named for
at least 2 of 3, no wrong name, no effect claimed on the null recordings, the fit better than the baseline on
held-out packings for each effect named right, and at least two parameters within 25 % of
the truth. The full proof (5 effects, 10 nulls) is
docs/diagnosis_proof.md."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.driver, pytest.mark.slow]


def test_reduced_proof_meets_the_targets(tmp_path, ci_diagnose_cache):
    p = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bench_diagnose.py"), "--profile", "ci",
                        "--out", str(tmp_path), "--cache", str(ci_diagnose_cache), "--jobs", "2"],
                       capture_output=True, text=True, timeout=2400)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    rows = json.loads((tmp_path / "proof.json").read_text())
    nulls = [r for r in rows if r["truth"] == "none"]
    cases = [r for r in rows if r["truth"] != "none"]
    assert len(nulls) == 2 and len(cases) == 3
    assert all(r["diagnosis"] in ("none", "unidentified") for r in nulls), [r["diagnosis"] for r in nulls]
    # never a wrong name: a recording with an effect is named right, or not named
    assert all(r["diagnosis"] in (r["truth"], "none", "unidentified") for r in cases), \
        [(r["truth"], r["diagnosis"]) for r in cases]
    right = [r for r in cases if r["diagnosis"] == r["truth"]]
    assert len(right) >= 2, [(r["truth"], r["diagnosis"]) for r in cases]
    for r in right:
        assert r["chi2_after"] < r["chi2_before"], r["recording"]
    # recovery within 25 % for at least two of the three (measured with the present method:
    # pulley 21 %, ramp 20 %, the 40 Hz low-pass unidentified; docs/diagnosis_proof.md)
    recovered = [r for r in right if r["rel_error"] is not None and r["rel_error"] <= 0.25]
    assert len(recovered) >= 2, [(r["truth"], r["rel_error"]) for r in right]
    assert (tmp_path / "diagnoses" / cases[0]["recording"] / "report.md").exists()
