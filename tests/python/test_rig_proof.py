"""The reduced independent proof: recordings of the rig of benchmarks/rig/ (stock LIGGGHTS,
its own pour, sizes, spring and measuring chain; docs/rig.md), diagnosed blind against the
model's ci box (0.6 m, the same baseline cache as test_diagnose_proof.py).

The rig's ci profile: two effect-free recordings, a chain compliance and a low-pass at their
plain magnitudes, from the load cell alone and with every channel (the encoders and the
gyroscope). Targets (issue 34 at CI scale): no effect named on an effect-free recording, no wrong
name on any recording, at least one of the two plain effects named, and the chain compliance
(the one whose parameter means the same in rig and model) within 25 % if named."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RIG = REPO / "benchmarks" / "rig"
pytestmark = [pytest.mark.driver, pytest.mark.slow]
SEARCHED = (
    "sensor_lowpass,pulley_friction,drag_ramp,chain_compliance"  # as bench_diagnose's ci profile
)
# the diagnosis's default 12 packings, as bench_diagnose's ci profile (with 8, 4 fit packings: the
# rig's 6.5 Hz low-pass from the load cell alone was fitted at 4.1 Hz and not named)


@pytest.fixture(scope="module")
def rig_ci(tmp_path_factory):
    """The rig's ci recordings, made once for both channel sets."""
    recs = tmp_path_factory.mktemp("rig") / "rig"
    p = subprocess.run(
        [
            sys.executable,
            str(RIG / "make_recordings.py"),
            "--out",
            str(recs),
            "--profile",
            "ci",
            "--jobs",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return recs


@pytest.mark.skipif(shutil.which("liggghts") is None, reason="the rig runs Debian's stock liggghts")
@pytest.mark.parametrize("channels", ["tension", "spin"], ids=["tension", "every-channel"])
def test_rig_ci_recordings_diagnosed_blind(tmp_path, ci_diagnose_cache, rig_ci, channels):
    extra = [
        f"--diagnose-arg={a}" for a in ("--seeds", "12", "--max-seeds", "12", "--effects", SEARCHED)
    ]
    p = subprocess.run(
        [
            sys.executable,
            str(RIG / "prove.py"),
            "--recordings",
            str(rig_ci),
            "--out",
            str(tmp_path / "proof"),
            "--cache",
            str(ci_diagnose_cache),
            "--jobs",
            "2",
            "--channels",
            channels,
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=2400,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    truth = json.loads((rig_ci / "truth" / "manifest.json").read_text())["recordings"]
    got = {
        name: json.loads(
            (tmp_path / "proof" / "diag" / rig_ci.name / name / "diagnosis.json").read_text()
        )
        for name in truth
    }
    not_named = {"none", "unidentified"}
    for name, t in truth.items():
        d = got[name]["diagnosis"]
        if t["effect"] == "none":
            assert d in not_named, (name, d)
        else:
            assert d in not_named | {t["effect"]}, (name, t["effect"], d)  # never a wrong name
    named = [
        n for n, t in truth.items() if t["effect"] != "none" and got[n]["diagnosis"] == t["effect"]
    ]
    assert len(named) >= 1, {n: got[n]["diagnosis"] for n in truth}
    for n in named:
        assert got[n]["fit_after"]["chi2"] < got[n]["fit_before"]["chi2"], n
        if truth[n]["effect"] == "chain_compliance":
            fitted = got[n]["fitted"]["K_over_K_chain"]["value"]
            assert abs(fitted - truth[n]["value"]) <= 0.25 * truth[n]["value"], (
                fitted,
                truth[n]["value"],
            )
        if truth[n]["effect"] == "sensor_lowpass" and got[n].get("variant") == "sensor_lowpass_2nd":
            # the rig's filter is a 2nd-order Butterworth: the same f_c when that variant is fitted
            fitted = got[n]["fitted"]["cutoff_hz"]["value"]
            assert abs(fitted - truth[n]["value"]) <= 0.25 * truth[n]["value"], (
                fitted,
                truth[n]["value"],
            )
    text = (tmp_path / "proof" / "proof.md").read_text()
    assert "confusion" in text.lower() and "## Targets (issue 34)" in text
