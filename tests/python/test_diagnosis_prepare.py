"""intruder.diagnosis.prepare: a set-up's fingerprints made once, then read by any diagnosis from a
cache it never writes; the same plan as a SLURM array, task by task."""
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import effects as fx
from intruder.diagnosis import prepare
from intruder.diagnosis import simulator as simmod
from intruder.diagnosis.simulator import CacheError, Simulator

EFFECTS = [fx.EFFECTS[n] for n in ("drag_ramp", "pulley_friction", "intruder_diameter")]
BASE = {"K": 20000.0, "V": 1.0, "rho": 2650.0}


@pytest.fixture
def fake_runs(monkeypatch):
    """LIGGGHTS replaced by a recorder of the runs asked for; a drag whose variables hold
    `fail` fails (as run_stage reports a failed run)."""
    calls, fail = [], {}

    def run_stage(stage, folder, variables):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        calls.append((stage, folder, dict(variables)))
        bad = any(str(variables.get(k)) == str(v) for k, v in fail.items())
        if stage == "settle":
            (folder / "packing.restart").write_text("packing")
        elif not bad:
            t = np.linspace(0, 1, 11)
            pd.DataFrame({"time_s": t, "tension_N": t, "tether_x_m": t, "intruder_x_m": t}).to_csv(
                folder / "series.csv", index=False
            )
        meta = {
            "status": "failed" if bad else "ok",
            "stage": stage,
            "error": "jammed" if bad else None,
        }
        (folder / "meta.json").write_text(json.dumps(meta))
        return meta

    monkeypatch.setattr(simmod, "run_stage", run_stage)
    return calls, fail


def snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*")}


def test_the_plan_is_the_baseline_and_every_deck_fingerprint_on_the_first_three_packings():
    jobs = prepare.plan(EFFECTS, BASE, packings=8)
    assert jobs[:8] == [(p, {}) for p in range(8)]
    fp = jobs[8:]
    ramps = sorted(v["ramp"] for p, v in fp if "ramp" in v)
    assert ramps == [0.05] * 3 + [0.15] * 3 + [0.4] * 3  # magnitudes, then the prior's edge
    sizes = sorted(v["d_intr_ratio"] for p, v in fp if "d_intr_ratio" in v)
    assert sizes == [0.6] * 3 + [0.8] * 3 + [1.4] * 3 + [2.0] * 3
    assert all(v.get("prepare") == "d_intr_ratio" for p, v in fp if "d_intr_ratio" in v)
    assert {p for p, _ in fp} == {0, 1, 2} and len(
        fp
    ) == 21  # the pulley, a chain effect, needs no drag


def test_a_prepared_cache_serves_every_diagnosis_read_only(tmp_path, fake_runs):
    calls, fail = fake_runs
    fail["ramp"] = 0.4  # the prior's edge jams the bed
    shared = tmp_path / "prepared"
    sim = Simulator(shared, "calibration", {"wire_guide": "0"}, log=lambda *a: None, model="m")
    jobs = prepare.plan(EFFECTS, sim.base_settings(), packings=8)
    m = prepare.prepare(sim, jobs, EFFECTS, 8, log=lambda *a: None)
    assert m["runs"] == len(jobs) and m["failed"] == [
        "drag_ramp 0.4 p0",
        "drag_ramp 0.4 p1",
        "drag_ramp 0.4 p2",
    ]
    assert prepare.check_prepared(sim, shared)["model_hash"] == "m"
    settles = [c for c in calls if c[0] == "settle"]
    assert (
        len(settles) == 8 + 12
    )  # the baseline packings, and the intruder's four diameters on three
    before = snapshot(shared)
    os.chmod(
        shared, stat.S_IRUSR | stat.S_IXUSR
    )  # read-only (root would ignore it: the snapshot decides)
    try:
        calls.clear()
        other = Simulator(
            tmp_path / "own",
            "calibration",
            {"wire_guide": "0"},
            log=lambda *a: None,
            model="m",
            shared=[shared],
        )
        got = other.drags([j for j in jobs if j[1].get("ramp") != 0.4])
        assert len(got) == len(jobs) - 3 and calls == [] and other.ran == 0  # nothing run again
        assert other.cached(0, {}) and other.finished_drag(0, {}).is_relative_to(shared)
        # what the prepared set-up lacks runs in the diagnosis's own cache
        other.drags([(9, {})])
        assert [c[1].relative_to(tmp_path / "own").parts[1:3] for c in calls] == [
            ("packings", "p009"),
            ("drags", "baseline"),
        ]
        assert snapshot(shared) == before
    finally:
        os.chmod(shared, stat.S_IRWXU)
    # another set-up, or another model: not prepared, and said what the cache holds
    with pytest.raises(
        ValueError,
        match=r"not prepared for setup calibration \{'wire_guide': '1'\}.*holds calibration",
    ):
        prepare.check_prepared(
            Simulator(tmp_path / "x", "calibration", {"wire_guide": "1"}, model="m"), shared
        )
    # a baseline drag that fails is no prepared set-up: it raises
    fail["ramp"], fail["setup"] = None, "calibration"
    with pytest.raises(CacheError):
        prepare.prepare(
            Simulator(tmp_path / "y", "calibration", {}, log=lambda *a: None, model="m"),
            [(0, {})],
            EFFECTS,
            8,
            log=lambda *a: None,
        )


@pytest.mark.driver
def test_the_slurm_array_has_one_task_per_run_and_a_task_runs_its_run_only(tmp_path, fake_runs):
    calls, _ = fake_runs
    cache = tmp_path / "cache"
    argv = [
        "--setup",
        "calibration",
        "--set",
        "wire_guide=0",
        "--cache",
        str(cache),
        "--packings",
        "8",
        "--effects",
        "drag_ramp,pulley_friction",
    ]
    assert prepare.main(argv + ["--slurm", "--time", "1:00:00"]) == 0
    script = (cache / "slurm" / "prepare.sh").read_text()
    jobs = prepare.plan([fx.EFFECTS["drag_ramp"], fx.EFFECTS["pulley_friction"]], BASE, 8)
    assert f"#SBATCH --array=0-{len(jobs) - 1}\n" in script and "#SBATCH --time=1:00:00" in script
    task = script.strip().splitlines()[-1]
    assert task.startswith(
        f"exec {sys.executable} -m intruder.diagnosis prepare --setup calibration --set wire_guide=0"
    )
    assert task.endswith("--jobs 1 --task $SLURM_ARRAY_TASK_ID") and calls == []
    # task 9: the first fingerprint drag (the ramp at 0.05 s on packing 0), its packing settled first
    assert prepare.main(argv + ["--task", "9"]) == 0
    assert [(c[0], c[2].get("ramp")) for c in calls] == [("settle", None), ("drag", 0.05)]
    assert prepare.main(argv + ["--task", str(len(jobs))]) == 2
    # the script is a shell script bash reads
    assert subprocess.run(["bash", "-n", str(cache / "slurm" / "prepare.sh")]).returncode == 0
