"""One LIGGGHTS run = one folder.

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
read-only) raises :class:`WriteError` naming it.

A run that makes no progress is ended: when LIGGGHTS writes nothing to its
screen or log for :data:`STALL_S` seconds (``$INTRUDER_STALL_S``; a stuck
rank, a deadlock) the run fails with "no progress".

Nothing is lost and nothing is left behind:

- the screen is LIGGGHTS' stdout written straight into ``screen.txt`` (no
  ``-screen FILE``: ``liggghts-intruder`` makes stdout line-buffered and flushes
  every stream before ``MPI_Abort``), with Open MPI's messages on stderr in the
  same file;
- each child runs in a process group of its own (``start_new_session``), so a
  Ctrl-C in a terminal does not reach it behind the runner's back; the runner
  ends every group it started on SIGTERM, SIGINT, SIGHUP
  (:func:`end_children_on_signals`) and at exit, and starts no run after that;
  a runner killed outright (``kill -9``) takes its children with it
  (``PR_SET_PDEATHSIG``);
- a folder whose ``meta.json`` says ``running`` is checked before it is used
  again (:func:`check_run_folder`): a live run there (its PID still running
  on this host) is refused with a message naming it, a dead one is cleared; under
  SLURM, ``meta.json`` records the job attempt (:func:`slurm_context`), so a run left
  on another node by an attempt SLURM has ended (a requeued task) is cleared too;
- a signal the runner inherited as ignored (``nohup`` ignores SIGHUP, a
  background job of a script SIGINT) stays ignored: it neither ends the runner
  nor its runs.
"""
from __future__ import annotations

import atexit
import errno
import hashlib
import json
import math
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

_SOURCE = Path(__file__).resolve().parents[2]
#: the source checkout this module runs from (a checkout or an editable install);
#: None for an installed copy
CHECKOUT = _SOURCE if (_SOURCE / "inputs" / "drag.in").is_file() else None
#: the checkout, or outside one the working directory: where default output folders
#: (runs/...) go
REPO = CHECKOUT or Path.cwd()
DRIVER_NAME = "liggghts-intruder"
#: where ``cmake --install`` puts the decks, relative to the install prefix
SHARED_INPUTS = Path("share") / "liggghts-intruder" / "inputs"


def find_driver(driver: str | Path | None = None) -> Path:
    """The ``liggghts-intruder`` executable: `driver` (a ``--driver`` argument) if
    given, else ``$INTRUDER_DRIVER``, else ``liggghts-intruder`` on PATH, else the
    checkout's ``build/liggghts-intruder``. Raises FileNotFoundError naming what was
    tried."""
    tried = []
    for source, candidate in (("--driver", driver), ("INTRUDER_DRIVER", os.environ.get("INTRUDER_DRIVER"))):
        if candidate:
            path = Path(candidate).expanduser()
            if not (path.is_file() and os.access(path, os.X_OK)):
                raise FileNotFoundError(f"{source} = {candidate}: not an executable file")
            return path.resolve()
    on_path = shutil.which(DRIVER_NAME)
    if on_path:
        return Path(on_path).resolve()
    tried.append(f"{DRIVER_NAME} on PATH")
    if CHECKOUT is not None:
        built = CHECKOUT / "build" / DRIVER_NAME
        if built.is_file():
            return built
        tried.append(str(built))
    raise FileNotFoundError(f"{DRIVER_NAME} not found (tried --driver, INTRUDER_DRIVER, "
                            f"{', '.join(tried)}): build it (cmake) or install it (cmake --install)")


