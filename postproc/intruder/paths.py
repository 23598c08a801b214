"""Where things are: the driver, the decks, the source checkout, and the names of run folders.

One rule for every command of the package (the study runner, the report, the diagnosis, the
benchmarks): :func:`find_driver` and :func:`find_inputs` (docs/install.md).
"""
from __future__ import annotations

import os
import shutil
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
    for source, candidate in (
        ("--driver", driver),
        ("INTRUDER_DRIVER", os.environ.get("INTRUDER_DRIVER")),
    ):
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
    raise FileNotFoundError(
        f"{DRIVER_NAME} not found (tried --driver, INTRUDER_DRIVER, "
        f"{', '.join(tried)}): build it (cmake) or install it (cmake --install)"
    )


def find_inputs(inputs: str | Path | None = None, driver: str | Path | None = None) -> Path:
    """The folder of the decks (settle.in, drag.in, ...): `inputs` if given, else
    ``$INTRUDER_INPUTS``, else ``<prefix>/share/liggghts-intruder/inputs`` of the
    driver installed as ``<prefix>/bin/liggghts-intruder`` (the decks installed with
    it; `driver` defaults to :func:`find_driver`'s), else the checkout's ``inputs/``."""
    for source, candidate in (
        ("inputs", inputs),
        ("INTRUDER_INPUTS", os.environ.get("INTRUDER_INPUTS")),
    ):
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
    raise FileNotFoundError(
        "the decks (drag.in, settle.in) were not found: set INTRUDER_INPUTS or "
        f"install the driver with cmake --install (they go to <prefix>/{SHARED_INPUTS})"
    )


def packing_folder(packing: int) -> str:
    """The folder name of packing number `packing` (0 -> p00): the one naming rule of
    packings, in a study (packings/p00, k1000_v0.5/p00) and wherever else runs are kept."""
    if packing < 0:
        raise ValueError(f"packing must be >= 0, got {packing}")
    return f"p{packing:02d}"


def case_folder(k: float, v: float) -> str:
    """The folder name of the drag case (K, V) in a study: k1000_v0.25."""
    return f"k{k:g}_v{v:g}"
