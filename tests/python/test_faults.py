"""Faults a cluster brings, injected into a running study: a file system that fills up, a
folder made read-only mid-run, a hang-up under nohup and under setsid, and a packing cut
short that a manifest still lists as finished.

Each test checks three things: the message names the cause; nothing half-written is ever
accepted (no manifest entry, no run folder under its own name); and a resume completes the
study with every result equal, byte for byte, to an undisturbed run's (the reference: the
same quick programme, run once for the module, on one rank).
"""
from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from intruder.files import sha256
from intruder.seeds import packing_seeds
from intruder.stage import run_stage
from intruder.study import runner as study
from test_hostile import (
    DRIVER,
    POSTPROC,
    PY,
    TINY,
    _alive,
    _processes_in,
    _running_pid,
    _start,
    _study_cmd,
    _wait_for,
    batch,
)

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not DRIVER.exists(), reason="build/liggghts-intruder not built"),
]
needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="mounts a file system (root only)")


def results(root: Path) -> dict:
    """Every run's outputs but meta.json (wall times, PIDs): run key -> {file: SHA-256}."""
    return {
        r.key: {n: sha256(root / r.key / n) for n in study.outputs(r) if n != "meta.json"}
        for r in study.expand(TINY)
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The undisturbed study: its folder and its results."""
    root = tmp_path_factory.mktemp("reference") / "s"
    s = study.Study(root, TINY)
    with open(root.parent / "run.log", "w") as out:
        assert s.run(out=out) == 0, (root.parent / "run.log").read_text()
    return root, results(root)


def _accepted(root: Path) -> set[str]:
    """What the study counts as finished: its manifest's keys, each with its folder."""
    manifest = study.Study(root).manifest()
    assert all((root / key / "meta.json").exists() for key in manifest), manifest
    return set(manifest)


def _no_half_runs(root: Path) -> None:
    """No run folder under its own name without a manifest entry (a half-written run stays
    under its temporary .pNN.part name)."""
    accepted = _accepted(root)
    named = {str(p.parent.relative_to(root)) for p in root.glob("*/p*/meta.json")}
    assert named <= accepted, named - accepted


def _mount_tmpfs(where: Path, size: str) -> None:
    where.mkdir(exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], check=True)


def _umount(where: Path) -> None:
    subprocess.run(["umount", "-l", str(where)], check=False)


def _fill(folder: Path) -> Path:
    """Fill the file system of `folder` to its last byte; returns the ballast file."""
    ballast = folder / "ballast"
    with open(ballast, "wb", buffering=0) as f:
        for size in (1 << 16, 4096, 512, 1):
            try:
                while True:
                    f.write(b"\0" * size)
            except OSError as e:
                assert e.errno == errno.ENOSPC, e
    return ballast


@needs_root
def test_a_file_system_that_fills_up_during_the_settle_and_the_drags(tmp_path, reference):
    fs = tmp_path / "fs"
    _mount_tmpfs(fs, "320k")  # the settle's log and screen fit, its 245 kB restart file does not
    try:
        root = fs / "s"
        s = study.Study(root, TINY)
        code, text = batch(_study_cmd(root), POSTPROC, tmp_path / "settle.log", timeout=300)
        assert code == 1, text
        assert "Traceback" not in text, text
        # the cause, named: the restart file that could not be written, and the full disk
        assert (
            "ERROR: write_restart" in text and "packing.restart" in text and "bytes free" in text
        ), text
        assert "intruder.study: stopped:" in text, text
        assert _accepted(root) == set() and not (root / "packings" / "p00").exists()
        _no_half_runs(root)

        # room for the settle; the disk then fills before the drags
        subprocess.run(["mount", "-o", "remount,size=16m", str(fs)], check=True)
        proc = _start(root, tmp_path / "drags.log")
        assert _wait_for(lambda: "packings/p00" in s.manifest(), timeout=300), (
            tmp_path / "drags.log"
        ).read_text()
        ballast = _fill(fs)
        assert proc.wait(timeout=300) == 1
        text = (tmp_path / "drags.log").read_text()
        assert "Traceback" not in text, text
        assert "intruder.study: stopped:" in text and "k1000_v1" in text, text
        assert "No space left on device" in text or "bytes free" in text, text
        assert _accepted(root) == {"packings/p00"}
        _no_half_runs(root)

        ballast.unlink()
        with open(tmp_path / "resume.log", "w") as out:
            assert s.run(out=out) == 0, (tmp_path / "resume.log").read_text()
        assert results(root) == reference[1]
    finally:
        _umount(fs)


