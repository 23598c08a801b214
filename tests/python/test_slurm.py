"""The SLURM path of intruder.study: the job array's script (driver, decks, logs, options, a
time limit from the cost model, hand edits kept), a run left on another node by an ended job
attempt, `status` naming the failed runs, and the array end to end on a real SLURM on
localhost (scripts/slurm-localhost.sh): two tasks, one killed with `scancel --signal=KILL`
mid-drag and requeued as if onto another node, then one packing resubmitted."""
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from intruder.files import write_json_atomic
from intruder.process import SLURM_LIVE_STATES, check_run_folder
from intruder.study import runner as study

REPO = Path(__file__).resolve().parents[2]
TINY = {
    "setup": "parametric",
    "rates": [1.0, 2.0],
    "stiffnesses": [1000],
    "packings": 2,
    "variables": {**study.SMALL_BED, "x_stop_d": 3},
}


@pytest.fixture
def driver(tmp_path):
    exe = tmp_path / "prefix" / "bin" / "liggghts-intruder"
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/bin/sh\n")
    exe.chmod(0o755)
    decks = tmp_path / "prefix" / "share" / "liggghts-intruder" / "inputs"
    decks.mkdir(parents=True)
    (decks / "drag.in").write_text("")
    return exe


def _sbatch_lines(script: Path) -> dict:
    return dict(
        line[len("#SBATCH --") :].partition("=")[::2]
        for line in script.read_text().splitlines()
        if line.startswith("#SBATCH --")
    )


def test_the_array_carries_the_driver_its_decks_the_options_and_a_preamble(tmp_path, driver):
    s = study.Study(tmp_path / "paper", study.PROFILES["paper"])
    pre = tmp_path / "site.sh"
    pre.write_text("module load openmpi/4.1\nexport OMP_NUM_THREADS=1\n")
    script, notes = s.write_slurm(
        ranks=4,
        time_limit="12:00:00",
        driver=driver,
        account="grain-lab",
        mem="4G",
        cpus_per_task=2,
        preamble=pre,
        partition="short",
    )
    # the log names the job and the task (a resubmission keeps the old logs) and is appended to
    # (a requeued task adds its attempt)
    assert _sbatch_lines(script) == {
        "job-name": "intruder-paper",
        "array": "0-19",
        "ntasks": "4",
        "cpus-per-task": "2",
        "time": "12:00:00",
        "requeue": "",
        "open-mode": "append",
        "output": f"{s.root}/slurm/task_%A_%a.out",
        "partition": "short",
        "account": "grain-lab",
        "mem": "4G",
    }
    text = script.read_text()
    lines = text.splitlines()
    body = lines[lines.index("set -euo pipefail") :]
    assert body[1:4] == [
        f"# --- preamble ({pre})",
        "module load openmpi/4.1",
        "export OMP_NUM_THREADS=1",
    ]
    assert f"export INTRUDER_DRIVER={driver}" in body
    assert (
        f"export INTRUDER_INPUTS={driver.parent.parent / 'share' / 'liggghts-intruder' / 'inputs'}"
        in body
    )
    run = next(line for line in body if line.startswith("exec "))
    assert (
        f"--study {s.root} --packing $SLURM_ARRAY_TASK_ID --jobs 1 --ranks 4 --launcher srun" in run
    )
    assert "sbatch --array=3,7" in text  # how to resubmit chosen packings
    assert notes == ["time limit 12:00:00: given with --time"]


def test_bad_slurm_options_are_refused_by_name(tmp_path, driver):
    s = study.Study(tmp_path / "s", TINY)
    for kwargs, message in (
        ({"mem": "lots"}, "--mem lots"),
        ({"cpus_per_task": 0}, "--cpus-per-task"),
        ({"time_limit": "two hours"}, "--time two hours"),
        ({"preamble": tmp_path / "none.sh"}, "--preamble"),
    ):
        with pytest.raises(study.StudyError, match=message):
            s.write_slurm(driver=driver, **({"time_limit": "1:00:00"} | kwargs))