def find_inputs(inputs: str | Path | None = None, driver: str | Path | None = None) -> Path:
    """The folder of the decks (settle.in, drag.in, ...): `inputs` if given, else
    ``$INTRUDER_INPUTS``, else ``<prefix>/share/liggghts-intruder/inputs`` of the
    driver installed as ``<prefix>/bin/liggghts-intruder`` (the decks installed with
    it; `driver` defaults to :func:`find_driver`'s), else the checkout's ``inputs/``."""
    for source, candidate in (("inputs", inputs), ("INTRUDER_INPUTS", os.environ.get("INTRUDER_INPUTS"))):
        if candidate:
            path = Path(candidate).expanduser().resolve()
            if not (path / "drag.in").is_file():
                raise FileNotFoundError(f"{source} = {candidate}: no drag.in there")
            return path
    if driver is None:  # the driver the runs would use: its decks go with it
        try:
            driver = find_driver()
        except FileNotFoundError:
            pass
    if driver is not None:
        shared = Path(driver).resolve().parent.parent / SHARED_INPUTS
        if (shared / "drag.in").is_file():
            return shared
    if CHECKOUT is not None:
        return CHECKOUT / "inputs"
    raise FileNotFoundError("the decks (drag.in, settle.in) were not found: set INTRUDER_INPUTS or "
                            f"install the driver with cmake --install (they go to <prefix>/{SHARED_INPUTS})")


# -- what the decks declare and accept -----------------------------------------

def deck_lines(path: Path) -> list[str]:
    """The commands of a deck, continuation lines (``&``) joined, comments dropped."""
    lines, pending = [], ""
    for raw in Path(path).read_text().splitlines():
        line = raw.split("#", 1)[0].rstrip()
        if line.endswith("&"):
            pending += line[:-1] + " "
            continue
        lines.append(pending + line)
        pending = ""
    return lines


def deck_variables(inputs: Path | None = None, setup: str | None = None) -> dict[str, str]:
    """Every ``variable NAME index DEFAULT`` of the decks: name -> default. With `setup`, the
    defaults of that set-up's file win (a set-up file is read before the others)."""
    folder = Path(inputs or find_inputs())
    files = sorted(folder.glob("*.in"))
    if setup is not None:
        files = [f for f in files if f.name == f"setup_{setup}.in"] + \
                [f for f in files if not f.name.startswith("setup_")]
    out: dict[str, str] = {}
    for f in files:
        for line in deck_lines(f):
            w = line.split()
            if len(w) >= 4 and w[0] == "variable" and w[2] == "index":
                out.setdefault(w[1], w[3])
    return out


_RULE = re.compile(r"^(?:(?P<lo>[-+.\d][^<]*)(?P<lop><=?))?(?P<name>[A-Za-z_]\w*)(?P<int>:int)?"
                   r"(?:(?P<op><=|>=|<|>)(?P<bound>.+)|=(?P<choices>.+))?$")


def deck_rules(inputs: Path | None = None, setup: str | None = None) -> dict[str, list[tuple[str, str]]]:
    """The decks' ``error unless_numbers WHERE RULE ...`` checks: name -> [(WHERE, RULE)]; with
    `setup`, those of the other set-ups' files left out."""
    out: dict[str, list[tuple[str, str]]] = {}
    for f in sorted(Path(inputs or find_inputs()).glob("*.in")):
        if setup is not None and f.name.startswith("setup_") and f.name != f"setup_{setup}.in":
            continue
        for line in deck_lines(f):
            w = line.split()
            if w[:2] == ["error", "unless_numbers"] and len(w) > 3:
                for rule in w[3:]:
                    m = _RULE.match(rule)
                    if m:
                        out.setdefault(m.group("name"), []).append((w[2], rule))
    return out


