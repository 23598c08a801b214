"""Child processes: one process group each, ended with the runner, watched for progress.

- each child runs in a process group of its own (``start_new_session``), so a Ctrl-C in a
  terminal does not reach it behind the runner's back; the runner ends every group it
  started on SIGTERM, SIGINT, SIGHUP (:func:`end_children_on_signals`) and at exit, and
  starts no child after that; a runner killed outright (``kill -9``) takes its children with
  it (``PR_SET_PDEATHSIG``);
- a child that writes nothing to the files it is watched by for :func:`stall_seconds` is
  ended (:class:`Stalled`);
- a folder whose ``meta.json`` says ``running`` is checked before it is used again
  (:func:`check_run_folder`): a live run there (its PID still running on this host) is
  refused with a message naming it, a dead one is cleared; under SLURM, ``meta.json``
  records the job attempt (:func:`slurm_context`), so a run left on another node by an
  attempt SLURM has ended (a requeued task) is cleared too;
- a signal the runner inherited as ignored (``nohup`` ignores SIGHUP, a background job of a
  script SIGINT) stays ignored: it neither ends the runner nor its children.
"""
from __future__ import annotations

import atexit
import math
import os
import platform
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

from .files import RunFileError, read_json

_children: dict[int, subprocess.Popen] = {}
_children_lock = threading.Lock()
_stopping: list[str] = []  # non-empty: the runner is ending; no new run starts
_installed: list[bool] = []


class RunInterrupted(RuntimeError):
    """The runner is ending (a signal): no further run is started."""


