"""intruder.study: programme expansion, resume after kill -9, checksums, progress, the ci
profile through to figures and claims. The SLURM path: test_slurm.py."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from intruder.study import runner as study

REPO = Path(__file__).resolve().parents[2]

# the smallest useful programme: one packing of the CI bed, one stiffness, two rates
TINY = {
    "setup": "parametric",
    "rates": [1.0, 2.0],
    "stiffnesses": [1000],
    "packings": 1,
    "variables": {**study.SMALL_BED, "x_stop_d": 3},
}


def test_expand_gives_the_paper_programme():
    r = study.expand(study.PROFILES["paper"])
    assert len(r) == 20 + 8 * 4 * 20  # 20 settles, 640 drags
    assert all(x.is_settle for x in r[:20]) and not any(x.is_settle for x in r[20:])
    assert r[20].key == "k100_v0.25/p00"
    assert len({x.key for x in r}) == len(r)


def test_a_study_refuses_another_programme(tmp_path):
    study.Study(tmp_path / "s", TINY)
    with pytest.raises(ValueError, match="different programme"):
        study.Study(tmp_path / "s", {**TINY, "rates": [4.0]})


@pytest.mark.driver
@pytest.mark.slow
def test_kill_minus_nine_then_resume_loses_nothing_and_reruns_nothing(tmp_path):
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    # the installed package, from a folder outside the checkout
    proc = subprocess.Popen(
        [sys.executable, "-m", "intruder.study", "run", "--study", str(root)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    # wait until the settle is finished and the first drag is under way (in its folder's
    # temporary name, .p00.part), then kill everything
    first_drag = root / "k1000_v1" / ".p00.part" / "meta.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if "packings/p00" in s.manifest() and first_drag.exists():
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail("the study did not reach its first drag")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert json.loads(first_drag.read_text())["status"] == "running"  # killed half-way
    settle_meta = json.loads((root / "packings/p00/meta.json").read_text())

    assert [r.key for r in s.pending()] == ["k1000_v1/p00", "k1000_v2/p00"]
    out = open(tmp_path / "resume.log", "w")
    assert s.run(out=out) == 0
    assert s.pending() == []
    # the settle was not run again; the killed drag was redone from scratch, and renamed
    assert json.loads((root / "packings/p00/meta.json").read_text()) == settle_meta
    assert not first_drag.exists()
    assert json.loads((root / "k1000_v1" / "p00" / "meta.json").read_text())["status"] == "ok"
    # a finished run whose output changed no longer counts as finished
    series = root / "k1000_v2" / "p00" / "series.csv"
    series.write_text(series.read_text() + "0\n")
    assert [r.key for r in s.pending()] == ["k1000_v2/p00"]


def test_a_child_whose_parent_is_gone_before_its_prctl_exits_before_it_execs(tmp_path):
    """PR_SET_PDEATHSIG only covers a parent that dies after the prctl; a child that finds
    itself reparented (here: told its parent is PID 1) exits with 127 before exec, so the
    program never starts; told its real parent, it runs."""
    from intruder import process

    if process._PRCTL is None:
        pytest.skip("no prctl on this system")
    marker = tmp_path / "ran"
    cmd = [sys.executable, "-c", f"open({str(marker)!r}, 'w').write('x')"]
    orphan = subprocess.Popen(cmd, preexec_fn=lambda: process._die_with_parent(1))
    assert orphan.wait() == 127 and not marker.exists()
    child = subprocess.Popen(cmd, preexec_fn=process.preexec())
    assert child.wait() == 0 and marker.exists()


def test_a_lock_released_within_the_grace_is_waited_for_a_held_one_is_named(tmp_path):
    """A runner killed outright can leave its packing's lock held for a moment by a child
    between its fork and its exec (the resume in the kill -9 test above then met "being run by
    another runner"): a lock released within LOCK_GRACE_S is waited for; one held beyond it
    names its holder, after the grace and not before."""
    s = study.Study(tmp_path / "s", TINY)
    lock = s.root / "locks" / "p00.lock"
    lock.parent.mkdir(parents=True)
    hold = (
        "import fcntl, sys, time; f = open(sys.argv[1], 'a+'); fcntl.flock(f, fcntl.LOCK_EX); "
        "f.truncate(0); f.write('pid 4242 on elsewhere'); f.flush(); print('held', flush=True); "
        "time.sleep(float(sys.argv[2]))"
    )

    def holder(seconds: float) -> subprocess.Popen:
        p = subprocess.Popen(
            [sys.executable, "-c", hold, str(lock), str(seconds)], stdout=subprocess.PIPE, text=True
        )
        assert p.stdout.readline().strip() == "held"
        return p

    p = holder(0.5)
    t0 = time.monotonic()
    with s.packing_locks([0]):
        waited = time.monotonic() - t0
    p.wait()
    assert 0.3 < waited < study.LOCK_GRACE_S
    p = holder(study.LOCK_GRACE_S + 3.0)
    t0 = time.monotonic()
    with pytest.raises(study.StudyError, match=r"being run by another runner \(pid 4242 on"):
        with s.packing_locks([0]):
            pass
    assert time.monotonic() - t0 >= study.LOCK_GRACE_S
    p.kill()
    p.wait()


@pytest.mark.driver
@pytest.mark.slow
def test_ci_profile_runs_and_reports(tmp_path):
    """The `ci` profile end to end: 1 settle + 4 drags, then every figure and the claims table."""
    from intruder.paper import report

    s = study.Study(tmp_path / "ci", study.PROFILES["ci"])
    assert s.run(out=open(tmp_path / "progress.log", "w")) == 0
    assert report.main(["--study", str(s.root), "--out", str(tmp_path / "report")]) == 0
    for name in ("fig6_cases", "fig7_froude_solid_fraction", "fig8_maxima", "fig9_work"):
        for ext in ("png", "pdf"):
            assert (tmp_path / "report" / f"{name}.{ext}").stat().st_size > 1000
    table = (tmp_path / "report" / "claims.md").read_text()
    assert table.count("| 4.") >= 20
    measures = __import__("pandas").read_csv(tmp_path / "report" / "measures.csv")
    assert len(measures) == 4
    # the energy reading's share of the work is a share: within [0, 1]
    assert measures["w_bulk_fraction"].between(0, 1).all()
    # archived again from the run folders, every drag's measures are the report's
    from intruder import archive

    again = study.Study(s.root, archive=tmp_path / "archive")
    assert again.rearchive(out=open(os.devnull, "w")) == 5  # 1 settle + 4 drags
    archived = archive.study_measures(tmp_path / "archive").set_index(["K", "V"]).sort_index()
    direct = measures.set_index(["K", "V"]).sort_index()
    for col in (
        "mean_tension_N",
        "max_tension_N",
        "stick_count",
        "traverse_time_s",
        "w_bulk_fraction",
    ):
        assert archived[col].to_numpy() == pytest.approx(
            direct[col].to_numpy(), rel=1e-12, nan_ok=True
        ), col
    # the report from the study file (intruder-study export) says what the archive's says,
    # but for the packings' statements (the file holds drags only)
    from intruder.paper import claims, evidence
    from intruder.study import export

    export.export(tmp_path / "ci.nc", archive_dir=tmp_path / "archive")
    from_file = claims.evaluate(evidence.evidence(tmp_path / "ci.nc")[0]).set_index("key")
    from_archive = claims.evaluate(evidence.evidence(tmp_path / "archive")[0]).set_index("key")
    drags_only = [k for k in from_file.index if not k.startswith("setup-")]
    assert (from_file.loc[drags_only, "ours"] == from_archive.loc[drags_only, "ours"]).all()
    assert (from_file.loc[drags_only, "verdict"] == from_archive.loc[drags_only, "verdict"]).all()


@pytest.mark.driver
@pytest.mark.slow
def test_the_drags_of_a_failed_packing_are_not_started(tmp_path):
    # settle_max 0.02 s: the bed cannot settle, settle.in stops with an error
    s = study.Study(
        tmp_path / "s", {**TINY, "variables": {**TINY["variables"], "settle_max": 0.02}}
    )
    log = tmp_path / "progress.log"
    assert s.run(out=open(log, "w")) == 3  # the settle and its two drags
    text = log.read_text()
    assert "did not settle" in text
    assert text.count("not started: packing p00 failed") == 2
    assert not (s.root / "k1000_v1").exists()
    assert s.manifest() == {}


def test_eta_weighs_drags_by_their_simulated_time():
    # drags cost 10 s per nominal second (1/V), settles 100 s: the ETA is then exact
    fin = [
        (study.Run(0), 100.0),
        (study.Run(0, 1000.0, 1.0), 10.0),
        (study.Run(0, 1000.0, 0.5), 20.0),
    ]
    rest = [study.Run(1), study.Run(0, 1000.0, 0.25), study.Run(0, 1000.0, 32.0)]
    assert study.eta_seconds(fin, rest) == pytest.approx(100.0 + 40.0 + 10.0 / 32)


def test_eta_takes_a_drag_at_the_median_of_its_own_case():
    """Measured drags of a case set its estimate whatever 1/V says: the V = 1 case took 10, 30
    and 20 s (median 20), the V = 2 case is unmeasured and goes by the drags' mean cost per
    unit of 1/V ((10 + 30 + 20) / 3 = 20 s per unit: 10 s at V = 2)."""
    fin = [(study.Run(p, 1000.0, 1.0), w) for p, w in ((0, 10.0), (1, 30.0), (2, 20.0))]
    rest = [study.Run(3, 1000.0, 1.0), study.Run(3, 1000.0, 2.0)]
    assert study.eta_seconds(fin, rest) == pytest.approx(20.0 + 10.0)
    # the soft spring's slow drag measured at 3x its share of 1/V does not inflate the stiff one's
    fin = [(study.Run(0, 100.0, 1.0), 300.0), (study.Run(0, 1e5, 1.0), 100.0)]
    assert study.eta_seconds(fin, [study.Run(1, 1e5, 1.0)]) == pytest.approx(100.0)


def _archive_record(archive: Path, key: str, meta: dict) -> None:
    import gzip

    path = archive / f"{key}.json.gz"
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt") as f:
        json.dump({"format": 2, "meta": meta}, f)


def test_progress_starts_from_the_archived_runs_of_the_study(tmp_path, monkeypatch):
    """A study resumed from its archive (a new machine: no run folder, no manifest) has its
    ETA from the start: packing 0 archived (settle 100 s, drags 40 s at V = 1 and 10 s at
    V = 2; 10 s is a quarter of 40 s at half the 1/V), packing 1 to do. Before any run the
    total is 100 + 40 + 10 = 150 run-s (without the archive no estimate exists until a run
    finishes, and then one settle per nominal second: 100 x 1.5). A cut-short archive file is
    skipped, not read as a cost."""
    import io

    archive = tmp_path / "archive"
    _archive_record(archive, "packings/p00", {"stage": "settle", "wall_time_s": 100.0})
    for v, wall in ((1, 40.0), (2, 10.0)):
        summary = {"K_N_per_m": "1000", "V_m_per_s": str(v)}
        _archive_record(
            archive, f"k1000_v{v}/p00", {"stage": "drag", "wall_time_s": wall, "summary": summary}
        )
    (archive / "k1000_v1" / "p01.json.gz").write_bytes(b"\x1f\x8b cut short")
    s = study.Study(tmp_path / "s", {**TINY, "packings": 2}, archive)
    walls = {"packings/p01": 120.0, "k1000_v1/p01": 44.0, "k1000_v2/p01": 12.0}

    def fake_execute(run, ranks=1, launcher="mpirun", driver=None):
        s._update_manifest(run.key, {"status": "ok", "sha256": {}})
        return {"status": "ok", "wall_time_s": walls[run.key]}

    monkeypatch.setattr(s, "execute", fake_execute)
    assert [r.key for r in s.pending()] == list(walls)
    out = io.StringIO()
    assert s.run(out=out, jobs=1) == 0
    text = out.getvalue().replace("\r", "\n")
    assert "0/150 run-s" in text  # before any run: the archive's settle and both cases
    assert "120/170 run-s" in text  # the settle took 120 s; the drags still 40 + 10
    assert "164/174 run-s" in text  # V = 1 took 44 s; V = 2 at its archived 10 s
    assert "176/176 run-s" in text


def _timed_study(tmp_path, monkeypatch, walls: dict) -> study.Study:
    """TINY with every run 'finished' at once, reporting the wall time `walls[run.key]`."""
    s = study.Study(tmp_path / "s", TINY)

    def fake_execute(run, ranks=1, launcher="mpirun", driver=None):
        s._update_manifest(run.key, {"status": "ok", "sha256": {}})
        return {"status": "ok", "wall_time_s": walls[run.key]}

    monkeypatch.setattr(s, "execute", fake_execute)
    return s


def test_progress_bar_counts_run_seconds_with_the_weighted_estimate_as_total(tmp_path, monkeypatch):
    """The tqdm bar's total is the finished runs' wall time plus eta_seconds for the rest: after
    a settle of 100 s the drags at V = 1 and 2 m/s are estimated at 100 s per nominal second
    (100 + 50), after the V = 1 drag took 10 s the other is 10 s x 1/2."""
    import io

    s = _timed_study(
        tmp_path, monkeypatch, {"packings/p00": 100.0, "k1000_v1/p00": 10.0, "k1000_v2/p00": 5.0}
    )
    out = io.StringIO()
    assert s.run(out=out) == 0
    text = out.getvalue().replace("\r", "\n")
    assert "100/250 run-s" in text  # settle done: 100 s + 100 x (1/1 + 1/2)
    assert "110/115 run-s" in text  # V = 1 done in 10 s: the V = 2 drag costs 10 x 1/2
    assert "115/115 run-s" in text and "3/3 runs" in text
    assert "1/3 packings/p00: ok" in text


def test_a_run_longer_than_its_estimate_does_not_push_the_bar_past_its_total(tmp_path, monkeypatch):
    """After a settle of 10 s the V = 1 drag is estimated at 10 s and takes 15.2. Counted
    before the total was raised, the bar stood at 25.2 of 25 (within tqdm's half unit of
    slack, and a step as large as any before, so tqdm redraws it) and tqdm warned that it
    clamps the bar (TqdmWarning, seen in a resumed study's output). The total is raised first,
    to 25.2 + 7.6 for the V = 2 drag, and the bar ends at 33 of 33."""
    import io
    import warnings
    from tqdm import TqdmWarning

    s = _timed_study(
        tmp_path, monkeypatch, {"packings/p00": 10.0, "k1000_v1/p00": 15.2, "k1000_v2/p00": 7.6}
    )
    out = io.StringIO()
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        assert s.run(out=out, jobs=1) == 0
    assert not [w for w in seen if issubclass(w.category, TqdmWarning)], [
        str(w.message) for w in seen
    ]
    assert "33/33 run-s" in out.getvalue().replace("\r", "\n")


def test_packings_are_run_one_after_another(tmp_path, monkeypatch):
    """A packing's drags start as soon as its settle is done, before the next packing is
    settled: an interrupted study leaves whole packings, not a few drags of every one."""
    s = study.Study(tmp_path / "s", {**TINY, "packings": 3})
    order = []

    def fake_execute(run, ranks=1, launcher="mpirun", driver=None):
        order.append(run.key)
        s._update_manifest(run.key, {"status": "ok", "sha256": {n: "" for n in study.outputs(run)}})
        return {"status": "ok", "wall_time_s": 1.0}

    monkeypatch.setattr(s, "execute", fake_execute)
    monkeypatch.setattr(
        s, "is_done", lambda run, manifest=None, verify=False: run.key in (manifest or s.manifest())
    )
    assert s.run(out=open(tmp_path / "log", "w"), jobs=1) == 0
    assert order == [
        "packings/p00",
        "k1000_v1/p00",
        "k1000_v2/p00",
        "packings/p01",
        "k1000_v1/p01",
        "k1000_v2/p01",
        "packings/p02",
        "k1000_v1/p02",
        "k1000_v2/p02",
    ]


def test_drag_variables_reach_the_drags_only():
    s_vars = {**TINY, "drag_variables": {"dump_every": 4}}
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        s = study.Study(Path(d) / "s", s_vars)
        assert "dump_every" not in s.variables(study.Run(0))
        assert s.variables(study.Run(0, 1000.0, 1.0))["dump_every"] == 4


def _finished_settle(s: study.Study, packing: int) -> Path:
    """A settle of `s` recorded as finished, with the variables s gives it (no LIGGGHTS)."""
    run = study.Run(packing)
    folder = s.root / run.key
    folder.mkdir(parents=True)
    for name, text in (
        ("packing.restart", f"restart {packing}\n"),
        ("packing.restart.in", "x\n"),
        ("settle.txt", "grains = 10\n"),
    ):
        (folder / name).write_text(text)
    variables = {k: str(v) for k, v in s.variables(run).items()}
    variables.update(inputs="/somewhere/inputs", out=str(folder))
    (folder / "meta.json").write_text(
        json.dumps({"status": "ok", "stage": "settle", "variables": variables})
    )
    s._update_manifest(
        run.key,
        {"status": "ok", "sha256": {n: study.sha256(folder / n) for n in study.outputs(run)}},
    )
    return folder


def test_a_study_adopts_the_packings_of_the_same_settle_only(tmp_path):
    donor = study.Study(tmp_path / "donor", {**TINY, "packings": 2})
    for p in (0, 1):
        _finished_settle(donor, p)
    # the same settle (its drags dump frames): both packings taken over, byte for byte
    same = study.Study(
        tmp_path / "same", {**TINY, "packings": 2, "drag_variables": {"dump_every": 4}}
    )
    assert same.adopt_packings(donor.root, out=open(os.devnull, "w")) == [0, 1]
    for p in (0, 1):
        key = study.Run(p).key
        assert study.sha256(same.root / key / "packing.restart") == study.sha256(
            donor.root / key / "packing.restart"
        )
        assert same.is_done(study.Run(p))
    assert [r.key for r in same.pending()] == [
        r.key for r in study.expand(same.programme) if not r.is_settle
    ]
    # another settle (a longer settle_max) is another bed: nothing taken
    other = study.Study(
        tmp_path / "other",
        {**TINY, "packings": 2, "variables": {**TINY["variables"], "settle_max": 8}},
    )
    assert other.adopt_packings(donor.root, out=open(os.devnull, "w")) == []
    assert not (other.root / "packings").exists()
