"""Running one stage of a deck: one LIGGGHTS run = one folder.

:func:`run_stage` runs ``inputs/settle.in`` or ``inputs/drag.in`` with
``liggghts-intruder`` in a folder of its own and leaves there::

    log.liggghts     the LIGGGHTS log (kept: errors inside MPI runs can be lost on screen)
    screen.txt       the screen output
    settle.txt / drag.txt, packing.restart / series.csv   what the deck writes
    meta.json        every parameter, seeds, versions, wall time, grain count, status

``meta.json`` is written atomically (temporary file + rename): with
``"status": "running"`` and the child's PID before the run, and ``"ok"`` or
``"failed"`` after it, so a folder whose run died has no ``"ok"``. A run is
failed when LIGGGHTS exits non-zero or its screen or log holds an ``ERROR``
line; the first such line is stored as ``"error"``. A run that exits 0 is
``"ok"`` only once :func:`verify_outputs` finds what its deck writes whole (a
full disk cuts print files short without an error): every key of
``settle.txt`` / ``drag.txt``, series that end with a whole row at the drag's
end, and for a settle a read-back of the packing on one rank
(``inputs/check_packing.in``: every atom that ``packing.restart.in`` says was
written). A file the runner cannot write (a full disk, a folder made
read-only) raises :class:`intruder.files.WriteError` naming it.

A run that makes no progress is ended: when LIGGGHTS writes nothing to its
screen or log for :data:`intruder.process.STALL_S` seconds (``$INTRUDER_STALL_S``;
a stuck rank, a deadlock) the run fails with "no progress".

Nothing is lost and nothing is left behind: the screen is LIGGGHTS' stdout
written straight into ``screen.txt`` (no ``-screen FILE``: ``liggghts-intruder``
makes stdout line-buffered and flushes every stream before ``MPI_Abort``), with
Open MPI's messages on stderr in the same file; each run is a child of
:mod:`intruder.process` (a process group of its own, ended with the runner, and a
folder whose run is still alive is refused, a dead one cleared).
"""
from __future__ import annotations

import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import process
from .decks import summary_keys
from .files import (
    RunFileError,
    ends_whole,
    free_bytes,
    read_fast,
    read_series,
    read_summary,
    write_error,
    write_json_atomic,
)
from .paths import CHECKOUT, REPO, find_driver, find_inputs


def first_error(*files: Path) -> str | None:
    for f in files:
        if f.exists():
            for line in f.read_text(errors="replace").splitlines():
                if line.startswith("ERROR"):
                    return line.strip()
    return None


#: the words a summary value may be besides a number (a yes/no switch of the decks)
SWITCH_WORDS = ("yes", "no")


def _summary_problem(path: Path, keys: list[str]) -> str | None:
    if not path.is_file():
        return f"{path.name} is missing"
    summary = read_summary(path)
    missing = [k for k in keys if k not in summary]
    if missing:
        return (
            f"{path.name} is incomplete: {len(missing)} of its {len(keys)} values missing "
            f"({', '.join(missing[:4])}{', ...' if len(missing) > 4 else ''})"
        )
    # every value is a number, or a switch's yes/no (drag.txt's rotate): a cut line is neither
    bad = [k for k in keys if not isinstance(summary[k], float) and summary[k] not in SWITCH_WORDS]
    if bad:
        return f"{path.name} is damaged: {', '.join(f'{k} = {summary[k]!r}' for k in bad[:3])} is not a number"
    return None