def _read_only(folder: Path) -> None:
    if os.geteuid() == 0:  # root writes through permission bits: a read-only bind mount
        subprocess.run(["mount", "--bind", str(folder), str(folder)], check=True)
        subprocess.run(["mount", "-o", "remount,bind,ro", str(folder)], check=True)
    else:
        folder.chmod(0o555)


def _writable(folder: Path) -> None:
    if os.geteuid() == 0:
        _umount(folder)
    else:
        folder.chmod(0o755)


def test_a_folder_made_read_only_mid_run(tmp_path, reference):
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    case = root / "k1000_v2"
    case.mkdir()
    proc = _start(root, tmp_path / "run.log")
    try:
        assert _wait_for(
            lambda: _running_pid(root / "packings" / ".p00.part" / "meta.json") is not None
        )
        _read_only(case)  # while the settle runs
        assert proc.wait(timeout=300) == 1
        text = (tmp_path / "run.log").read_text()
        assert "Traceback" not in text, text
        assert f"cannot write {case}/.p00.part" in text, text
        assert "Read-only file system" in text or "Permission denied" in text, text
    finally:
        _writable(case)
    assert _accepted(root) == {"packings/p00", "k1000_v1/p00"}
    _no_half_runs(root)
    with open(tmp_path / "resume.log", "w") as out:
        assert s.run(out=out) == 0, (tmp_path / "resume.log").read_text()
    assert results(root) == reference[1]


def _settle_child(root: Path, log: Path) -> int:
    meta = root / "packings" / ".p00.part" / "meta.json"
    assert _wait_for(lambda: _running_pid(meta) is not None), log.read_text()
    return _running_pid(meta)


