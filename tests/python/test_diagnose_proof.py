"""The reduced proof of the mismatch diagnosis (benchmarks/bench_diagnose.py --profile ci):
real LIGGGHTS drags of a shortened calibration box, concealed effects, diagnosed blind, from
the load cell alone and with every channel (the tether's and the intruder's positions, the
intruder's spin).

Targets of the issue, at CI scale (3 effects, 2 null recordings), on each channel set: the
right effect named for at least 2 of 3, no wrong name, no effect claimed on the null
recordings, the fit better than the baseline on held-out packings for each effect named right,
and at least two parameters within 25 % of the truth. The full proofs are the generated tables
of results/diagnosis/."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.driver, pytest.mark.slow]


@pytest.mark.parametrize(
    "channels", [[], ["--positions", "--spin"]], ids=["tension", "every-channel"]
)
def test_reduced_proof_meets_the_targets(tmp_path, ci_diagnose_cache, channels):
    p = subprocess.run(
        [
            sys.executable,
            str(REPO / "benchmarks" / "bench_diagnose.py"),
            "--profile",
            "ci",
            "--out",
            str(tmp_path),
            "--cache",
            str(ci_diagnose_cache),
            "--jobs",
            "2",
            *channels,
        ],
        capture_output=True,
        text=True,
        timeout=2400,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    rows = json.loads((tmp_path / "proof.json").read_text())
    nulls = [r for r in rows if r["truth"] == "none"]
    cases = [r for r in rows if r["truth"] != "none"]
    assert len(nulls) == 2 and len(cases) == 3
    assert all(r["diagnosis"] in ("none", "unidentified") for r in nulls), [
        r["diagnosis"] for r in nulls
    ]
    # never a wrong name: a recording with an effect is named right, or not named
    assert all(r["diagnosis"] in (r["truth"], "none", "unidentified") for r in cases), [
        (r["truth"], r["diagnosis"]) for r in cases
    ]
    right = [r for r in cases if r["diagnosis"] == r["truth"]]
    assert len(right) >= 2, [(r["truth"], r["diagnosis"]) for r in cases]
    for r in right:
        assert r["chi2"][1] < r["chi2"][0], r["recording"]
    recovered = [r for r in right if r.get("error") is not None and abs(r["error"]) <= 0.25]
    assert len(recovered) >= 2, [(r["truth"], r.get("error")) for r in right]
    text = (tmp_path / "proof.md").read_text()
    assert "Regenerate with" in text and "## Targets (issue 34)" in text
    assert (tmp_path / "diagnoses" / cases[0]["recording"] / "report.md").exists()