def check_packing(
    packing: Path, driver: Path | None = None, inputs: Path | None = None, timeout: float = 600
) -> str | None:
    """Read the packing `packing` back on one rank (``inputs/check_packing.in``): None when it
    gives back every atom ``packing.restart.in`` says it was written with, else why not."""
    driver = find_driver(driver)
    inputs = find_inputs(inputs, driver)
    packing = Path(packing).resolve()  # LIGGGHTS runs in the packing's folder
    cmd = [
        str(driver),
        "-in",
        str(Path(inputs) / "check_packing.in"),
        "-log",
        "none",
        "-var",
        "packing",
        str(packing),
    ]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    try:
        p = subprocess.run(
            cmd,
            cwd=Path(packing).parent,
            env=env,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            timeout=timeout,
            start_new_session=True,
            preexec_fn=process.preexec(),
        )
    except subprocess.TimeoutExpired:
        return f"reading {packing} back took over {timeout:.0f} s"
    text = (p.stdout + p.stderr).decode(errors="replace")
    if p.returncode == 0 and "check_packing.in: ok" in text:
        return None
    error = next((line.strip() for line in text.splitlines() if line.startswith("ERROR")), None)
    return f"reading {packing.name} back failed: {error or f'exit code {p.returncode}'}"


def verify_outputs(
    stage: str,
    out: Path,
    variables: dict | None = None,
    driver: Path | None = None,
    inputs: Path | None = None,
) -> str | None:
    """None when the finished run in `out` wrote everything its deck writes, whole; else what
    is missing or damaged (with the free space of a file system that is nearly full)."""
    out = Path(out)
    problem = _summary_problem(out / f"{stage}.txt", summary_keys(stage, inputs))
    if problem is None and stage == "settle":
        made = out / "packing.restart.in"
        lines = made.read_text(errors="replace").split("\n") if made.is_file() else []
        if not (
            len(lines) > 1
            and lines[-2].split() == ["variable", "packing_complete", "equal", "1"]
            and lines[-1] == ""
        ):
            problem = "packing.restart.in is missing or incomplete"
        else:
            problem = check_packing(out / "packing.restart", driver, inputs)
    elif problem is None:
        summary = read_summary(out / "drag.txt")
        for name, reader in (("series.csv", read_series), ("fast.csv", read_fast)):
            path = out / name
            if not ends_whole(path):
                problem = f"{name} is missing or ends in a cut row"
                break
            try:
                df = reader(path)
            except RunFileError as e:
                problem = str(e)
                break
            step = float((variables or {}).get("sample_dt", 5e-4)) + summary["timestep_s"]
            if (
                name == "series.csv"
                and df["time_s"].iloc[-1] < summary["drag_time_s"] - 1.01 * step
            ):
                problem = (
                    f"series.csv ends at t = {df['time_s'].iloc[-1]:g} s, the drag at "
                    f"{summary['drag_time_s']:g} s: rows are missing"
                )
                break
    if problem is None:
        return None
    free = free_bytes(out)
    if free is not None and free < (1 << 20):
        problem += f" (its file system has {free} bytes free: a full disk cuts files short)"
    return problem


def liggghts_version(log: Path) -> str | None:
    if log.exists():
        for line in log.read_text(errors="replace").splitlines()[:5]:
            if line.startswith("LIGGGHTS"):
                return line.strip()
    return None