def _finished(s: study.Study, walls: dict, ranks: int = 1) -> None:
    write_json_atomic(
        s.root / "manifest.json",
        {
            k: {"status": "ok", "sha256": {}, "wall_time_s": w, "ranks": ranks}
            for k, w in walls.items()
        },
    )


def test_the_time_limit_is_the_cost_models_estimate_times_the_margin(tmp_path, driver):
    """A task = a settle + the drags of one packing. Measured: settle 1000 s, the V = 1 and 2 m/s
    drags 100 s and 50 s, so 100 s per unit of run_weight (1/V): the task is 1000 + 100 x (1 + 1/2)
    = 1150 s, the limit 2 x 1150 s = 38.3 min -> 00:39:00. Measured on 2 ranks, a 1-rank task is
    counted twice as long (01:17:00); a 4-rank one is not counted faster (00:39:00)."""
    s = study.Study(tmp_path / "s", TINY)
    with pytest.raises(study.StudyError, match="no measured cost for this bed"):
        s.write_slurm(driver=driver)
    _finished(s, {"packings/p00": 1000.0, "k1000_v1/p00": 100.0, "k1000_v2/p00": 50.0})
    assert s.task_estimate()[0] == pytest.approx(1150.0)
    script, notes = s.write_slurm(driver=driver)
    assert _sbatch_lines(script)["time"] == "00:39:00"
    assert (
        "2 x the estimate of 19.2 min" in notes[0] and "finished runs of this study (3)" in notes[0]
    )
    assert "# time limit 00:39:00: 2 x the estimate" in script.read_text()
    _finished(s, {"packings/p00": 1000.0, "k1000_v1/p00": 100.0, "k1000_v2/p00": 50.0}, ranks=2)
    assert _sbatch_lines(s.write_slurm(driver=driver, ranks=1)[0])["time"] == "01:17:00"
    assert _sbatch_lines(s.write_slurm(driver=driver, ranks=4)[0])["time"] == "00:39:00"
    _finished(s, {"packings/p00": 1000.0})  # settles only: no drag cost measured
    with pytest.raises(study.StudyError, match="no drag measured yet"):
        s.write_slurm(driver=driver)
    # the paper profile (the decks' default bed) without runs of its own: laptop4's p01, 603 s + 3717 s
    paper = study.Study(tmp_path / "paper", study.PROFILES["paper"])
    assert paper.task_estimate()[0] == pytest.approx(603.0 + 3717.0)
    assert _sbatch_lines(paper.write_slurm(driver=driver)[0])["time"] == "02:24:00"
    # not for another bed (the paper's 25 mm bed): nothing measured applies
    with pytest.raises(study.StudyError, match="no measured cost"):
        study.Study(tmp_path / "paperbed", study.PROFILES["paperbed"]).write_slurm(driver=driver)


def test_rerunning_the_command_rewrites_its_own_script_but_keeps_a_hand_edited_one(
    tmp_path, driver
):
    s = study.Study(tmp_path / "s", TINY)
    script, _ = s.write_slurm(driver=driver, time_limit="1:00:00")
    again, notes = s.write_slurm(driver=driver, time_limit="2:00:00")  # not edited: rewritten
    assert again == script and _sbatch_lines(script)["time"] == "2:00:00" and len(notes) == 1
    script.write_text(script.read_text().replace("--time=2:00:00", "--time=5:00:00"))
    beside, notes = s.write_slurm(driver=driver, time_limit="3:00:00")
    assert beside == script.with_name("array.sh.new")
    assert _sbatch_lines(script)["time"] == "5:00:00" and _sbatch_lines(beside)["time"] == "3:00:00"
    assert "edited by hand" in notes[-1] and str(beside) in notes[-1]
    forced, _ = s.write_slurm(driver=driver, time_limit="4:00:00", force=True)
    assert forced == script and _sbatch_lines(script)["time"] == "4:00:00"


