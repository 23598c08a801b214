"""The diagnosis's simulator: the model's drags, settled and dragged by LIGGGHTS, cached on disk.

The drags of a setup live in ``<cache>/<setup>-<key>/drags/``, where the key hashes the setup,
the ``--set`` values **and the model itself**: the content of every deck in ``inputs/`` and of
the driver binary and styles library. A changed deck or a rebuilt driver therefore never
serves stale drags; it gets a new folder. ``setup.json`` there records what the key was made of.

The packings (the settles, a good part of a cache's run time) live in
``<cache>/<setup>-settle-<key>/packings/``, keyed the same way over the files a settle can
read: every deck but :data:`DRAG_ONLY_DECKS` (``drag.in``, which ``settle.in`` never reads),
the driver and the styles library. A change of what the drag writes or does then reruns the
drags on the packings already settled; any other deck change, a new deck included, resettles.

Each run is one folder (:func:`intruder.stage.run_stage`) holding ``meta.json``. A folder whose
``meta.json`` or ``series.csv`` cannot be read is a corrupt cache entry: it is named in the
log, removed and run again (never a traceback). One process at a time works in a run folder
(file locks), so several diagnoses and proofs may share a cache.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from ..decks import deck_defaults
from ..files import write_json_atomic
from ..paths import find_driver, find_inputs
from ..schema import INTRUDER_X, SPIN, TENSION, TETHER_X, TIME
from ..seeds import packing_seeds
from ..stage import package_version, run_stage

# drag-stage variables of every diagnosis drag: no force chains (not used, and they cost);
# the out-of-bed stop relaxed, because under the calibration's 0.13 m of grains an intruder can
# surface (the segregation the paper reports) and a recording would show that, not stop
DRAG_DEFAULTS = {"chains_every": 1000000, "out_of_bed": -20}
SERIES_COLUMNS = [
    TIME,
    TENSION,
    TETHER_X,
    INTRUDER_X,
]  # and the spin (SPIN), when the deck writes it
# decks only the drag stage reads: they do not enter the packings' key
DRAG_ONLY_DECKS = ("drag.in",)
# PREPARE: "a,b" in a drag's variables names those of them that act from the pour on: its
# packing is settled with them too (packings/<a=..._b=...>/pNNN), not read from the baseline's.
# An effect that changes what the contact history holds needs that: LIGGGHTS refuses a
# restart written with another history layout (epsd2's rolling spring), and grains that
# resist rolling also pour so. The drag's other variables (K, ramp, ...) stay drag-only.
PREPARE = "prepare"


class CacheError(RuntimeError):
    """A run of the model failed; the message names its folder and the error."""


def _key(d: dict) -> str:
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:12]


def _value_name(v) -> str:
    if isinstance(v, float):
        return "inf" if not np.isfinite(v) else f"{v:.6g}"
    return str(v)


def _name(variables: dict) -> str:
    """A folder name for a set of deck variables: name=value joined by _ in name order."""
    return "_".join(f"{k}={_value_name(v)}" for k, v in sorted(variables.items()))


def model_files(
    inputs: Path | None = None, driver: Path | None = None, stage: str = "drag"
) -> list[Path]:
    """The files whose content defines the model: the decks, the driver and its styles library.
    `stage` "settle": without :data:`DRAG_ONLY_DECKS` (what a packing can depend on)."""
    if stage not in ("drag", "settle"):
        raise ValueError(f"model_files: stage must be drag or settle (got {stage!r})")
    driver = Path(driver or find_driver())
    inputs = Path(inputs or find_inputs(driver=driver))  # the decks installed with it
    decks = sorted(inputs.glob("*.in"))
    if stage == "settle":
        decks = [f for f in decks if f.name not in DRAG_ONLY_DECKS]
    files = decks + [driver]
    lib = driver.parent / "libintruder_styles.so"
    if lib.exists():
        files.append(lib)
    return files


def model_hash(inputs: Path | None = None, driver: Path | None = None, stage: str = "drag") -> str:
    """SHA-256 (first 16 hex digits) over the names and contents of :func:`model_files`."""
    h = hashlib.sha256()
    for f in model_files(inputs, driver, stage):
        h.update(f.name.encode())
        h.update(f.read_bytes() if f.exists() else b"<missing>")
    return h.hexdigest()[:16]


def read_series(folder: Path) -> pd.DataFrame:
    """A drag's series.csv: the columns the diagnosis reads (:data:`SERIES_COLUMNS`, and the
    spin when written). Raises ValueError, OSError or a pandas ParserError if unusable."""
    s = pd.read_csv(folder / "series.csv", usecols=lambda c: c in SERIES_COLUMNS or c == SPIN)
    missing = [c for c in SERIES_COLUMNS if c not in s.columns]
    if missing:
        raise ValueError(f"no column(s) {', '.join(missing)}")
    if len(s) < 2 or not np.isfinite(s.to_numpy(float)).all():
        raise ValueError(f"{len(s)} rows, or non-finite values")
    return s


class Simulator:
    """Settles and drags of one setup, cached in `cache`/<setup>-<key>/; runs another cache
    already holds (`shared`: prepared set-ups, read-only) are read from there."""

    def __init__(
        self,
        cache: Path,
        setup: str = "calibration",
        settings: dict | None = None,
        jobs: int = 1,
        log=print,
        model: str | None = None,
        settle_model: str | None = None,
        shared: tuple | list = (),
    ):
        """`model`, `settle_model`: the hashes of the drag's and the settle's model files
        (default: :func:`model_hash` of the present decks and driver; given, e.g. in tests,
        `settle_model` defaults to `model`). `shared`: caches of the same layout (made by
        ``intruder-diagnose prepare``) whose finished runs are used as they are, never written."""
        self.setup = setup
        self.settings = dict(settings or {})
        self.model = model or model_hash()
        self.settle_model = settle_model or (model if model else model_hash(stage="settle"))
        self.root, self.settle_root = self.roots(cache)
        self.shared = [self.roots(c) for c in shared]
        for root, stage, h in (
            (self.root, "drag", self.model),
            (self.settle_root, "settle", self.settle_model),
        ):
            root.mkdir(parents=True, exist_ok=True)
            write_json_atomic(
                root / "setup.json",
                {
                    "setup": setup,
                    "settings": self.settings,
                    "stage": stage,
                    "model_hash": h,
                    "model_files": [str(f) for f in model_files(stage=stage)],
                    "package_version": package_version(),
                },
            )
        self.jobs = jobs
        self.log = log
        self.ran = 0  # LIGGGHTS runs started by this object (0: everything came from the cache)
        self._retried: set[str] = set()

    def roots(self, cache: Path) -> tuple[Path, Path]:
        """The drags' and the packings' folders of this setup, settings and model in `cache`."""
        return (
            Path(cache)
            / f"{self.setup}-{_key({'setup': self.setup, **self.settings, 'model': self.model})}",
            Path(cache)
            / (
                f"{self.setup}-settle-"
                f"{_key({'setup': self.setup, **self.settings, 'model': self.settle_model})}"
            ),
        )

    def _shared(self, folder: Path, root: Path, index: int) -> Path | None:
        """The finished counterpart of `folder` (under `root`, the own cache's drag or settle
        root) in a shared cache, or None. Read-only: nothing there is changed."""
        rel = folder.relative_to(root)
        for roots in self.shared:
            other = roots[index] / rel
            try:
                meta = json.loads((other / "meta.json").read_text())
            except (ValueError, OSError):
                continue
            if isinstance(meta, dict) and meta.get("status") == "ok":
                return other
        return None

    # ------------------------------------------------------------ folder state
    def _meta(self, folder: Path) -> dict | None:
        """meta.json of a run folder; None when absent; a corrupt one removes the folder."""
        m = folder / "meta.json"
        if not m.exists():
            return None
        try:
            meta = json.loads(m.read_text())
            if not isinstance(meta, dict):
                raise ValueError("not a JSON object")
            return meta
        except (ValueError, OSError) as e:
            self.log(f"diagnose: corrupt cache entry {m} ({e}); running it again")
            shutil.rmtree(folder, ignore_errors=True)
            return None

    def _done(self, folder: Path) -> bool:
        meta = self._meta(folder)
        return bool(meta) and meta.get("status") == "ok"

    def _failed(self, folder: Path) -> str | None:
        meta = self._meta(folder)
        return meta.get("error") if meta and meta.get("status") == "failed" else None

    @contextlib.contextmanager
    def _locked(self, folder: Path):
        """One process at a time per run folder (diagnoses and proofs may share a cache)."""
        folder.parent.mkdir(parents=True, exist_ok=True)
        with open(folder.parent / f".{folder.name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    # ------------------------------------------------------------------ runs
    def packing(self, p: int, variables: dict | None = None) -> Path:
        """Packing p settled by the baseline deck, or with `variables` (a prepared effect)."""
        folder = self.packing_folder(p, variables)
        shared = self._shared(folder, self.settle_root, 1)
        if shared is not None and (shared / "packing.restart").exists():
            return shared / "packing.restart"
        with self._locked(folder):
            if not self._done(folder) or not (folder / "packing.restart").exists():
                self.ran += 1
                meta = run_stage(
                    "settle",
                    folder,
                    {"setup": self.setup, **self.settings, **(variables or {}), **packing_seeds(p)},
                )
                if meta["status"] != "ok":
                    raise CacheError(
                        f"settle of packing {p} ({folder}) failed: {meta.get('error')}"
                    )
        return folder / "packing.restart"

    def finished_packing(self, p: int, variables: dict | None = None) -> Path | None:
        """The folder of packing `p` (settled with `variables`) where it is finished: a shared
        cache's, else this cache's; None when it is in neither."""
        folder = self.packing_folder(p, variables)
        shared = self._shared(folder, self.settle_root, 1)
        if shared is not None:
            return shared
        return folder if self._done(folder) else None

    def packing_folder(self, p: int, variables: dict | None = None) -> Path:
        return (
            self.settle_root
            / "packings"
            / (f"{_name(variables)}/" if variables else "")
            / f"p{p:03d}"
        )

    def cached(self, p: int, variables: dict) -> bool:
        """Whether the drag of packing `p` with `variables` is in the cache (or a shared one), finished."""
        return self.finished_drag(p, variables) is not None

    def finished_drag(self, p: int, variables: dict) -> Path | None:
        """The folder of the drag of packing `p` with `variables` where it is finished: a
        shared cache's, else this cache's; None when it is in neither."""
        folder = self.drag_folder(p, variables)
        shared = self._shared(folder, self.root, 0)
        if shared is not None:
            return shared
        return folder if self._done(folder) else None

    def drag_folder(self, p: int, variables: dict) -> Path:
        return self.root / "drags" / (_name(variables) if variables else "baseline") / f"p{p:03d}"

    def drag(self, p: int, variables: dict) -> pd.DataFrame:
        """The drag's series (time, tension, tether and intruder positions, and the intruder's
        spin when the deck writes it) of packing p."""
        folder = self.drag_folder(p, variables)
        shared = self._shared(folder, self.root, 0)
        if shared is not None:
            return read_series(shared)
        for attempt in (0, 1):
            if not self._done(folder):
                deck = {k: v for k, v in variables.items() if k != PREPARE}
                names = [n for n in str(variables.get(PREPARE, "")).split(",") if n]
                # outside this folder's lock (the packing takes its own)
                packing = self.packing(p, {n: deck[n] for n in names} or None)
                with self._locked(folder):
                    self._drag(p, deck, folder, packing)
            try:
                return read_series(folder)
            except (ValueError, OSError, pd.errors.ParserError) as e:
                if attempt:
                    raise CacheError(
                        f"drag {folder}: series.csv unreadable after a rerun ({e})"
                    ) from None
                self.log(
                    f"diagnose: corrupt cache entry {folder / 'series.csv'} ({e}); running it again"
                )
                shutil.rmtree(folder, ignore_errors=True)
        raise AssertionError("unreachable")

    def _drag(self, p: int, variables: dict, folder: Path, packing: Path) -> None:
        if self._done(folder):
            return
        # a failed run is tried again once per process (it may have failed under other
        # drag defaults); a second failure is final
        key = str(folder)
        if self._failed(folder) and key in self._retried:
            raise CacheError(f"drag {folder} failed: {self._failed(folder)}")
        self._retried.add(key)
        self.ran += 1
        meta = run_stage(
            "drag",
            folder,
            {
                "setup": self.setup,
                **self.settings,
                **DRAG_DEFAULTS,
                **variables,
                "packing": packing,
            },
        )
        if meta["status"] != "ok":
            raise CacheError(f"drag {folder} failed: {meta.get('error')}")

    def drags(self, jobs: list[tuple[int, dict]]) -> list[pd.DataFrame]:
        """Several drags, `self.jobs` at a time (the packings of the drags not yet finished
        settled first, so no packing is settled twice). While any of them is not finished, a
        tqdm bar on stderr counts the settles and drags."""
        from tqdm import tqdm

        packings = sorted({p for p, v in jobs if self.finished_drag(p, v) is None})
        missing = sum(self.finished_packing(p) is None for p in packings) + sum(
            self.finished_drag(p, v) is None for p, v in jobs
        )
        bar = tqdm(
            total=len(packings) + len(jobs),
            desc=f"diagnose: {missing} model runs to do",
            unit="run",
            file=sys.stderr,
            disable=missing == 0,
            ncols=100,
            ascii=not sys.stderr.isatty(),
            dynamic_ncols=False,
        )

        def counted(f):
            def run(*args):
                try:
                    return f(*args)
                finally:
                    bar.update(1)

            return run

        with bar, ThreadPoolExecutor(self.jobs) as pool:
            list(pool.map(counted(self.packing), packings))
            return list(pool.map(lambda j: counted(self.drag)(*j), jobs))

    def base_settings(self) -> dict:
        """The spring stiffness K, drag rate V and grain density rho the drag uses (the effects
        are relative to them): the decks' defaults for this setup (:func:`deck_defaults`), or
        the ``--set`` values."""
        base = deck_defaults(self.setup)
        return {k: float(self.settings.get(k, base[k])) for k in ("K", "V", "rho")}