def package_version() -> str:
    """git describe of the checkout, or the installed distribution's version."""
    if CHECKOUT is None:
        from importlib import metadata

        try:
            return metadata.version("liggghts-intruder")
        except metadata.PackageNotFoundError:
            return "unknown"
    try:
        return subprocess.run(
            ["git", "-C", str(REPO), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_stage(
    stage: str,
    out: Path,
    variables: dict,
    ranks: int = 1,
    driver: Path | None = None,
    inputs: Path | None = None,
    timeout: float | None = None,
    launcher: str = "mpirun",
) -> dict:
    """Run one stage ('settle' or 'drag') into folder `out`; return its meta dict.

    `variables` are passed as ``-var NAME VALUE`` (e.g. setup, K, V, seed,
    packing). `driver` and `inputs` default to :func:`find_driver` and
    :func:`find_inputs`. Raises nothing for a failed simulation: the returned (and
    written) meta has ``status == "failed"`` and the error line. Raises WriteError
    when a file of the run cannot be written (its folder, meta.json, screen.txt).
    """
    driver = find_driver(driver)
    inputs = find_inputs(inputs, driver)
    if stage not in ("settle", "drag"):
        raise ValueError(f"stage must be 'settle' or 'drag', got {stage!r}")
    if not isinstance(ranks, int) or ranks < 1:
        raise ValueError(f"ranks must be a whole number >= 1, got {ranks!r}")
    stall = process.stall_seconds()
    out = Path(out).resolve()  # LIGGGHTS runs with `out` as its working directory
    process.check_run_folder(out)  # a live run there is refused, a dead one cleared
    process.end_children_on_signals()  # (from the main thread; the study runner has done it already)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise write_error(e, str(out)) from None
    deck = Path(inputs) / f"{stage}.in"
    variables = {
        "inputs": str(Path(inputs).resolve()),
        "out": str(out),
        **{k: (v.resolve() if isinstance(v, Path) else v) for k, v in variables.items()},
    }
    # no -screen FILE: the screen is stdout, line-buffered by liggghts-intruder, into screen.txt
    cmd = process.launcher_prefix(ranks, launcher) + [
        str(driver),
        "-in",
        str(deck),
        "-log",
        str(out / "log.liggghts"),
    ]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    meta = {
        "stage": stage,
        "status": "running",
        "variables": {k: str(v) for k, v in variables.items()},
        "ranks": ranks,
        "command": cmd,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": platform.node(),
        "package_version": package_version(),
        "python": sys.version.split()[0],
        "runner_pid": os.getpid(),
    }
    if process.slurm_context() is not None:  # which job attempt ran it (check_run_folder reads it)
        meta["slurm"] = process.slurm_context()
    if process.stopping():
        raise process.RunInterrupted(f"not started ({process.stopping()}): {out}")
    write_json_atomic(out / "meta.json", meta)

    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    t0 = time.monotonic()
    screen = out / "screen.txt"
    try:
        screen_file = open(screen, "wb")
    except OSError as e:
        raise write_error(e, str(screen)) from None
    with screen_file:
        proc = process.spawn(cmd, out, env, screen_file, str(out))
        try:
            meta["pid"] = proc.pid
            meta["pid_start"] = process.process_start_time(proc.pid)
            write_json_atomic(out / "meta.json", meta)
            cpu = None
            try:
                code, cpu = process.wait_rusage(
                    proc, timeout, (screen, out / "log.liggghts"), stall
                )
                tail = ""
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                code, tail = -1, f"timed out after {timeout} s"
            except process.Stalled:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                code, tail = -1, (
                    f"no progress: LIGGGHTS wrote nothing to screen.txt or log.liggghts "
                    f"for {stall:g} s (a rank is stuck; INTRUDER_STALL_S sets this time); "
                    "the run was ended"
                )
        finally:
            process.release(proc)  # an exception in this thread: leave nothing running
    meta["wall_time_s"] = time.monotonic() - t0
    if cpu is not None:
        meta["cpu_time_s"] = cpu
    meta["exit_code"] = code
    meta["liggghts_version"] = liggghts_version(out / "log.liggghts")
    meta["summary"] = read_summary(out / f"{stage}.txt")
    if stage == "settle" and "grains" in meta["summary"]:
        meta["grain_count"] = int(meta["summary"]["grains"])
    error = None if tail else first_error(out / "screen.txt", out / "log.liggghts")
    if code == 0 and error is None:
        # exit 0 is not enough: a full disk cuts LIGGGHTS' print files short silently
        problem = verify_outputs(stage, out, variables, driver, inputs)
        if problem is None:
            meta["status"] = "ok"
        else:
            meta["status"] = "failed"
            meta["error"] = f"the run ended but its outputs are not whole: {problem}"
    else:
        meta["status"] = "failed"
        if process.stopping() and code != 0:
            meta["error"] = f"interrupted: {process.stopping()} (exit code {code})"
        elif tail:
            meta["error"] = tail
        else:
            meta["error"] = (
                error
                or f"exit code {code}: {screen.read_text(errors='replace')[-2000:].strip()[-500:]}"
            )
    write_json_atomic(out / "meta.json", meta)
    return meta