_DECIMAL = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def parse_number(text: str) -> float | None:
    """`text` as the package's C++ side reads a number (common/parse.h): a decimal number
    whose nearest double is finite; None otherwise ("0x10", "nan", "inf", " 1", "1e999")."""
    if not isinstance(text, str) or not _DECIMAL.match(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def rule_violation(rule: str, text: str) -> str | None:
    """What `text` breaks in the deck rule `rule` ("must be > 0"), as `error unless_numbers`
    says it, or None when it meets it."""
    m = _RULE.match(rule)
    value = parse_number(str(text))
    if value is None:
        return "is not a number: a finite decimal number is expected (e.g. 1000, 0.25 or 1e-3)"
    if value != 0 and abs(value) < 2.2250738585072014e-308:
        return "is below the smallest normal double (2.2e-308): no physical input is that small"
    need, ok = [], True
    if m.group("int"):
        need.append("a whole number")
        ok &= value == math.floor(value)
    if m.group("lo"):
        strict = m.group("lop") == "<"
        need.append(f"{'>' if strict else '>='} {m.group('lo')}")
        ok &= value > float(m.group("lo")) if strict else value >= float(m.group("lo"))
    if m.group("op"):
        op, bound = m.group("op"), float(m.group("bound"))
        need.append(f"{op} {m.group('bound')}")
        ok &= {"<": value < bound, "<=": value <= bound, ">": value > bound, ">=": value >= bound}[op]
    if m.group("choices"):
        words = m.group("choices").split("|")
        need.append(", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else words[0])
        ok &= any(value == float(c) for c in words)
    return None if ok else "must be " + " and ".join(need)


def drag_limits(setup: str, variables: dict, inputs: Path | None = None) -> dict:
    """The largest drag rate V and stiffness K the timestep resolves for a set-up with these
    variables (the rest at the decks' defaults), as drag.in and fix virtual/spring check them:
    the tether moves at most 0.1 of the smallest grain diameter per step, and the intruder's
    period on the spring spans at least 10 steps. {"V_max", "K_max", "dt"} [m/s, N/m, s]."""
    v = {**deck_variables(inputs, setup), **{k: str(x) for k, x in variables.items()}}
    num = {k: parse_number(v[k]) for k in ("delta", "spread", "E", "nu", "rho", "dt_frac")}
    if any(x is None for x in num.values()):
        return {}
    r_min = 0.5 * num["delta"] * (1 - num["spread"])
    g_shear = num["E"] / (2 * (1 + num["nu"]))
    t_rayleigh = math.pi * r_min * math.sqrt(num["rho"] / g_shear) / (0.1631 * num["nu"] + 0.8766)
    dt = num["dt_frac"] * t_rayleigh
    mass = num["rho"] * math.pi / 6 * num["delta"] ** 3
    return {"V_max": 0.1 * 2 * r_min / dt, "K_max": mass * (2 * math.pi / (10 * dt)) ** 2, "dt": dt}


def is_prime(n: int) -> bool:
    """Deterministic primality test (trial division by 6k +- 1)."""
    if n < 2:
        return False
    if n % 2 == 0 or n % 3 == 0:
        return n in (2, 3)
    d = 5
    while d * d <= n:
        if n % d == 0 or n % (d + 2) == 0:
            return False
        d += 6
    return True


def prime_above_10000(index: int) -> int:
    """The index-th prime greater than 10000 (0 -> 10007), as common/parse.h's seed_for_index."""
    found, n = -1, 10000
    while found < index:
        n += 1
        if is_prime(n):
            found += 1
    return n


def packing_seeds(packing: int) -> dict:
    """The two LIGGGHTS seeds of packing number `packing` (0, 1, ...): insertion and sizes."""
    return {"seed": prime_above_10000(2 * packing), "seed_sizes": prime_above_10000(2 * packing + 1)}


def packing_folder(packing: int) -> str:
    """The folder name of packing number `packing` (0 -> p00): the one naming rule of
    packings, in a study (packings/p00, k1000_v0.5/p00) and wherever else runs are kept."""
    if packing < 0:
        raise ValueError(f"packing must be >= 0, got {packing}")
    return f"p{packing:02d}"


def case_folder(k: float, v: float) -> str:
    """The folder name of the drag case (K, V) in a study: k1000_v0.25."""
    return f"k{k:g}_v{v:g}"


def read_summary(path: Path) -> dict:
    """NAME = VALUE lines (settle.txt, drag.txt) as a dict of floats where possible."""
    out = {}
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        if "=" not in line:
            continue
        key, value = (s.strip() for s in line.split("=", 1))
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def write_json_atomic(path: Path, data: dict) -> None:
    """Write `data` to `path` so that a reader sees the old file or the new one, never a part.
    The temporary file's name is the writer's own (process and thread), so two writers of one
    path (two diagnoses sharing a cache write its setup.json) do not rename each other's."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with open(tmp, "w") as f:
            json.dump(data, f, indent=2, sort_keys=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise write_error(e, str(path)) from None


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def changed_output(folder: Path, digests: dict) -> str | None:
    """None when every file of `digests` (name -> SHA-256, a study manifest's entry) in
    `folder` still has its checksum; else the first that is missing or changed, and how."""
    for name, digest in digests.items():
        try:
            if not isinstance(digest, str) or sha256(Path(folder) / name) != digest:
                return f"{name} changed after the run (its checksum is not the manifest's)"
        except OSError:
            return f"{name} is missing or unreadable"
    return None


class RunFileError(RuntimeError):
    """A run's or a study's file is unreadable; the message names it and says what to do."""


#: errors of a whole file system: every further write there fails too
DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)


class WriteError(RunFileError):
    """A file the runner writes cannot be written (`errno` of the OSError): the message
    names the file and says what to do; nothing half-written is kept."""

    def __init__(self, message: str, errno_: int | None = None):
        super().__init__(message)
        self.errno = errno_

    @property
    def disk_wide(self) -> bool:
        """A full or read-only file system, where every further write fails too."""
        return self.errno in DISK_ERRNOS


def write_error(e: OSError, what: str = "") -> WriteError:
    """A WriteError from the OSError `e` of writing a file: its name, why, what to do."""
    name = what or e.filename or "a file"
    hint = {errno.ENOSPC: "the file system is full: free space",
            errno.EDQUOT: "the disk quota is used up: free space",
            errno.EROFS: "the file system is read-only",
            errno.EACCES: "no permission to write there: make the folder writable"}.get(
                e.errno, "fix that")
    return WriteError(f"cannot write {name} ({e.strerror or e}): {hint}, then run again "
                      "(what finished is kept, the rest resumes)", e.errno)


def read_json(path: Path, what: str = "") -> dict:
    """A JSON object from `path`, or RunFileError naming the file (truncated, corrupt, not an object)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunFileError(f"{path} is unreadable ({e.__class__.__name__}: {e}){what}") from None
    if not isinstance(data, dict):
        raise RunFileError(f"{path} does not hold a JSON object{what}")
    return data


def read_series(path: Path):
    """A run's series.csv as a DataFrame, or RunFileError naming the file."""
    import numpy as np
    import pandas as pd
    path = Path(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise RunFileError(f"{path} is missing: the run did not finish; run the study again "
                           "to redo it") from None
    except Exception as e:  # pandas raises several kinds
        raise RunFileError(f"{path} is unreadable ({e.__class__.__name__}: {e}); run the study "
                           "again to redo it (a changed output no longer counts as finished)") from None
    missing = [c for c in ("time_s", "tension_N") if c not in df.columns]
    if missing:
        raise RunFileError(f"{path} has no column(s) {', '.join(missing)}: it is not a drag's series; "
                           "run the study again to redo it (a changed output no longer counts as finished)")
    if df.empty or df.isna().any().any():
        raise RunFileError(f"{path} is truncated or has empty values; run the study again to redo it "
                           "(a changed output no longer counts as finished)")
    numeric = df.select_dtypes("number")
    if len(numeric.columns) < len(df.columns):
        bad = [c for c in df.columns if c not in numeric.columns]
        raise RunFileError(f"{path}: column {bad[0]} is not numeric; run the study again to redo it")
    infinite = numeric.columns[~np.isfinite(numeric.to_numpy()).all(axis=0)]
    if len(infinite):
        row = int(np.flatnonzero(~np.isfinite(df[infinite[0]].to_numpy()))[0])
        raise RunFileError(f"{path}: column {infinite[0]} holds {df[infinite[0]].iloc[row]} at row {row + 2}: "
                           "a run that went unstable, or an edited file; run the study again to redo it")
    return df


def read_fast(path: Path):
    """A run's fast.csv (the spring's channels at the events' rate) as a DataFrame, or
    RunFileError naming the file."""
    import pandas as pd
    path = Path(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise RunFileError(f"{path} is missing: the run did not finish; run the study again "
                           "to redo it") from None
    except Exception as e:  # pandas raises several kinds
        raise RunFileError(f"{path} is unreadable ({e.__class__.__name__}: {e}); run the study "
                           "again to redo it") from None
    need = ("time_s", "intruder_x_m", "intruder_vx_m_s", "tension_N")
    missing = [c for c in need if c not in df.columns]
    if missing or df.empty or df.isna().any().any():
        raise RunFileError(f"{path} is truncated or lacks column(s) {', '.join(missing) or '(none)'}; "
                           "run the study again to redo it")
    return df


def first_error(*files: Path) -> str | None:
    for f in files:
        if f.exists():
            for line in f.read_text(errors="replace").splitlines():
                if line.startswith("ERROR"):
                    return line.strip()
    return None


# -- what a finished run must hold ----------------------------------------------

def summary_keys(stage: str, inputs: Path | None = None) -> list[str]:
    """The NAME of every ``print "NAME = ..."`` line the deck writes to settle.txt or drag.txt
    unconditionally (in the deck's own order): what a finished run's summary holds."""
    text = (Path(inputs or find_inputs()) / f"{stage}.in").read_text()
    target = f"${{out}}/{stage}.txt"
    return [m.group(1) for m in re.finditer(r'^print "(\w+) = [^\n]*?(?:file|append) (\S+)', text, re.M)
            if m.group(2) == target]


def free_bytes(folder: Path) -> int | None:
    """The bytes free for this user on the file system of `folder` (None if unknown)."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def _ends_whole(path: Path) -> bool:
    """The file ends with a newline (its last row was written whole)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return False
            f.seek(-1, os.SEEK_END)
            return f.read(1) == b"\n"
    except OSError:
        return False


#: the words a summary value may be besides a number (a yes/no switch of the decks)
SWITCH_WORDS = ("yes", "no")


def _summary_problem(path: Path, keys: list[str]) -> str | None:
    if not path.is_file():
        return f"{path.name} is missing"
    summary = read_summary(path)
    missing = [k for k in keys if k not in summary]
    if missing:
        return (f"{path.name} is incomplete: {len(missing)} of its {len(keys)} values missing "
                f"({', '.join(missing[:4])}{', ...' if len(missing) > 4 else ''})")
    # every value is a number, or a switch's yes/no (drag.txt's rotate): a cut line is neither
    bad = [k for k in keys if not isinstance(summary[k], float) and summary[k] not in SWITCH_WORDS]
    if bad:
        return f"{path.name} is damaged: {', '.join(f'{k} = {summary[k]!r}' for k in bad[:3])} is not a number"
    return None


def check_packing(packing: Path, driver: Path | None = None, inputs: Path | None = None,
                  timeout: float = 600) -> str | None:
    """Read the packing `packing` back on one rank (``inputs/check_packing.in``): None when it
    gives back every atom ``packing.restart.in`` says it was written with, else why not."""
    driver = find_driver(driver)
    inputs = find_inputs(inputs, driver)
    packing = Path(packing).resolve()  # LIGGGHTS runs in the packing's folder
    cmd = [str(driver), "-in", str(Path(inputs) / "check_packing.in"), "-log", "none",
           "-var", "packing", str(packing)]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    try:
        p = subprocess.run(cmd, cwd=Path(packing).parent, env=env, stdin=subprocess.DEVNULL,
                           capture_output=True, timeout=timeout, start_new_session=True,
                           preexec_fn=_die_with_parent if _PRCTL else None)
    except subprocess.TimeoutExpired:
        return f"reading {packing} back took over {timeout:.0f} s"
    text = (p.stdout + p.stderr).decode(errors="replace")
    if p.returncode == 0 and "check_packing.in: ok" in text:
        return None
    error = next((line.strip() for line in text.splitlines() if line.startswith("ERROR")), None)
    return f"reading {packing.name} back failed: {error or f'exit code {p.returncode}'}"


def verify_outputs(stage: str, out: Path, variables: dict | None = None, driver: Path | None = None,
                   inputs: Path | None = None) -> str | None:
    """None when the finished run in `out` wrote everything its deck writes, whole; else what
    is missing or damaged (with the free space of a file system that is nearly full)."""
    out = Path(out)
    problem = _summary_problem(out / f"{stage}.txt", summary_keys(stage, inputs))
    if problem is None and stage == "settle":
        made = out / "packing.restart.in"
        lines = made.read_text(errors="replace").split("\n") if made.is_file() else []
        if not (len(lines) > 1 and lines[-2].split() == ["variable", "packing_complete", "equal", "1"]
                and lines[-1] == ""):
            problem = "packing.restart.in is missing or incomplete"
        else:
            problem = check_packing(out / "packing.restart", driver, inputs)
    elif problem is None:
        summary = read_summary(out / "drag.txt")
        for name, reader in (("series.csv", read_series), ("fast.csv", read_fast)):
            path = out / name
            if not _ends_whole(path):
                problem = f"{name} is missing or ends in a cut row"
                break
            try:
                df = reader(path)
            except RunFileError as e:
                problem = str(e)
                break
            step = float((variables or {}).get("sample_dt", 5e-4)) + summary["timestep_s"]
            if name == "series.csv" and df["time_s"].iloc[-1] < summary["drag_time_s"] - 1.01 * step:
                problem = (f"series.csv ends at t = {df['time_s'].iloc[-1]:g} s, the drag at "
                           f"{summary['drag_time_s']:g} s: rows are missing")
                break
    if problem is None:
        return None
    free = free_bytes(out)
    if free is not None and free < (1 << 20):
        problem += f" (its file system has {free} bytes free: a full disk cuts files short)"
    return problem


# -- children: one process group each, ended with the runner ---------------------

_children: dict[int, subprocess.Popen] = {}
_children_lock = threading.Lock()
_stopping: list[str] = []      # non-empty: the runner is ending; no new run starts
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
        raise ValueError(f"INTRUDER_STALL_S = {text!r}: seconds without output after which a run "
                         "is ended; a positive number is expected")
    return value


def _wait_rusage(proc: subprocess.Popen, timeout: float | None,
                 watch: tuple[Path, ...] = (), stall: float | None = None) -> tuple[int, float | None]:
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


def _die_with_parent():
    """In the child, before exec: SIGKILL when the runner's thread dies (even by kill -9),
    so no LIGGGHTS is left writing into a folder nobody watches (Linux prctl PR_SET_PDEATHSIG)."""
    try:
        _PRCTL(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
    except Exception:
        pass


try:
    import ctypes
    _PRCTL = ctypes.CDLL(None, use_errno=True).prctl
except (OSError, AttributeError):
    _PRCTL = None


def _process_start_time(pid: int) -> str | None:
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
    start = _process_start_time(int(pid))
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
    return {"job_id": env["SLURM_JOB_ID"], "array_job_id": env.get("SLURM_ARRAY_JOB_ID"),
            "array_task_id": env.get("SLURM_ARRAY_TASK_ID"), "restart_count": restarts,
            "node": env.get("SLURMD_NODENAME")}


#: SLURM job states in which a job's processes may still be running (squeue %T)
SLURM_LIVE_STATES = {"RUNNING", "COMPLETING", "SUSPENDED", "CONFIGURING", "STOPPED", "SIGNALING",
                     "RESIZING", "STAGE_OUT"}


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
            return (f"SLURM job {job} was restarted (restart {here['restart_count']}, the run was "
                    f"left by restart {before}): that attempt has ended")
        return None
    squeue = shutil.which("squeue")
    if squeue is None:
        return None
    try:
        q = subprocess.run([squeue, "-h", f"-j{job}", "-t", "all", "-o", "%T"],
                           capture_output=True, text=True, timeout=60)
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
        raise RuntimeError(f"{out}: a run is still going on in this folder (pid {meta['pid']} on "
                           f"{meta['host']}, started {meta.get('started')}); end it or wait for it")
    if meta.get("host") not in (None, platform.node()):
        over = slurm_attempt_over(meta.get("slurm"))
        if over is None:
            job = meta.get("slurm") or {}
            via = (f" (SLURM job {job['job_id']}: check it with `squeue -j {job['job_id']}`)"
                   if job.get("job_id") else "")
            raise RuntimeError(
                f"{out}: meta.json says a run is going on on host {meta.get('host')} (pid "
                f"{meta.get('pid')}, started {meta.get('started')}){via}; this host "
                f"({platform.node()}) cannot tell whether it is alive. If it is not (on "
                f"{meta.get('host')}: `ps -p {meta.get('pid')}` shows nothing), remove the folder "
                f"(`rm -r {out}`) and run again; if it is, wait for it")
        shutil.rmtree(out)
        return f"{out}: a run left on host {meta.get('host')} was cleared ({over})"
    shutil.rmtree(out)
    return f"{out}: a dead run (pid {meta.get('pid')}, started {meta.get('started')}) was cleared"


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
        return subprocess.run(["git", "-C", str(REPO), "describe", "--always", "--dirty"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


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


def run_stage(stage: str, out: Path, variables: dict, ranks: int = 1,
              driver: Path | None = None, inputs: Path | None = None, timeout: float | None = None,
              launcher: str = "mpirun") -> dict:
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
    stall = stall_seconds()
    out = Path(out).resolve()  # LIGGGHTS runs with `out` as its working directory
    check_run_folder(out)      # a live run there is refused, a dead one cleared
    end_children_on_signals()  # (from the main thread; the study runner has done it already)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise write_error(e, str(out)) from None
    deck = Path(inputs) / f"{stage}.in"
    variables = {"inputs": str(Path(inputs).resolve()), "out": str(out),
                 **{k: (v.resolve() if isinstance(v, Path) else v) for k, v in variables.items()}}
    # no -screen FILE: the screen is stdout, line-buffered by liggghts-intruder, into screen.txt
    cmd = launcher_prefix(ranks, launcher) + [str(driver), "-in", str(deck), "-log", str(out / "log.liggghts")]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    meta = {"stage": stage, "status": "running", "variables": {k: str(v) for k, v in variables.items()},
            "ranks": ranks, "command": cmd, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "host": platform.node(), "package_version": package_version(),
            "python": sys.version.split()[0], "runner_pid": os.getpid()}
    if slurm_context() is not None:  # which job attempt ran it (check_run_folder reads it)
        meta["slurm"] = slurm_context()
    if _stopping:
        raise RunInterrupted(f"not started ({_stopping[0]}): {out}")
    write_json_atomic(out / "meta.json", meta)

    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    t0 = time.monotonic()
    screen = out / "screen.txt"
    try:
        screen_file = open(screen, "wb")
    except OSError as e:
        raise write_error(e, str(screen)) from None
    with screen_file:
        with _children_lock:
            if _stopping:
                raise RunInterrupted(f"not started ({_stopping[0]}): {out}")
            proc = subprocess.Popen(cmd, cwd=out, env=env, stdin=subprocess.DEVNULL,
                                    stdout=screen_file, stderr=subprocess.STDOUT,
                                    start_new_session=True,
                                    preexec_fn=_die_with_parent if _PRCTL else None)
            _children[proc.pid] = proc
        try:
            meta["pid"] = proc.pid
            meta["pid_start"] = _process_start_time(proc.pid)
            write_json_atomic(out / "meta.json", meta)
            cpu = None
            try:
                code, cpu = _wait_rusage(proc, timeout, (screen, out / "log.liggghts"), stall)
                tail = ""
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                code, tail = -1, f"timed out after {timeout} s"
            except Stalled:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                code, tail = -1, (f"no progress: LIGGGHTS wrote nothing to screen.txt or log.liggghts "
                                  f"for {stall:g} s (a rank is stuck; INTRUDER_STALL_S sets this time); "
                                  "the run was ended")
        finally:
            if proc.poll() is None:  # an exception in this thread: leave nothing running
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()
            with _children_lock:
                _children.pop(proc.pid, None)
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
        if _stopping and code != 0:
            meta["error"] = f"interrupted: {_stopping[0]} (exit code {code})"
        elif tail:
            meta["error"] = tail
        else:
            meta["error"] = error or f"exit code {code}: {screen.read_text(errors='replace')[-2000:].strip()[-500:]}"
    write_json_atomic(out / "meta.json", meta)
    return meta
