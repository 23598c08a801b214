"""One LIGGGHTS run = one folder.

:func:`run_stage` runs ``inputs/settle.in`` or ``inputs/drag.in`` with
``liggghts-intruder`` in a folder of its own and leaves there::

    log.liggghts     the LIGGGHTS log (kept: errors inside MPI runs can be lost on screen)
    screen.txt       the screen output
    settle.txt / drag.txt, packing.restart / series.csv   what the deck writes
    meta.json        every parameter, seeds, versions, wall time, grain count, status

``meta.json`` is written atomically (temporary file + rename) twice: with
``"status": "running"`` before the run, and ``"ok"`` or ``"failed"`` after it,
so a folder whose run died has no ``"ok"``. A run is failed when LIGGGHTS
exits non-zero or its log holds an ``ERROR`` line; the first such line is
stored as ``"error"``.
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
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
    it), else the checkout's ``inputs/``."""
    for source, candidate in (("inputs", inputs), ("INTRUDER_INPUTS", os.environ.get("INTRUDER_INPUTS"))):
        if candidate:
            path = Path(candidate).expanduser().resolve()
            if not (path / "drag.in").is_file():
                raise FileNotFoundError(f"{source} = {candidate}: no drag.in there")
            return path
    if driver is not None:
        shared = Path(driver).resolve().parent.parent / SHARED_INPUTS
        if (shared / "drag.in").is_file():
            return shared
    if CHECKOUT is not None:
        return CHECKOUT / "inputs"
    raise FileNotFoundError("the decks (drag.in, settle.in) were not found: set INTRUDER_INPUTS or "
                            f"install the driver with cmake --install (they go to <prefix>/{SHARED_INPUTS})")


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
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def first_error(*files: Path) -> str | None:
    for f in files:
        if f.exists():
            for line in f.read_text(errors="replace").splitlines():
                if line.startswith("ERROR"):
                    return line.strip()
    return None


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
    written) meta has ``status == "failed"`` and the error line.
    """
    driver = find_driver(driver)
    inputs = find_inputs(inputs, driver)
    if stage not in ("settle", "drag"):
        raise ValueError(f"stage must be 'settle' or 'drag', got {stage!r}")
    out = Path(out).resolve()  # LIGGGHTS runs with `out` as its working directory
    out.mkdir(parents=True, exist_ok=True)
    deck = Path(inputs) / f"{stage}.in"
    variables = {"inputs": str(Path(inputs).resolve()), "out": str(out),
                 **{k: (v.resolve() if isinstance(v, Path) else v) for k, v in variables.items()}}
    cmd = launcher_prefix(ranks, launcher) + [str(driver), "-in", str(deck), "-log", str(out / "log.liggghts"),
                                  "-screen", str(out / "screen.txt")]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    meta = {"stage": stage, "status": "running", "variables": {k: str(v) for k, v in variables.items()},
            "ranks": ranks, "command": cmd, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "host": platform.node(), "package_version": package_version(),
            "python": sys.version.split()[0]}
    write_json_atomic(out / "meta.json", meta)

    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    t0 = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=out, env=env, capture_output=True, text=True, timeout=timeout)
        code, tail = proc.returncode, (proc.stdout + proc.stderr)[-2000:]
    except subprocess.TimeoutExpired:
        code, tail = -1, f"timed out after {timeout} s"
    meta["wall_time_s"] = time.monotonic() - t0
    meta["exit_code"] = code
    meta["liggghts_version"] = liggghts_version(out / "log.liggghts")
    meta["summary"] = read_summary(out / f"{stage}.txt")
    if stage == "settle" and "grains" in meta["summary"]:
        meta["grain_count"] = int(meta["summary"]["grains"])
    error = first_error(out / "log.liggghts", out / "screen.txt")
    if code == 0 and error is None:
        meta["status"] = "ok"
    else:
        meta["status"] = "failed"
        meta["error"] = error or f"exit code {code}: {tail.strip()[-500:]}"
    write_json_atomic(out / "meta.json", meta)
    return meta