def _end_groups(grace: float = 5.0) -> None:
    with _children_lock:
        procs = list(_children.values())
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGTERM)
        except (ProcessLookupError, PermissionError):
            pass
    deadline = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
        try:  # whatever is left of the group (mpirun's ranks included)
            os.killpg(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def stopping() -> str | None:
    """Why the runner is ending (a signal), or None while it goes on."""
    return _stopping[0] if _stopping else None


#: seconds without a byte written to a run's screen or log after which it is ended as stuck
#: (``$INTRUDER_STALL_S``); the decks print a thermo line at least every 1000 steps
STALL_S = 1800.0


class Stalled(Exception):
    """A run wrote nothing for the stall time."""


def stall_seconds() -> float:
    """The stall time: ``$INTRUDER_STALL_S`` if set (a positive number), else STALL_S."""
    text = os.environ.get("INTRUDER_STALL_S")
    if not text:
        return STALL_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(
            f"INTRUDER_STALL_S = {text!r}: seconds without output after which a run "
            "is ended; a positive number is expected"
        )
    return value


def wait_rusage(
    proc: subprocess.Popen,
    timeout: float | None,
    watch: tuple[Path, ...] = (),
    stall: float | None = None,
) -> tuple[int, float | None]:
    """Wait for `proc` (at most `timeout` s; subprocess.TimeoutExpired after it) and return its
    exit code and the CPU time [s, user + system] of it and its waited-for descendants
    (mpirun's ranks), from wait4's rusage. With `stall`: Stalled when none of the files
    `watch` grew for `stall` s."""
    deadline = None if timeout is None else time.monotonic() + timeout
    delay = 0.01
    sizes, grew = None, time.monotonic()
    while True:
        try:
            pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
        except ChildProcessError:  # reaped by Popen.wait elsewhere (the runner ending its runs)
            return proc.wait(), None
        if pid == proc.pid:
            code = os.waitstatus_to_exitcode(status)
            proc.returncode = code  # reaped here: Popen must not wait for it again
            return code, ru.ru_utime + ru.ru_stime
        if deadline is not None and time.monotonic() > deadline:
            raise subprocess.TimeoutExpired(proc.args, timeout)
        if stall is not None:
            now = [f.stat().st_size if f.exists() else -1 for f in watch]
            if now != sizes:
                sizes, grew = now, time.monotonic()
            elif time.monotonic() - grew > stall:
                raise Stalled()
        time.sleep(delay)
        delay = min(0.5, delay * 2)


def stop_children(reason: str) -> None:
    """End every LIGGGHTS process group started here; start no further run."""
    if not _stopping:
        _stopping.append(reason)
    _end_groups()


def end_children_on_signals() -> None:
    """On SIGTERM, SIGINT or SIGHUP: end the children's process groups, start no further run,
    then do what the signal did before (SIGINT: KeyboardInterrupt; SIGTERM, SIGHUP by default:
    exit with 128 + the signal number). A signal the process inherited as ignored (``nohup``
    ignores SIGHUP; a script's background job SIGINT) is left ignored: it ends neither the
    runner nor its runs (which inherit it ignored too). Installed from the main thread only
    (Python's rule): a runner calls it, and run_stage does on its first run from the main
    thread."""
    if threading.current_thread() is not threading.main_thread() or _installed:
        return
    _installed.append(True)

    def install(sig):
        previous = signal.getsignal(sig)
        if previous == signal.SIG_IGN:
            return

        def handler(signum, frame):
            stop_children(f"the runner got {signal.Signals(signum).name}")
            if callable(previous):
                return previous(signum, frame)
            raise SystemExit(128 + signum)

        signal.signal(sig, handler)

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        install(sig)


atexit.register(lambda: _end_groups(grace=2.0) if _children else None)


def _die_with_parent(parent: int) -> None:
    """In the child, before exec: SIGKILL when the runner's thread dies (even by kill -9),
    so no LIGGGHTS is left writing into a folder nobody watches (Linux prctl PR_SET_PDEATHSIG).
    A parent that died before the prctl sends no signal (prctl(2)): the child then finds
    itself reparented (its parent is no longer `parent`) and exits before it execs."""
    try:
        _PRCTL(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except Exception:
        pass
    if os.getppid() != parent:
        os._exit(127)


try:
    import ctypes

    _PRCTL = ctypes.CDLL(None, use_errno=True).prctl
except (OSError, AttributeError):
    _PRCTL = None


def preexec():
    """The ``preexec_fn`` of every child, made in the parent (it carries the parent's PID):
    the child dies with its parent (:func:`_die_with_parent`); None where there is no prctl."""
    if _PRCTL is None:
        return None
    parent = os.getpid()
    return lambda: _die_with_parent(parent)


def spawn(cmd: list[str], cwd: Path, env: dict, stdout, what: str) -> subprocess.Popen:
    """Start `cmd` in `cwd` in a process group of its own, stdout and stderr into the open file
    `stdout`, registered to be ended with the runner. RunInterrupted (naming `what`) when
    the runner is ending."""
    with _children_lock:
        if _stopping:
            raise RunInterrupted(f"not started ({_stopping[0]}): {what}")
        proc = subprocess.Popen(
            cmd,
            cwd=cwd,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=stdout,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=preexec(),
        )
        _children[proc.pid] = proc
    return proc


def release(proc: subprocess.Popen) -> None:
    """After a child ended, or on an exception in the thread that watched it: end whatever
    is left of its group (leave nothing running) and unregister it."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    with _children_lock:
        _children.pop(proc.pid, None)


def process_start_time(pid: int) -> str | None:
    """The start time of process `pid` (clock ticks since boot), to tell it from a reused PID;
    None when there is no such process or only its zombie (dead, not yet reaped)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return None if fields[0] in ("Z", "X") else fields[19]


def run_alive(meta: dict) -> bool:
    """Whether the run `meta` describes (status running) still has its process on this host."""
    pid = meta.get("pid")
    if meta.get("status") != "running" or not pid or meta.get("host") != platform.node():
        return False
    start = process_start_time(int(pid))
    return start is not None and (meta.get("pid_start") in (None, start))


def slurm_context() -> dict | None:
    """The SLURM job (array task) this process runs in, from SLURM's environment, or None
    outside SLURM: job_id (SLURM_JOB_ID, one per array task, kept when the task is requeued),
    array_job_id, array_task_id, restart_count (SLURM_RESTART_COUNT: how often SLURM has
    requeued or restarted it) and node (SLURMD_NODENAME)."""
    env = os.environ
    if not env.get("SLURM_JOB_ID"):
        return None
    try:
        restarts = int(env.get("SLURM_RESTART_COUNT") or 0)
    except ValueError:
        restarts = 0
    return {
        "job_id": env["SLURM_JOB_ID"],
        "array_job_id": env.get("SLURM_ARRAY_JOB_ID"),
        "array_task_id": env.get("SLURM_ARRAY_TASK_ID"),
        "restart_count": restarts,
        "node": env.get("SLURMD_NODENAME"),
    }


#: SLURM job states in which a job's processes may still be running (squeue %T)
SLURM_LIVE_STATES = {
    "RUNNING",
    "COMPLETING",
    "SUSPENDED",
    "CONFIGURING",
    "STOPPED",
    "SIGNALING",
    "RESIZING",
    "STAGE_OUT",
}


def slurm_attempt_over(recorded: dict | None) -> str | None:
    """Why the SLURM job attempt that wrote a ``running`` meta.json (its ``slurm`` record) is
    certainly over, or None when that cannot be told. Over: this process is the same job
    (array task) restarted since (SLURM_RESTART_COUNT larger: SLURM restarts a task only after
    its earlier attempt has ended, on whatever node), or squeue lists that job in a state
    without running processes (pending again, finished, failed, cancelled) or no longer
    knows it."""
    if not recorded or not recorded.get("job_id"):
        return None
    job = str(recorded["job_id"])
    before = int(recorded.get("restart_count") or 0)
    here = slurm_context()
    if here is not None and here["job_id"] == job:
        if here["restart_count"] > before:
            return (
                f"SLURM job {job} was restarted (restart {here['restart_count']}, the run was "
                f"left by restart {before}): that attempt has ended"
            )
        return None
    squeue = shutil.which("squeue")
    if squeue is None:
        return None
    try:
        q = subprocess.run(
            [squeue, "-h", f"-j{job}", "-t", "all", "-o", "%T"],
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    state = q.stdout.strip().split("\n")[0].strip()
    if q.returncode != 0:
        return f"squeue no longer knows SLURM job {job}" if "Invalid job id" in q.stderr else None
    if not state:
        return f"squeue no longer lists SLURM job {job}"
    if state.upper() in SLURM_LIVE_STATES:
        return None
    return f"SLURM job {job} is {state}: none of its processes runs"


def check_run_folder(out: Path) -> str | None:
    """Before a run folder is used again: refuse it if its run is still alive (RuntimeError
    naming the PID); clear it if its run died ("running" in meta.json, no process).
    A run left ``running`` by another host is cleared when SLURM says the job attempt that
    ran it is over (:func:`slurm_attempt_over`: a task requeued onto another node resumes);
    otherwise it is refused with what to check and do.
    Returns what was found ("dead run cleared", ...) or None for a fresh or finished folder."""
    out = Path(out)
    meta_path = out / "meta.json"
    if not meta_path.exists():
        return None
    try:
        meta = read_json(meta_path)
    except RunFileError:
        shutil.rmtree(out)
        return f"{out}: unreadable meta.json; the folder was cleared"
    if meta.get("status") != "running":
        return None
    if run_alive(meta):
        raise RuntimeError(
            f"{out}: a run is still going on in this folder (pid {meta['pid']} on "
            f"{meta['host']}, started {meta.get('started')}); end it or wait for it"
        )
    if meta.get("host") not in (None, platform.node()):
        over = slurm_attempt_over(meta.get("slurm"))
        if over is None:
            job = meta.get("slurm") or {}
            via = (
                f" (SLURM job {job['job_id']}: check it with `squeue -j {job['job_id']}`)"
                if job.get("job_id")
                else ""
            )
            raise RuntimeError(
                f"{out}: meta.json says a run is going on on host {meta.get('host')} (pid "
                f"{meta.get('pid')}, started {meta.get('started')}){via}; this host "
                f"({platform.node()}) cannot tell whether it is alive. If it is not (on "
                f"{meta.get('host')}: `ps -p {meta.get('pid')}` shows nothing), remove the folder "
                f"(`rm -r {out}`) and run again; if it is, wait for it"
            )
        shutil.rmtree(out)
        return f"{out}: a run left on host {meta.get('host')} was cleared ({over})"
    shutil.rmtree(out)
    return f"{out}: a dead run (pid {meta.get('pid')}, started {meta.get('started')}) was cleared"


def launcher_prefix(ranks: int, launcher: str = "mpirun") -> list[str]:
    """How to start `ranks` MPI ranks: mpirun here, srun inside a SLURM allocation."""
    if launcher == "srun":
        # OpenMPI ranks started by srun find each other through PMIx; a site
        # whose SLURM uses another plugin sets INTRUDER_SRUN_MPI
        mpi = os.environ.get("INTRUDER_SRUN_MPI", "pmix")
        return [shutil.which("srun") or "srun", "-n", str(ranks), f"--mpi={mpi}"]
    if launcher != "mpirun":
        raise ValueError(f"launcher must be mpirun or srun, got {launcher!r}")
    if ranks <= 1:
        return []
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise RuntimeError("mpirun not found (install openmpi-bin)")
    return [mpirun, "--oversubscribe", "-np", str(ranks)]