def _left_running(folder: Path, host: str, slurm: dict | None = None) -> None:
    folder.mkdir(parents=True)
    meta = {"status": "running", "pid": 4242, "host": host, "started": "earlier"}
    if slurm:
        meta["slurm"] = slurm
    write_json_atomic(folder / "meta.json", meta)


@pytest.fixture
def fake_squeue(tmp_path, monkeypatch):
    """squeue on PATH answering with the state in the file it returns (empty: not listed)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    answer = tmp_path / "squeue.answer"
    answer.write_text("")
    (bin_dir / "squeue").write_text(f"#!/bin/sh\ncat {answer}\n")
    (bin_dir / "squeue").chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    for k in ("SLURM_JOB_ID", "SLURM_RESTART_COUNT", "SLURM_ARRAY_JOB_ID", "SLURM_ARRAY_TASK_ID"):
        monkeypatch.delenv(k, raising=False)
    return answer


def test_a_run_left_on_another_node_is_cleared_only_when_its_slurm_attempt_is_over(
    tmp_path, monkeypatch, fake_squeue
):
    job = {"job_id": "77", "array_job_id": "70", "array_task_id": "3", "restart_count": 0}
    # outside SLURM, no job recorded: refused, saying what to check and what to do
    _left_running(tmp_path / "a", "node-b")
    with pytest.raises(RuntimeError, match=r"host node-b .*`ps -p 4242`.*`rm -r .*a`"):
        check_run_folder(tmp_path / "a")
    # the same task restarted by SLURM (requeued onto this node): its earlier attempt is over
    _left_running(tmp_path / "b", "node-b", job)
    monkeypatch.setenv("SLURM_JOB_ID", "77")
    monkeypatch.setenv("SLURM_RESTART_COUNT", "1")
    assert "was cleared (SLURM job 77 was restarted (restart 1" in check_run_folder(tmp_path / "b")
    assert not (tmp_path / "b").exists()
    # the same attempt (restart count not larger): it cannot be over
    _left_running(tmp_path / "c", "node-b", {**job, "restart_count": 1})
    with pytest.raises(RuntimeError, match="squeue -j 77"):
        check_run_folder(tmp_path / "c")
    # another job (a resubmission): squeue decides
    monkeypatch.setenv("SLURM_JOB_ID", "91")
    monkeypatch.delenv("SLURM_RESTART_COUNT")
    fake_squeue.write_text("RUNNING\n")
    with pytest.raises(RuntimeError, match="cannot tell whether it is alive"):
        check_run_folder(tmp_path / "c")
    for state, why in (
        ("PENDING\n", "is PENDING"),
        ("CANCELLED\n", "is CANCELLED"),
        ("", "no longer lists"),
    ):
        fake_squeue.write_text(state)
        _left_running(tmp_path / "d", "node-b", job)
        assert why in check_run_folder(tmp_path / "d")


def test_status_names_the_failed_and_unfinished_runs_and_how_to_resubmit(tmp_path, driver, capsys):
    s = study.Study(tmp_path / "s", TINY)
    _finished(s, {"packings/p00": 1.0})
    (s.root / "packings/p00").mkdir(parents=True)
    for key, meta in (
        ("k1000_v2/p00", {"status": "failed", "error": "ERROR: the intruder rose out of the bed"}),
        ("packings/p01", {"status": "failed", "error": "ERROR: did not settle"}),
        (
            "k1000_v1/p00",
            {
                "status": "running",
                "host": "node-b",
                "pid": 9,
                "slurm": {"job_id": "12", "restart_count": 0},
            },
        ),
    ):
        (s.root / key).mkdir(parents=True)
        write_json_atomic(s.root / key / "meta.json", meta)
    lines = study.status_report(s)
    assert lines[0].endswith("0/6 runs finished")  # the manifest entry's outputs are not there
    assert "failed (2):" in lines
    assert "  k1000_v2/p00: ERROR: the intruder rose out of the bed" in lines
    assert "  packings/p01: ERROR: did not settle" in lines
    assert any(
        line.startswith("  k1000_v1/p00: running or interrupted, on node-b")
        and "SLURM job 12" in line
        for line in lines
    )
    assert (
        lines[-1]
        == f"rerun the packings of the failed runs: intruder-study run --study {s.root} --packing 0 --packing 1"
    )
    s.write_slurm(driver=driver, time_limit="1:00:00")
    assert (
        study.status_report(s)[-1]
        == f"rerun the packings of the failed runs: sbatch --array=0,1 {s.root}/slurm/array.sh"
    )


# -- end to end on a real SLURM -------------------------------------------------------------


def _slurm_available():
    return os.geteuid() == 0 and shutil.which("sbatch") and shutil.which("slurmctld")


def _squeue(env, job: str) -> list[str]:
    q = subprocess.run(
        ["squeue", "-h", f"-j{job}", "-t", "all", "-o", "%i %T"],
        env=env,
        capture_output=True,
        text=True,
    )
    return q.stdout.split("\n")[:-1]


def _wait(predicate, what: str, timeout: float = 300):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    pytest.fail(f"timed out waiting for {what}")


@pytest.mark.driver
@pytest.mark.slow
@pytest.mark.skipif(
    not _slurm_available(), reason="needs root and slurm-wlm (scripts/setup.sh installs it)"
)
def test_the_array_survives_a_kill_and_a_requeue_onto_another_node_and_resubmits_a_packing(
    tmp_path,
):
    """The ci profile's bed and cases on two packings, as a two-task array on a real SLURM:
    task 1's runner is killed (scancel --batch --signal=KILL) during its first drag; its run folder is made to
    say the run was on node-b, as after a node failure; `scontrol requeue` restarts the task,
    which clears that folder (SLURM_RESTART_COUNT 1 > the 0 recorded) and finishes the packing;
    its log (%A_%a, append) holds both attempts. Then one drag of packing 0 is removed and
    `sbatch --array=0` redoes just it."""
    conf = subprocess.run(
        [str(REPO / "scripts" / "slurm-localhost.sh"), "start", str(tmp_path / "slurm")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    env = dict(os.environ, SLURM_CONF=conf)
    s = study.Study(tmp_path / "s", {**study.PROFILES["ci"], "packings": 2})
    array = None
    try:
        script, _ = s.write_slurm(ranks=1, time_limit="00:15:00", python=sys.executable)
        sub = subprocess.run(
            ["sbatch", "--parsable", str(script)], env=env, capture_output=True, text=True
        )
        assert sub.returncode == 0, sub.stderr
        array = sub.stdout.strip().split(";")[0]
        first = (
            s.root / "k1000_v0.5" / ".p01.part" / "meta.json"
        )  # a run works under a temporary name
        _wait(
            lambda: first.exists() and json.loads(first.read_text()).get("status") == "running",
            "task 1's first drag",
        )
        killed = json.loads(first.read_text())
        assert killed["slurm"]["array_task_id"] == "1" and killed["slurm"]["restart_count"] == 0
        # the runner killed outright, as a node failure would (--batch: the batch step, where it
        # runs; SLURM then ends the task's srun step with LIGGGHTS)
        subprocess.run(["scancel", "--batch", "--signal=KILL", f"{array}_1"], env=env, check=True)
        _wait(
            lambda: any(
                line == f"{array}_1 CANCELLED" or line.endswith(" FAILED")
                for line in _squeue(env, f"{array}_1")
            ),
            "the killed task to end",
        )
        assert json.loads(first.read_text())["status"] == "running"  # left behind half-way
        # as if that attempt had run on another node (the node failed; SLURM requeues the task)
        write_json_atomic(first, {**json.loads(first.read_text()), "host": "node-b"})
        subprocess.run(["scontrol", "requeue", f"{array}_1"], env=env, check=True)
        subprocess.run(
            ["scontrol", "update", f"jobid={array}_1", "StartTime=now"], env=env, check=True
        )
        _wait(
            lambda: all(line.split()[1] == "COMPLETED" for line in _squeue(env, array))
            and len(_squeue(env, array)) == 2,
            "the array to complete",
        )
        assert s.pending() == []
        assert {e["status"] for e in s.manifest().values()} == {"ok"} and len(s.manifest()) == 10
        log = (s.root / "slurm" / f"task_{array}_1.out").read_text()
        assert log.count("intruder-study run: ") == 2, log  # both attempts, appended
        assert f"SLURM job {killed['slurm']['job_id']} (array {array} task 1), restart 1" in log
        assert "a run left on host node-b was cleared" in log and "was restarted (restart 1" in log
        # the finished run under its own name, from the restarted attempt
        assert (
            json.loads((s.root / "k1000_v0.5" / "p01" / "meta.json").read_text())["slurm"][
                "restart_count"
            ]
            == 1
        )
        assert not first.parent.exists()  # nothing left under the temporary name

        # resubmit packing 0 alone: only its removed drag runs again
        before = {
            k: json.loads((s.root / k / "meta.json").read_text())["started"] for k in s.manifest()
        }
        (s.root / "k100000_v4" / "p00" / "series.csv").unlink()
        assert [r.key for r in s.pending()] == ["k100000_v4/p00"]
        again = subprocess.run(
            ["sbatch", "--wait", "--array=0", str(script)],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert again.returncode == 0, again.stdout + again.stderr
        assert s.pending() == []
        after = {
            k: json.loads((s.root / k / "meta.json").read_text())["started"] for k in s.manifest()
        }
        assert [k for k in after if after[k] != before[k]] == ["k100000_v4/p00"]
        assert len(list((s.root / "slurm").glob("task_*_0.out"))) == 2  # the first log is kept
        status = subprocess.run(
            [sys.executable, "-m", "intruder.study", "status", "--study", str(s.root)],
            capture_output=True,
            text=True,
        )
        assert status.stdout.splitlines()[0].endswith("10/10 runs finished")
    finally:
        # nothing of this test left running (a job step outliving its slurmd confuses the next one)
        subprocess.run(
            ["scancel", "--full", "--signal=KILL", f"--name=intruder-{s.root.name}"], env=env
        )
        _wait(
            lambda: not any(
                line.split()[1] in SLURM_LIVE_STATES | {"PENDING"} for line in _squeue(env, array)
            )
            if array
            else True,
            "its jobs to end",
            60,
        )
        subprocess.run(
            [str(REPO / "scripts" / "slurm-localhost.sh"), "stop", str(tmp_path / "slurm")]
        )


def test_a_file_system_without_flock_is_named_with_what_to_do(tmp_path, monkeypatch):
    """Lustre mounted with noflock answers flock with ENOSYS: the runner stops before any run
    and says why (docs/study.md, locks on a shared file system); a lock held elsewhere is
    still reported as such."""
    import errno
    import fcntl

    s = study.Study(tmp_path / "s", TINY)

    def no_flock(f, op):
        raise OSError(errno.ENOSYS, os.strerror(errno.ENOSYS))

    monkeypatch.setattr(fcntl, "flock", no_flock)
    with pytest.raises(
        study.StudyError, match=r"does not support flock \(Lustre mounted without -o flock"
    ):
        s.run(out=open(os.devnull, "w"))

    def held(f, op):
        raise BlockingIOError(errno.EWOULDBLOCK, "busy")

    monkeypatch.setattr(fcntl, "flock", held)
    with pytest.raises(study.StudyError, match="is being run by another runner"):
        s.run(out=open(os.devnull, "w"))