def test_under_nohup_a_hang_up_and_ctrl_c_leave_the_study_running(tmp_path, reference):
    """nohup ignores SIGHUP, and a script's background job ignores SIGINT: the runner keeps
    both ignored, and its LIGGGHTS, which inherit them ignored, are not ended either."""
    root = tmp_path / "s"
    study.Study(root, TINY)
    log, pidfile = tmp_path / "run.log", tmp_path / "pid"
    script = 'nohup "$@" > "$LOG" 2>&1 & echo $! > "$PIDFILE"; wait $!'
    env = dict(os.environ, PYTHONPATH=str(POSTPROC), LOG=str(log), PIDFILE=str(pidfile))
    shell = subprocess.Popen(
        ["sh", "-c", script, "sh", *_study_cmd(root)],
        env=env,
        cwd=POSTPROC,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    child = _settle_child(root, log)
    runner = int(pidfile.read_text())
    # the hang-up of the session's terminal, and a Ctrl-C, reach the whole process group: the
    # shell dies of the hang-up, as a login shell does; its nohup'd job does not
    os.killpg(shell.pid, signal.SIGHUP)
    os.killpg(shell.pid, signal.SIGINT)
    shell.wait(timeout=60)
    assert _wait_for(lambda: not _alive(runner), timeout=300), log.read_text()
    text = log.read_text()
    assert "3/3 k1000_v2/p00: ok" in text, text
    assert "interrupted" not in text and "stopped" not in text and "Traceback" not in text, text
    meta = json.loads((root / "packings" / "p00" / "meta.json").read_text())
    assert meta["pid"] == child and meta["status"] == "ok"  # the settle was not ended
    assert results(root) == reference[1]


def test_under_setsid_a_hang_up_stops_the_study_with_a_message_and_it_resumes(tmp_path, reference):
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    log = tmp_path / "run.log"
    env = dict(os.environ, PYTHONPATH=str(POSTPROC))
    with open(log, "wb") as f:
        proc = subprocess.Popen(
            ["setsid", *_study_cmd(root)],
            env=env,
            cwd=POSTPROC,
            stdin=subprocess.DEVNULL,
            stdout=f,
            stderr=subprocess.STDOUT,
        )
    child = _settle_child(root, log)
    os.kill(proc.pid, signal.SIGHUP)
    assert proc.wait(timeout=60) == 128 + signal.SIGHUP
    text = log.read_text()
    assert (
        "intruder.study: stopped: the runner got SIGHUP; every LIGGGHTS run it started was ended, "
        "the study resumes where it stopped"
    ) in text, text
    assert "Traceback" not in text, text
    assert _wait_for(lambda: not _alive(child), timeout=10), f"LIGGGHTS {child} outlived its runner"
    assert _wait_for(lambda: _processes_in(root) == [], timeout=10), _processes_in(root)
    assert _accepted(root) == set()
    _no_half_runs(root)
    with open(tmp_path / "resume.log", "w") as out:
        assert s.run(out=out) == 0, (tmp_path / "resume.log").read_text()
    assert results(root) == reference[1]


def test_a_resume_reads_every_packing_back_and_redoes_a_damaged_one(tmp_path, reference):
    """A packing cut short that the manifest lists as finished with its checksum (what a runner
    that trusted LIGGGHTS' exit status recorded after a full disk): the resume reads it back,
    finds it damaged, settles it again, and the drags follow."""
    root = tmp_path / "s"
    shutil.copytree(reference[0], root)
    restart = root / "packings" / "p00" / "packing.restart"
    restart.write_bytes(restart.read_bytes()[:204800])
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["packings/p00"]["sha256"]["packing.restart"] = sha256(restart)
    for key in [k for k in manifest if not k.startswith("packings/")]:
        del manifest[key]
    (root / "manifest.json").write_text(json.dumps(manifest))
    s = study.Study(root)
    assert s.is_done(study.Run(0))  # the checksums alone say finished
    assert not s.is_done(study.Run(0), verify=True)  # the read-back does not
    assert [r.key for r in s.pending(verify=True)] == [
        "packings/p00",
        "k1000_v1/p00",
        "k1000_v2/p00",
    ]
    with open(tmp_path / "resume.log", "w") as out:
        assert s.run(out=out) == 0, (tmp_path / "resume.log").read_text()
    assert results(root) == reference[1]


def test_a_run_without_progress_is_ended_with_a_message(tmp_path, monkeypatch):
    """The stall watchdog of run_stage: a LIGGGHTS that writes nothing for INTRUDER_STALL_S
    seconds (here: stopped with SIGSTOP, as a rank stuck in a loop or a deadlock looks) is
    ended, and its meta.json says why; a run that writes goes on."""
    monkeypatch.setenv("INTRUDER_STALL_S", "6")
    out = tmp_path / "settle"
    import threading

    stopped = []

    def stop_it():
        assert _wait_for(
            lambda: _running_pid(out / "meta.json") is not None
            and (out / "screen.txt").exists()
            and (out / "screen.txt").stat().st_size > 0
        )
        os.kill(_running_pid(out / "meta.json"), signal.SIGSTOP)
        stopped.append(time.monotonic())

    t0 = time.monotonic()
    stopper = threading.Thread(target=stop_it)
    stopper.start()
    meta = run_stage("settle", out, {**study.SMALL_BED, **packing_seeds(0)})
    stopper.join()
    assert stopped and meta["status"] == "failed"
    assert meta["error"].startswith(
        "no progress: LIGGGHTS wrote nothing to screen.txt or log.liggghts for 6 s"
    ), meta["error"]
    assert 6 <= time.monotonic() - stopped[0] < 60 and time.monotonic() - t0 < 120
    assert not _alive(meta["pid"])


@needs_root
def test_the_report_and_the_diagnosis_on_a_full_disk_name_the_file(tmp_path):
    """No OSError traceback from the other writers either: the report's figures and tables,
    and the diagnosis's cache, on a file system with no byte left."""
    from test_hostile import _valid_recording

    fs = tmp_path / "fs"
    _mount_tmpfs(fs, "1m")
    try:
        (fs / "report").mkdir()
        (fs / "cache").mkdir()
        _fill(fs)
        archive = Path(__file__).resolve().parents[2] / "results" / "study" / "laptop4"
        code, text = batch(
            [
                PY,
                "-m",
                "intruder.paper.report",
                "--archive",
                str(archive),
                "--out",
                str(fs / "report"),
            ],
            POSTPROC,
            tmp_path / "report.log",
            timeout=300,
        )
        assert code == 1 and "Traceback" not in text, text
        assert f"intruder.paper.report: cannot write {fs}/report/" in text, text
        assert "(No space left on device): the file system is full" in text, text
        code, text = batch(
            [
                PY,
                "-m",
                "intruder.diagnosis",
                str(_valid_recording(tmp_path)),
                "--out",
                str(fs / "out"),
                "--cache",
                str(fs / "cache"),
            ],
            POSTPROC,
            tmp_path / "diag.log",
            timeout=300,
        )
        assert code in (1, 2) and "Traceback" not in text, text
        assert f"{fs}/" in text and "No space left on device" in text, text
    finally:
        _umount(fs)
