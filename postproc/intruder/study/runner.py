"""The test programme as a study: expand, run (locally or on SLURM), resume.

A study is a folder::

    runs/<study>/study.json                    the programme (profile, cases, packings, setup)
    runs/<study>/manifest.json                 finished runs with checksums of their outputs
    runs/<study>/packings/p00/                 one settled packing per seed (settle stage)
    runs/<study>/k1000_v0.25/p00/              one drag: series.csv, drag.txt, meta.json, log
    runs/<study>/slurm/array.sh                the SLURM job array (``intruder.study slurm``)

Every packing is settled once and read by every (K, V) case (common random
numbers, see docs/decks.md). A run counts as finished only when the manifest
lists it with the SHA-256 of its outputs and those files still have that
checksum; a run killed at any moment (meta.json says "running", or no manifest
entry) is started again from an empty folder. The manifest is rewritten
atomically (temporary file + rename) under a lock, so concurrent local jobs
and SLURM array tasks can share it.

A run goes into a folder of a temporary name (``.p00.part`` beside ``p00``) and is renamed
to its own only after :func:`intruder.stage.verify_outputs` found everything it writes whole;
a resume verifies, not trusts, the manifest: the checksums of a finished run, and for a
packing a read-back of its restart file. A file the runner cannot write (a full disk, a
folder made read-only) fails that run with a message naming the file; on a full or
read-only file system no further run is started, and the study resumes once it is fixed.

One runner per packing: ``run`` holds an exclusive lock
(``locks/pNN.lock``, ``fcntl.flock``) on every packing it runs, for the whole
run; a second runner on the same packings is refused with a message naming
the holder (PID, host, start time). SLURM array tasks lock one packing each
and so run side by side. A run folder whose meta.json says ``running`` is
checked before it is redone: a live run there is refused, a dead one cleared
(``intruder.process.check_run_folder``). SIGTERM, SIGINT and SIGHUP end every LIGGGHTS
process group the runner started (``intruder.process.end_children_on_signals``).

Progress: a tqdm bar in run-seconds (the measured wall time of the finished
runs plus :func:`eta_seconds` for the rest, from every run measured before, the study's
archive included: each drag at the median of its own case's measured drags, else by its
simulated time 1/V), with one line per finished run.

    intruder-study run    --study runs/ci     --profile ci  [--jobs 2] [--ranks 1] [--driver EXE]
    intruder-study slurm  --study runs/paper  --profile paper --ranks 4 [--account A --mem 4G ...]
    intruder-study status --study runs/ci
    intruder-study export --study runs/ci [--out runs/ci/study.nc]   (intruder.studyfile)

SLURM (:meth:`Study.write_slurm`, docs/study.md): ``slurm/array.sh`` carries the driver and
the decks as absolute paths, logs ``slurm/task_%A_%a.out`` opened in append mode (a requeued
task adds to its log), a time limit from the measured cost (:func:`task_estimate`) times
:data:`SLURM_MARGIN`, and a checksum of itself, so that rerunning the command never
overwrites a hand-edited script (it writes ``array.sh.new`` beside it and says so).
"""
from __future__ import annotations

import argparse
import contextlib
import errno
import fcntl
import hashlib
import itertools
import json
import math
import os
import platform
import re
import shlex
import shutil
import statistics
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from .. import __version__, add_version_option
from ..decks import deck_rules, deck_variables, drag_limits, rule_violation
from ..files import (
    RunFileError,
    WriteError,
    changed_output,
    free_bytes,
    read_json,
    sha256,
    write_error,
    write_json_atomic,
)
from ..paths import case_folder, find_driver, find_inputs, packing_folder
from ..process import (
    RunInterrupted,
    check_run_folder,
    end_children_on_signals,
    slurm_context,
    stall_seconds,
    stopping,
)
from ..seeds import packing_seeds
from ..stage import check_packing, run_stage
from .. import archive as compact

# Table 2 of the paper
PAPER_RATES = [0.25, 0.5, 1, 2, 4, 8, 16, 32]  # m/s
PAPER_STIFFNESSES = [100, 1000, 10000, 100000]  # N/m (0.1, 1, 10, 100 kN/m)

# A small parametric bed for CI: 8 x 8 diameters, 6 cm of cover
SMALL_BED = {
    "n_cells_x": 8,
    "n_cells_y": 8,
    "cover": 0.06,
    "z_start": 0.04,
    "x_start": 2,
    "y_start": 4,
    "x_stop_d": 5,
}

# The paper's bed: delta = 25 mm; dense 1 pours and settles it frictionless (mu_dense 0) and
# restores Table 1's friction before the intruder is released; phi_fill 0.65 sizes the grain
# count for 0.51 m of cover at that density. A frictionless bed creeps for seconds, so the
# damping starts once the kinetic energy is below 1e3 x the settled limit (after the pour has
# collapsed) at 40 /s, and the settle may take 8 s of simulated time. The frictionless bed is
# then tapped 150 times (one 0.05 s sine cycle of the base's acceleration at 3 g, 0.05 s of
# rest): the window of Fig. 2b reaches from the base to 3 delta above the intruder, which at
# delta = 25 mm holds the base's loose first layer in 7 delta of height; untapped it reads
# 0.636-0.639 (4 packings), on packing 0 0.6385 after 50 taps and 0.6432 after 150
# (docs/reconciliation.md).
PAPER_BED = {
    "delta": 0.025,
    "dense": 1,
    "phi_fill": 0.65,
    "damp_from": 1e3,
    "settle_max": 8,
    "damp_rate": 40,
    "taps": 150,
}
# the reconciliation's dense 25 mm bed (hypotheses' d25_dense): the paper bed without the taps
DENSE_BED = {k: v for k, v in PAPER_BED.items() if k != "taps"}

PROFILES = {
    # a handful of small runs, minutes in all
    "ci": {
        "setup": "parametric",
        "rates": [0.5, 4],
        "stiffnesses": [1000, 100000],
        "packings": 1,
        "variables": SMALL_BED,
    },
    # all 32 cases on one packing of the paper's domain (measured cost: docs/study.md)
    "laptop": {
        "setup": "parametric",
        "rates": PAPER_RATES,
        "stiffnesses": PAPER_STIFFNESSES,
        "packings": 1,
        "variables": {},
    },
    # the laptop profile on four packings: every figure with error bars (docs/reconciliation.md)
    "laptop4": {
        "setup": "parametric",
        "rates": PAPER_RATES,
        "stiffnesses": PAPER_STIFFNESSES,
        "packings": 4,
        "variables": {},
    },
    # exactly Table 2 on the paper's domain: 640 drags, for a cluster
    "paper": {
        "setup": "parametric",
        "rates": PAPER_RATES,
        "stiffnesses": PAPER_STIFFNESSES,
        "packings": 20,
        "variables": {},
    },
    # the paper's bed (docs/reconciliation.md): Table 2 on 25 mm grains (the calibration's size)
    # in the 20 delta x 20 delta domain, poured and settled frictionless (bulk solid fraction
    # 0.65, the paper's initial value), then Table 1's friction; eight packings
    "paperbed": {
        "setup": "parametric",
        "rates": PAPER_RATES,
        "stiffnesses": PAPER_STIFFNESSES,
        "packings": 8,
        "variables": PAPER_BED,
    },
    # Section 2.3: "increasing the stiffness beyond 100 kN/m had a negligible effect": Table 2's
    # rates at 1000 kN/m on the programme's first four packings (--packings-from the programme)
    "stiff": {
        "setup": "parametric",
        "rates": PAPER_RATES,
        "stiffnesses": [1000000],
        "packings": 4,
        "variables": {},
    },
    # Fig. 5: the (8 m/s, 1 kN/m) drag with grain and chain frames every 2 ms (4 samples), on
    # the programme's first four packings (the same seeds: `--packings-from` the programme)
    "figure5": {
        "setup": "parametric",
        "rates": [8.0],
        "stiffnesses": [1000],
        "packings": 4,
        "variables": {},
        "drag_variables": {"dump_every": 4},
    },
    # the calibration drag of Section 2.2.3 (Fig. 3: 1 m/s, 20 kN/m, 25 mm grains, 2.1 kPa)
    # on eight packings of the calibration box. Under its 0.13 m of cover the intruder can rise
    # to the free surface (the segregation the paper names); the paper drags it on to
    # x = 0.9 m whatever its height, so the drag does not stop there (out_of_bed far above)
    "calibration": {
        "setup": "calibration",
        "rates": [1.0],
        "stiffnesses": [20000],
        "packings": 8,
        "variables": {},
        "drag_variables": {"out_of_bed": -1000},
    },
}


class StudyError(ValueError):
    """A study cannot be used as asked; the message names the folder or argument and what to do."""


#: at most this many packings: each is a settle of minutes and its drags (the paper's 20)
MAX_PACKINGS = 1000
#: set by the runner for every run: not a programme variable
RUN_VARIABLES = {"setup", "inputs", "out", "packing", "seed", "seed_sizes", "K", "V"}


def check_programme(programme: dict, where: str, inputs: Path | None = None) -> None:
    """StudyError naming the entry of `programme` (a study.json) that no run could use."""

    def number_list(key):
        values = programme[key]
        if not isinstance(values, list) or not values:
            raise StudyError(
                f"{where}: {key!r} must be a non-empty list of numbers, got {values!r}"
            )
        for x in values:
            if (
                isinstance(x, bool)
                or not isinstance(x, (int, float))
                or not math.isfinite(x)
                or x <= 0
            ):
                raise StudyError(f"{where}: {key!r} holds {x!r}: every value must be a number > 0")
        return values

    try:
        inputs = find_inputs(inputs)
    except FileNotFoundError:
        inputs = None
    setup = programme["setup"]
    setups = (
        sorted(p.name[6:-3] for p in inputs.glob("setup_*.in"))
        if inputs
        else ["parametric", "calibration"]
    )
    if setup not in setups:
        raise StudyError(
            f"{where}: setup {setup!r} is not a set-up of the decks; one of {', '.join(setups)}"
        )
    rates, stiffnesses = number_list("rates"), number_list("stiffnesses")
    packings = programme["packings"]
    if (
        isinstance(packings, bool)
        or not isinstance(packings, int)
        or not 1 <= packings <= MAX_PACKINGS
    ):
        raise StudyError(
            f"{where}: 'packings' must be a whole number from 1 to {MAX_PACKINGS}, got {packings!r}"
        )
    variables = programme["variables"]
    if not isinstance(variables, dict):
        raise StudyError(
            f"{where}: 'variables' must be an object of NAME: VALUE, got {variables!r}"
        )
    if inputs is None:
        return
    known = deck_variables(inputs)
    rules = deck_rules(inputs, setup)
    for name, value in variables.items():
        if name in RUN_VARIABLES:
            raise StudyError(
                f"{where}: 'variables' sets {name}, which the runner sets for every run"
            )
        if name not in known:
            raise StudyError(f"{where}: 'variables' sets {name}, not a variable of the decks")
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise StudyError(
                f"{where}: 'variables' {name} = {value!r}: a number or a word is expected"
            )
        for deck, rule in rules.get(name, []):
            why = rule_violation(rule, str(value))
            if why:
                raise StudyError(
                    f"{where}: 'variables' {name} = {value!r} {why} ({deck.rstrip(':')})"
                )
    limits = drag_limits(setup, variables, inputs)
    if limits:
        for key, values, bound, unit in (
            ("rates", rates, limits["V_max"], "m/s"),
            ("stiffnesses", stiffnesses, limits["K_max"], "N/m"),
        ):
            over = [x for x in values if x > bound]
            if over:
                what = (
                    "moves the tether more than 0.1 of the smallest grain diameter per timestep"
                    if key == "rates"
                    else "gives the intruder a period on the spring under 10 timesteps"
                )
                raise StudyError(
                    f"{where}: {key!r} holds {over[0]!r} {unit}, which {what} "
                    f"(dt = {limits['dt']:.3g} s): at most {bound:.4g} {unit}"
                )


@dataclass(frozen=True)
class Run:
    """One unit of work: a settle (case None) or a drag of packing `packing`."""

    packing: int
    k: float | None = None
    v: float | None = None

    @property
    def is_settle(self) -> bool:
        return self.k is None

    @property
    def key(self) -> str:
        p = packing_folder(self.packing)
        return f"packings/{p}" if self.is_settle else f"{case_name(self.k, self.v)}/{p}"


def run_weight(run: Run) -> float:
    """Expected cost of a drag relative to others: its simulated time, the fixed distance
    over the drag rate, so proportional to 1/V (settles are estimated separately)."""
    return 1.0 / abs(run.v)


def eta_seconds(finished: list[tuple[Run, float]], remaining: list[Run]) -> float:
    """Remaining wall time from the runs measured so far [(run, wall s)]: settles at the
    mean settle time; a drag at the median wall time of the measured drags of its own case
    (K, V) where there are any, else at the measured wall time per unit of run_weight.

    A drag's cost is not 1/V alone: the tether travels the domain plus the spring's final
    extension T/K, and a run has a fixed start-up. On the programme's stated bed (median CPU
    time over 11 packings) the 0.1 kN/m drags cost 2.4-4.5 times the 100 kN/m ones at the same
    rate; after a packing's first eight drags (the softest spring comes first) 1/V alone put
    the other 24 at 2.5 times their cost (benchmarks/study_eta.py).
    """
    settles = [w for r, w in finished if r.is_settle]
    drags = [(r, w) for r, w in finished if not r.is_settle]
    per_settle = sum(settles) / len(settles) if settles else 0.0
    per_weight = (
        (sum(w for _, w in drags) / sum(run_weight(r) for r, _ in drags)) if drags else None
    )
    per_case: dict[tuple, list[float]] = {}
    for r, w in drags:
        per_case.setdefault((r.k, r.v), []).append(w)
    eta = 0.0
    for r in remaining:
        if r.is_settle:
            eta += per_settle
        elif (r.k, r.v) in per_case:
            eta += statistics.median(per_case[(r.k, r.v)])
        elif per_weight is not None:
            eta += per_weight * run_weight(r)
        else:  # no drag finished yet: a drag costs about one settle per nominal second
            eta += per_settle * run_weight(r)
    return eta


#: the measured cost of one packing of the paper's domain with the decks' defaults (setup
#: parametric, no variables: 10 mm grains, 27 546 of them; the laptop, laptop4 and paper
#: profiles) when a study has none of its own: packing p01 of the laptop4 study on a quiet
#: machine, 1 rank (results/study/laptop4: settle 603 s, its 32 drags 3717 s over a total
#: run_weight of 31.875)
DEFAULT_BED_COST = {
    "settle_s": 603.0,
    "drag_s_per_weight": 3717.0 / 31.875,
    "ranks": 1,
    "source": "the paper's domain with the decks' defaults, measured on a quiet "
    "machine (results/study/laptop4, packing p01: settle 603 s, 32 drags "
    "3717 s, 1 rank)",
}
#: a SLURM task's time limit is this many times its estimate (cluster cores differ from the
#: measuring machine, and the machine that measured varied by 2.5x under load), at least
#: SLURM_MIN_MINUTES, rounded up to whole minutes
SLURM_MARGIN = 2.0
SLURM_MIN_MINUTES = 10


def case_name(k: float, v: float) -> str:
    return case_folder(k, v)


def expand(programme: dict) -> list[Run]:
    """Settles first (one per packing), then every (packing, K, V) drag."""
    settles = [Run(p) for p in range(programme["packings"])]
    drags = [
        Run(p, float(k), float(v))
        for p, k, v in itertools.product(
            range(programme["packings"]), programme["stiffnesses"], programme["rates"]
        )
    ]
    return settles + drags


def outputs(run: Run) -> list[str]:
    return (
        ["packing.restart", "packing.restart.in", "settle.txt", "meta.json"]
        if run.is_settle
        else ["series.csv", "fast.csv", "drag.txt", "meta.json"]
    )


#: how long a packing's lock is waited for before the runner holding it is named: a runner
#: killed outright leaves it held for a moment by a child between its fork and its exec
#: (seen in 1-2 of 12-16 runners killed the moment their first drag started), which the
#: kernel then ends with its parent
LOCK_GRACE_S = 2.0


def _flock_within(f, seconds: float) -> None:
    """An exclusive flock on the open file `f`, tried until `seconds` have passed;
    BlockingIOError if it is still held then."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        except BlockingIOError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.05)


class Study:
    """A study folder: its programme, its manifest, and how to run its runs."""

    def __init__(self, root: Path, programme: dict | None = None, archive: Path | None = None):
        self.root = Path(root).resolve()
        if self.root.exists() and not self.root.is_dir():
            raise StudyError(f"--study {root}: is a file, not a study folder")
        # compact results (intruder.archive), committed: a run archived there is
        # finished even when its folder is gone, and is not run again
        self.archive = Path(archive).resolve() if archive else None
        stored = self.root / "study.json"
        hint = (
            "; it is the study's programme, written once: restore it, or start the study "
            "again in a new --study folder"
        )
        if programme is None:
            if not stored.exists():
                raise StudyError(
                    f"{stored} does not exist: {self.root} is not a study; "
                    "give --profile to create it"
                )
            programme = read_json(stored, hint)
        elif stored.exists():
            old = read_json(stored, hint)
            if old != json.loads(json.dumps(programme)):
                name = next(
                    (n for n, p in PROFILES.items() if json.loads(json.dumps(p)) == old), None
                )
                raise StudyError(
                    f"{self.root} holds a different programme ({stored}"
                    f"{', profile ' + name if name else ''}); leave out --profile to "
                    "go on with it, or use another --study folder"
                )
        for key in ("setup", "rates", "stiffnesses", "packings", "variables"):
            if key not in programme:
                raise StudyError(f"{stored}: no {key!r} in the programme{hint}")
        check_programme(programme, str(stored))
        if self.archive is not None and self.archive.exists() and not self.archive.is_dir():
            raise StudyError(f"--archive {archive}: is a file, not a folder of compact results")
        self.programme = programme
        self._verified: set[str] = set()  # packings read back by this runner
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            if not stored.exists():
                write_json_atomic(stored, programme)
        except OSError as e:
            raise StudyError(f"--study {root}: cannot write there ({e.strerror})") from None
        except WriteError as e:
            raise StudyError(f"--study {root}: {e}") from None
        if not os.access(self.root, os.W_OK):
            raise StudyError(f"--study {root}: not writable")
        self._lock = threading.Lock()

    # -- one runner per packing ---------------------------------------------
    @contextlib.contextmanager
    def packing_locks(self, packings: list[int]):
        """Exclusive locks on `packings` for the whole block, or StudyError naming the holder."""
        folder = self.root / "locks"
        folder.mkdir(exist_ok=True)
        held = []
        try:
            for p in sorted(packings):
                f = open(folder / f"p{p:02d}.lock", "a+")
                try:
                    _flock_within(f, LOCK_GRACE_S)
                except BlockingIOError:
                    f.seek(0)
                    holder = f.read().strip() or "unknown"
                    f.close()
                    raise StudyError(
                        f"{self.root}: packing p{p:02d} is being run by another runner "
                        f"({holder}); wait for it to finish or end it (a second runner "
                        "would run the same runs)"
                    ) from None
                except OSError as e:  # ENOSYS, ENOLCK, EOPNOTSUPP: no flock on this file system
                    f.close()
                    raise StudyError(
                        f"{folder}: cannot lock {f.name} ({e.strerror}): this file system "
                        "does not support flock (Lustre mounted without -o flock, or NFS "
                        "without locking); mount it with locking or put the study on "
                        "another file system (docs/study.md, 'Locks on a shared file "
                        "system')"
                    ) from None
                f.seek(0)
                f.truncate()
                f.write(
                    f"pid {os.getpid()} on {platform.node()}, started "
                    f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n"
                )
                f.flush()
                held.append(f)
            yield
        finally:
            for f in held:
                f.close()  # closing releases the lock

    # -- manifest -----------------------------------------------------------
    def _manifest_path(self) -> Path:
        return self.root / "manifest.json"

    def _update_manifest(self, key: str, entry: dict | None) -> None:
        """Add (or drop, entry None) one run, atomically, under a file lock."""
        try:
            lock = open(self.root / "manifest.lock", "w")
        except OSError as e:
            raise write_error(e, str(self.root / "manifest.lock")) from None
        with self._lock, lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            manifest = self.manifest()
            path = self._manifest_path()
            if entry is None:
                manifest.pop(key, None)
            else:
                manifest[key] = entry
            write_json_atomic(path, manifest)

    def manifest(self) -> dict:
        path = self._manifest_path()
        if not path.exists():
            return {}
        return read_json(
            path,
            "; it lists the finished runs with their checksums (written "
            "atomically, so something else changed it): remove it, and every "
            "run is checked and run again",
        )

    def is_done(self, run: Run, manifest: dict | None = None, verify: bool = False) -> bool:
        """Whether `run` is finished: the manifest lists it as ok with the SHA-256 of every
        output, and the files still have those. With `verify`, a packing is also read back
        (check_packing, once per runner): the manifest is not trusted on its own."""
        entry = (manifest if manifest is not None else self.manifest()).get(run.key)
        if not isinstance(entry, dict) or entry.get("status") != "ok":
            return False
        digests = entry.get("sha256")
        if not isinstance(digests, dict) or not set(outputs(run)) <= set(digests):
            return False  # recorded before the run wrote all it writes now, or damaged: rerun
        folder = self.root / run.key
        if changed_output(folder, digests) is not None:
            return False
        if verify and run.is_settle and run.key not in self._verified:
            if check_packing(folder / "packing.restart") is not None:
                return False
            self._verified.add(run.key)
        return True

    # -- running --------------------------------------------------------------
    def variables(self, run: Run) -> dict:
        """The deck variables of a run: the programme's `variables` for both stages, its
        `drag_variables` (e.g. dump_every) for the drags only, the seeds or K, V, packing."""
        v = {"setup": self.programme["setup"], **self.programme["variables"]}
        if run.is_settle:
            v.update(packing_seeds(run.packing))
        else:
            v.update(self.programme.get("drag_variables", {}))
            v.update(
                {
                    "K": run.k,
                    "V": run.v,
                    "packing": self.root / Run(run.packing).key / "packing.restart",
                }
            )
        return v

    def adopt_packings(self, other: Path, out=sys.stdout) -> list[int]:
        """Take the finished packings of study `other` whose settle ran with exactly the
        variables this study's settle would use (the same set-up, variables and seeds: the same
        bed), instead of settling them again: their folders are copied and recorded here.
        Returns the packings adopted."""
        donor = Study(other)
        donor_manifest, adopted = donor.manifest(), []
        for p in range(self.programme["packings"]):
            run = Run(p)
            if self.is_done(run) or not donor.is_done(run, donor_manifest):
                continue
            meta = read_json(donor.root / run.key / "meta.json")
            theirs = {
                k: v for k, v in meta.get("variables", {}).items() if k not in ("inputs", "out")
            }
            ours = {k: str(v) for k, v in self.variables(run).items()}
            if theirs != ours:
                continue
            target = self.root / run.key
            if target.exists():
                shutil.rmtree(target)
            shutil.copytree(donor.root / run.key, target)
            self._update_manifest(run.key, donor_manifest[run.key])
            adopted.append(p)
        if adopted:
            print(
                f"{self.root}: packings {', '.join(packing_folder(p) for p in adopted)} adopted from "
                f"{donor.root} (the same settle)",
                file=out,
            )
        return adopted

    def part_folder(self, run: Run) -> Path:
        """The folder of a temporary name a run works in (``k1000_v1/.p00.part``) until its
        outputs are verified; a failed or interrupted run stays there."""
        folder = self.root / run.key
        return folder.with_name(f".{folder.name}.part")

    def execute(
        self, run: Run, ranks: int = 1, launcher: str = "mpirun", driver: Path | None = None
    ) -> dict:
        """Run one run from an empty folder of a temporary name, rename it to its own once
        its outputs are verified whole, and record it in the manifest. A file that cannot be
        written raises WriteError; nothing half-written is recorded."""
        folder = self.root / run.key
        part = self.part_folder(run)
        for where in (folder, part):
            found = check_run_folder(where)  # a live run there (an orphan) is refused
            if found:  # a dead run cleared (one a requeued SLURM task left on another node too)
                print(f"intruder-study: {found}", file=sys.stderr, flush=True)
        self._update_manifest(run.key, None)
        try:
            for old in (part, folder):
                if old.exists():
                    shutil.rmtree(old)
        except OSError as e:
            raise write_error(e) from None
        meta = run_stage(
            "settle" if run.is_settle else "drag",
            part,
            self.variables(run),
            ranks=ranks,
            driver=driver,
            launcher=launcher,
        )
        if meta["status"] != "ok":
            free = free_bytes(part)
            if free is not None and free < (1 << 20):  # what failed it fails every further run
                raise WriteError(
                    f"{run.key} failed ({meta.get('error')}) on a file system with "
                    f"{free} bytes free: free space, then run again (what finished "
                    "is kept, the rest resumes)",
                    errno.ENOSPC,
                )
            return meta
        # the folder under its own name, with its own paths in meta.json
        meta = json.loads(json.dumps(meta).replace(str(part), str(folder)))
        try:
            os.replace(part, folder)
        except OSError as e:
            raise write_error(e, str(folder)) from None
        write_json_atomic(folder / "meta.json", meta)
        if self.archive is not None:
            try:
                compact.save(self.archive, run.key, folder, extra={"packing": run.packing})
            except OSError as e:
                raise write_error(e) from None
        digests = {name: sha256(folder / name) for name in outputs(run)}
        self._update_manifest(
            run.key,
            {"status": "ok", "sha256": digests, "wall_time_s": meta["wall_time_s"], "ranks": ranks},
        )
        self._verified.add(run.key)
        return meta

    def pending(self, packings: list[int] | None = None, verify: bool = False) -> list[Run]:
        manifest = self.manifest()
        todo = [r for r in expand(self.programme) if not self.is_done(r, manifest, verify)]
        if self.archive is not None:  # archived drags are done; settle only what a drag reads
            archived = compact.keys(self.archive, verified=True)
            todo = [r for r in todo if r.is_settle or r.key not in archived]
            need = {r.packing for r in todo if not r.is_settle}
            todo = [r for r in todo if not r.is_settle or r.packing in need]
        if packings is not None:
            todo = [r for r in todo if r.packing in packings]
        return todo

    def run(
        self,
        jobs: int = 1,
        ranks: int = 1,
        packings: list[int] | None = None,
        launcher: str = "mpirun",
        out=None,
    ) -> int:
        """Run everything not yet finished; settles before the drags that read them.

        Returns the number of failed runs. Progress with an ETA goes to `out` (default stderr).
        """
        out = sys.stderr if out is None else out
        job = slurm_context()
        if job is not None:  # the log of a requeued task holds every attempt (--open-mode=append)
            print(
                f"intruder-study run: {self.root}, packings {packings or 'all'}, on "
                f"{platform.node()}, SLURM job {job['job_id']} (array {job['array_job_id']} task "
                f"{job['array_task_id']}), restart {job['restart_count']}",
                file=out,
                flush=True,
            )
        if jobs < 1:
            raise StudyError(f"--jobs must be >= 1, got {jobs}")
        if ranks < 1:
            raise StudyError(f"--ranks must be >= 1, got {ranks}")
        all_packings = list(range(self.programme["packings"]))
        for p in packings or []:
            if p not in all_packings:
                raise StudyError(f"--packing {p}: the study has packings 0 .. {all_packings[-1]}")
        end_children_on_signals()
        with self.packing_locks(packings if packings is not None else all_packings):
            return self._run(jobs, ranks, packings, launcher, out)

    def _run(self, jobs, ranks, packings, launcher, out) -> int:
        from tqdm import tqdm

        todo = self.pending(packings, verify=True)
        total = len(todo)
        if total == 0:
            print(f"{self.root}: nothing to do, every run is finished", file=out)
            return 0
        done = failed = 0
        # the estimate starts from every run measured before (this study's earlier runs and
        # its archive, at this many ranks as task_estimate counts them), and the runs of this
        # call join them as they finish
        pending_keys = {r.key for r in todo}
        finished: list[tuple[Run, float]] = [
            (r, w * max(1.0, r0 / ranks))
            for r, w, r0 in self.measured_runs()[0]
            if r.key not in pending_keys
        ]
        remaining = list(todo)
        # progress in run-seconds: the wall time of the finished runs plus the estimate of
        # the rest (eta_seconds), so tqdm's rate is the runs' parallelism
        # and its remaining time is eta_seconds over that
        bar = tqdm(
            total=None,
            file=out,
            unit="run-s",
            smoothing=0,
            mininterval=0,
            ascii=not getattr(out, "isatty", lambda: False)(),
            dynamic_ncols=False,
            ncols=100,
            bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} run-s [{elapsed}<{remaining}]{postfix}",
        )
        if finished:
            bar.total = math.ceil(eta_seconds(finished, remaining))
            bar.refresh()

        def progress(run: Run, meta: dict) -> None:
            nonlocal done, failed
            done += 1
            failed += meta["status"] != "ok"
            remaining.remove(run)
            wall = meta.get("wall_time_s")
            if wall is not None:
                finished.append((run, float(wall)))
            # the total first: updated after, n could pass the total of the last estimate
            # (a run that took longer than estimated) and tqdm warns that it clamps the bar
            bar.total = math.ceil(bar.n + float(wall or 0.0) + eta_seconds(finished, remaining))
            if wall is not None:
                bar.update(float(wall))
            status = "ok" if meta["status"] == "ok" else f"FAILED: {meta.get('error')}"
            bar.set_postfix_str(f"{done}/{total} runs", refresh=False)
            bar.write(f"{done}/{total} {run.key}: {status}", file=out)
            bar.refresh()
            if hasattr(out, "flush"):
                out.flush()

        halted: list[str] = []  # a full or read-only file system: no further run is started

        def result(f, run: Run) -> dict:
            try:
                try:
                    return f.result()
                except OSError as e:  # clearing or renaming a run's folder
                    raise write_error(e) from None
            except WriteError as e:
                if e.disk_wide and not halted:
                    halted.append(str(e))
                return {"status": "failed", "error": str(e)}
            except RunInterrupted as e:
                return {"status": "failed", "error": str(e)}
            except RuntimeError as e:  # a live run in its folder (check_run_folder)
                return {"status": "failed", "error": str(e)}

        # packing after packing: a packing's drags start as soon as its settle is done, and
        # before the settles of later packings, so finished packings (not half of every case)
        # accumulate, and an interrupted study leaves few settled packings whose drags are
        # still to do (a settle's restart file is not archived)
        manifest = self.manifest()
        settled = {
            r.packing for r in expand(self.programme) if r.is_settle and self.is_done(r, manifest)
        }
        order = {r: i for i, r in enumerate(todo)}
        waiting: dict[int, list[Run]] = {}
        ready: list[Run] = []
        for r in todo:
            if r.is_settle or r.packing in settled:
                ready.append(r)
            else:
                waiting.setdefault(r.packing, []).append(r)
        try:
            with ThreadPoolExecutor(max_workers=jobs) as pool:
                running: dict = {}
                while ready or running:
                    ready.sort(key=lambda r: (r.packing, order[r]))
                    if halted:
                        for r in ready:
                            progress(r, {"status": "failed", "error": f"not started: {halted[0]}"})
                        ready.clear()
                    while ready and len(running) < jobs:
                        r = ready.pop(0)
                        running[pool.submit(self.execute, r, ranks, launcher)] = r
                    finished_now, _ = wait(running, return_when=FIRST_COMPLETED)
                    for f in finished_now:
                        r = running.pop(f)
                        meta = result(f, r)
                        progress(r, meta)
                        if not r.is_settle:
                            continue
                        drags = waiting.pop(r.packing, [])
                        if meta["status"] == "ok" and not stopping() and not halted:
                            ready.extend(drags)
                        else:  # a drag needs its packing: those of a failed settle are not started
                            for d in drags:
                                progress(
                                    d,
                                    {
                                        "status": "failed",
                                        "error": "not started: packing "
                                        f"{packing_folder(d.packing)} failed",
                                    },
                                )
        finally:
            bar.close()
        if halted:
            print(f"intruder.study: stopped: {halted[0]}", file=sys.stderr)
        return failed

    def rearchive(self, out=sys.stdout) -> int:
        """Archive every finished run of the study folder again (its compact result from its
        full outputs, with the measures of the present code). Returns the runs archived."""
        if self.archive is None:
            raise StudyError("rearchive needs --archive DIR")
        manifest = self.manifest()
        done = [r for r in expand(self.programme) if self.is_done(r, manifest)]
        for r in done:
            compact.save(self.archive, r.key, self.root / r.key, extra={"packing": r.packing})
        print(
            f"{self.root}: {len(done)} finished runs archived again into {self.archive}", file=out
        )
        return len(done)

    # -- SLURM ----------------------------------------------------------------
    def measured_runs(
        self, cost_from: Path | None = None
    ) -> tuple[list[tuple[Run, float, int]], str]:
        """The finished runs with a measured wall time [(run, wall s, ranks)] the cost model
        can use, and where they come from: this study's manifest and its archive (a run in
        both counted once, as the manifest has it), else `cost_from` (a study folder or an
        archive of the same bed)."""

        def from_manifest(study: "Study") -> dict:
            out = {}
            manifest = study.manifest()
            for r in expand(study.programme):
                e = manifest.get(r.key)
                if e and e.get("status") == "ok" and e.get("wall_time_s"):
                    out[r.key] = (r, float(e["wall_time_s"]), int(e.get("ranks", 1)))
            return out

        def from_archive(folder: Path) -> dict:
            out = {}
            for key in sorted(compact.keys(folder)):
                try:
                    meta = compact.load(folder, key)["meta"]
                except RunFileError:  # cut short: not a finished run (pending() redoes it)
                    continue
                if not meta.get("wall_time_s"):
                    continue
                packing = int(key.rsplit("/p", 1)[1])
                if meta.get("stage") == "settle":
                    r = Run(packing)
                else:
                    s = meta.get("summary", {})
                    r = Run(packing, float(s.get("K_N_per_m", 0)), float(s.get("V_m_per_s", 1)))
                out[key] = (r, float(meta["wall_time_s"]), int(meta.get("ranks", 1)))
            return out

        own = from_manifest(self)
        archived = (
            from_archive(self.archive) if self.archive is not None and self.archive.exists() else {}
        )
        found = list({**archived, **own}.values())
        if found:
            where = [f"the finished runs of this study ({len(own)})"] if own else []
            where += [f"the runs archived in {self.archive} ({len(archived)})"] if archived else []
            return found, " and ".join(where)
        if cost_from is not None:
            cost_from = Path(cost_from)
            found = list(
                (
                    from_manifest(Study(cost_from))
                    if (cost_from / "study.json").exists()
                    else from_archive(cost_from)
                ).values()
            )
            if not found:
                raise StudyError(f"--cost-from {cost_from}: no finished run with a wall time there")
            return found, f"the runs of {cost_from} ({len(found)})"
        return [], ""

    def task_estimate(self, ranks: int = 1, cost_from: Path | None = None) -> tuple[float, str]:
        """The wall time [s] of one array task (a packing's settle and all its drags, from an
        empty folder) and how it was estimated: :func:`eta_seconds` over the measured runs
        (:meth:`measured_runs`; a run measured on r0 ranks counts r0 / `ranks` times its wall
        time when the task has fewer ranks, and its own wall time otherwise: no speed-up is
        assumed), else :data:`DEFAULT_BED_COST` for the decks' default bed. StudyError when nothing
        measured applies: give --time, or --cost-from."""

        def scaled(wall: float, r0: int) -> float:
            return wall * max(1.0, r0 / ranks)

        task = [r for r in expand(self.programme) if r.packing == 0]
        measured, source = self.measured_runs(cost_from)
        if measured:
            if not any(not r.is_settle for r, _, _ in measured):
                raise StudyError(
                    f"{self.root}: no drag measured yet ({source}: settles only): "
                    "give --time, or --cost-from a study or archive of the same bed"
                )
            finished = [(r, scaled(w, r0)) for r, w, r0 in measured]
            return eta_seconds(finished, task), source
        if (
            self.programme["setup"] == "parametric"
            and not self.programme["variables"]
            and not self.programme.get("drag_variables")
        ):
            c = DEFAULT_BED_COST
            finished = [
                (Run(0), scaled(c["settle_s"], c["ranks"])),
                (Run(0, 1.0, 1.0), scaled(c["drag_s_per_weight"], c["ranks"])),
            ]
            return eta_seconds(finished, task), c["source"]
        raise StudyError(
            f"{self.root}: no measured cost for this bed (no finished run, no archive): "
            "give --time HH:MM:SS, or --cost-from a study or archive of the same "
            "programme, or run one packing first (intruder-study run --packing 0)"
        )

    def write_slurm(
        self,
        ranks: int = 1,
        time_limit: str | None = None,
        partition: str | None = None,
        python: str = sys.executable,
        driver: Path | None = None,
        account: str | None = None,
        mem: str | None = None,
        cpus_per_task: int = 1,
        preamble: Path | None = None,
        cost_from: Path | None = None,
        force: bool = False,
    ) -> tuple[Path, list[str]]:
        """A job array with one task per packing: settle it, then its drags.

        Each task runs this resumable runner for its packing only, so a requeued or restarted
        task skips what is already finished; MPI ranks are started with srun inside the
        task's allocation. The script carries the driver (`driver`, else find_driver())
        and its decks as absolute paths, the lines of `preamble` (``module load ...``,
        environment) before the run, and the time limit `time_limit` (HH:MM:SS) or, when None,
        :data:`SLURM_MARGIN` x :meth:`task_estimate`. Returns the script written and what to
        tell the user (the time limit's reason; a hand-edited script left alone)."""
        try:
            exe = find_driver(driver)
            inputs = find_inputs(driver=exe)
        except FileNotFoundError as e:
            raise StudyError(f"the array needs the driver: {e}") from None
        if cpus_per_task < 1:
            raise StudyError(f"--cpus-per-task must be >= 1, got {cpus_per_task}")
        if mem is not None and not re.fullmatch(r"[0-9]+[KMGT]?", mem):
            raise StudyError(f"--mem {mem}: expected a size as sbatch takes it (e.g. 4000M or 4G)")
        lines_pre: list[str] = []
        if preamble is not None:
            try:
                lines_pre = Path(preamble).read_text().splitlines()
            except (OSError, UnicodeDecodeError) as e:
                raise StudyError(f"--preamble {preamble}: cannot read it ({e})") from None
        notes = []
        if time_limit is None:
            estimate, source = self.task_estimate(ranks, cost_from)
            minutes = max(SLURM_MIN_MINUTES, math.ceil(SLURM_MARGIN * estimate / 60))
            time_limit = f"{minutes // 60:02d}:{minutes % 60:02d}:00"
            why = (
                f"time limit {time_limit}: {SLURM_MARGIN:g} x the estimate of {_duration(estimate)} "
                f"a task (a settle and {len([r for r in expand(self.programme) if r.packing == 0]) - 1} "
                f"drags, drags weighed by 1/V) from {source}"
            )
        else:
            if not re.fullmatch(r"([0-9]+-)?[0-9]+(:[0-9]{2}){0,2}", time_limit):
                raise StudyError(
                    f"--time {time_limit}: expected HH:MM:SS (or D-HH:MM:SS, as sbatch)"
                )
            why = f"time limit {time_limit}: given with --time"
        notes.append(why)
        folder = self.root / "slurm"
        folder.mkdir(parents=True, exist_ok=True)
        n = self.programme["packings"]
        header = [
            "#!/bin/bash",
            f"# intruder-study slurm (liggghts-intruder {__version__}): one task per packing of "
            f"{self.root}, each settling",
            "# its packing and running its drags with the resumable runner (a requeued task skips "
            "what is finished).",
            f"# {why}.",
            "# Resubmit chosen packings (intruder-study status lists the failed runs): "
            f"sbatch --array=3,7 {folder / 'array.sh'}",
            f"#SBATCH --job-name=intruder-{self.root.name}",
            f"#SBATCH --array=0-{n - 1}",
            f"#SBATCH --ntasks={ranks}",
            f"#SBATCH --cpus-per-task={cpus_per_task}",
            f"#SBATCH --time={time_limit}",
            "#SBATCH --requeue",
            "#SBATCH --open-mode=append",
            f"#SBATCH --output={folder}/task_%A_%a.out",
        ]
        header += [
            f"#SBATCH --{k}={v}"
            for k, v in (("partition", partition), ("account", account), ("mem", mem))
            if v
        ]
        body = ["set -euo pipefail"]
        if lines_pre:
            body += (
                [f"# --- preamble ({Path(preamble).resolve()})"]
                + lines_pre
                + ["# --- end of preamble"]
            )
        body += [
            f"export INTRUDER_DRIVER={shlex.quote(str(exe))}",
            f"export INTRUDER_INPUTS={shlex.quote(str(inputs))}",
            f"exec {shlex.quote(str(python))} -m intruder.study run --study {shlex.quote(str(self.root))} "
            f"--packing $SLURM_ARRAY_TASK_ID --jobs 1 --ranks {ranks} --launcher srun"
            + (f" --archive {shlex.quote(str(self.archive))}" if self.archive is not None else ""),
        ]
        text = "\n".join(header + body) + "\n"
        text += f"{_STAMP}{hashlib.sha256(text.encode()).hexdigest()}\n"
        script = folder / "array.sh"
        if script.exists() and not force and not _own_script(script.read_text(errors="replace")):
            if script.read_text(errors="replace") != text:
                beside = folder / "array.sh.new"
                beside.write_text(text)
                beside.chmod(0o755)
                notes.append(
                    f"{script} was edited by hand (it no longer matches the checksum on its "
                    f"last line): left as it is; the new script is {beside}: compare them "
                    f"(diff {script} {beside}) and move it over, or give --force"
                )
                return beside, notes
        script.write_text(text)
        script.chmod(0o755)
        return script, notes


def _duration(seconds: float) -> str:
    return f"{seconds / 3600:.2f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


#: the last line of a script write_slurm wrote: the SHA-256 of every line above it
_STAMP = "# intruder-study slurm: sha256 of the lines above, to tell hand edits: "


def _own_script(text: str) -> bool:
    """Whether `text` is a script as write_slurm wrote it (its checksum line still matches)."""
    body, _, last = text.rstrip("\n").rpartition("\n")
    return (
        last.startswith(_STAMP)
        and last[len(_STAMP) :] == hashlib.sha256((body + "\n").encode()).hexdigest()
    )


def status_report(study: Study) -> list[str]:
    """What `intruder-study status` prints: runs finished, then every run not finished by
    name (failed with its error, left running with its host and job, changed since it
    finished), and how to resubmit the packings of the failed ones."""
    runs_all = expand(study.programme)
    manifest = study.manifest()
    done = [r for r in runs_all if study.is_done(r, manifest)]
    lines = [f"{study.root}: {len(done)}/{len(runs_all)} runs finished"]
    failed, running, changed, fresh = [], [], [], 0
    archived = compact.keys(study.archive) if study.archive is not None else set()
    for r in runs_all:
        if r in done or r.key in archived:
            continue
        part = study.part_folder(r)  # a failed or interrupted run stays under its temporary name
        meta_path = (part if (part / "meta.json").exists() else study.root / r.key) / "meta.json"
        try:
            meta = read_json(meta_path)
        except FileNotFoundError:
            fresh += 1
            continue
        except RunFileError as e:
            failed.append((r, f"unreadable meta.json ({e})"))
            continue
        status = meta.get("status")
        if status == "failed":
            failed.append((r, meta.get("error") or "failed"))
        elif status == "running":
            job = meta.get("slurm") or {}
            running.append(
                f"  {r.key}: running or interrupted, on {meta.get('host')} (pid "
                f"{meta.get('pid')}, started {meta.get('started')}"
                + (
                    f", SLURM job {job.get('job_id')} restart {job.get('restart_count')}"
                    if job
                    else ""
                )
                + ")"
            )
        else:
            changed.append(
                f"  {r.key}: {status}, but its outputs no longer match the manifest (rerun)"
            )
    if failed:
        lines.append(f"failed ({len(failed)}):")
        lines += [f"  {r.key}: {error}" for r, error in failed]
    if running:
        lines.append(f"not finished ({len(running)}):")
        lines += running
    lines += changed
    if fresh:
        lines.append(f"not started: {fresh}")
    redo = sorted({r.packing for r, _ in failed})
    if redo:
        script = study.root / "slurm" / "array.sh"
        lines.append(
            "rerun the packings of the failed runs: "
            + (
                f"sbatch --array={','.join(map(str, redo))} {script}"
                if script.exists()
                else "intruder-study run --study "
                + f"{study.root} "
                + " ".join(f"--packing {p}" for p in redo)
            )
        )
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="intruder-study",
        description="the grain-intruder test "
        "programme (Table 2 of the paper) as a resumable study, run here "
        "or as a SLURM job array",
        epilog="docs/study.md",
    )
    add_version_option(p)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    helps = {
        "run": "run (or resume) every run not finished yet, here",
        "slurm": "write STUDY/slurm/array.sh: a SLURM job array, one task per packing",
        "status": "how many runs are finished; the failed and unfinished ones by name",
        "rearchive": "write every finished run's compact result again, from its full outputs",
        "export": "write the study as one NetCDF file (intruder.studyfile)",
    }
    for name, text in helps.items():
        s = sub.add_parser(name, help=text, description=text)
        if name == "export":
            src = s.add_mutually_exclusive_group(required=True)
            src.add_argument("--study", type=Path, help="a study folder: its finished drags")
            src.add_argument(
                "--archive",
                type=Path,
                help="a compact archive (intruder.archive, "
                "e.g. results/study/laptop4): its archived drags",
            )
            s.add_argument(
                "--out",
                type=Path,
                help="the NetCDF file to write (default: STUDY/study.nc "
                "with --study; required with --archive)",
            )
            continue
        s.add_argument("--study", required=True, type=Path, help="the study folder")
        s.add_argument(
            "--profile",
            choices=sorted(PROFILES),
            help="the programme of a new study (a folder keeps the one it was made with)",
        )
        if name in ("run", "slurm"):
            s.add_argument("--ranks", type=int, default=1, help="MPI ranks per run (default 1)")
            s.add_argument(
                "--driver",
                type=Path,
                help="the liggghts-intruder executable (default: "
                "$INTRUDER_DRIVER, then liggghts-intruder on PATH, then the checkout's build/)",
            )
        if name == "run":
            s.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
            s.add_argument(
                "--packing",
                type=int,
                action="append",
                help="only this packing (0, 1, ...; repeatable)",
            )
            s.add_argument(
                "--launcher",
                choices=["mpirun", "srun"],
                default="mpirun",
                help="how MPI ranks are started (default mpirun; the SLURM array uses srun)",
            )
            s.add_argument(
                "--archive",
                type=Path,
                help="compact results (results/study/<study>): archive every finished run "
                "there and skip the runs archived already",
            )
            s.add_argument(
                "--packings-from",
                type=Path,
                metavar="STUDY",
                help="reuse that study's finished packings where its settle had exactly "
                "this study's settle variables and seeds (the same beds)",
            )
        if name == "rearchive":
            s.add_argument(
                "--archive",
                type=Path,
                required=True,
                help="write every finished run's compact result there again, from its full outputs",
            )
        if name == "slurm":
            s.add_argument(
                "--archive", type=Path, help="the tasks archive their runs there (intruder.archive)"
            )
            s.add_argument(
                "--time",
                help="each task's time limit, HH:MM:SS (default: "
                f"{SLURM_MARGIN:g} x the cost model's estimate of a task from the measured "
                "runs; the script's header says which)",
            )
            s.add_argument(
                "--cost-from",
                type=Path,
                help="a study folder or archive of the same bed "
                "whose measured runs give the time limit (default: this study's own "
                "finished runs, then its --archive)",
            )
            s.add_argument("--partition", help="#SBATCH --partition")
            s.add_argument("--account", help="#SBATCH --account (the allocation to charge)")
            s.add_argument("--mem", help="#SBATCH --mem, memory per node (e.g. 4G)")
            s.add_argument(
                "--cpus-per-task",
                type=int,
                default=1,
                help="#SBATCH --cpus-per-task (default 1: one core per MPI rank)",
            )
            s.add_argument(
                "--preamble",
                type=Path,
                help="a file of shell lines put into the script "
                "before the run (module load ..., environment variables)",
            )
            s.add_argument(
                "--force",
                action="store_true",
                help="overwrite slurm/array.sh even when it was edited by hand",
            )
    a = p.parse_args(argv)
    try:
        return _command(a)
    except WriteError as e:
        print(f"intruder.study: {e}", file=sys.stderr)
        return 1
    except (StudyError, RunFileError) as e:
        print(f"intruder.study: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "intruder.study: interrupted (SIGINT); every LIGGGHTS run it started was ended, "
            "the study resumes where it stopped",
            file=sys.stderr,
        )
        return 128 + 2
    except SystemExit:
        if stopping():  # SIGTERM, SIGHUP: the handler of end_children_on_signals
            print(
                f"intruder.study: stopped: {stopping()}; every LIGGGHTS run it started was "
                "ended, the study resumes where it stopped",
                file=sys.stderr,
            )
        raise
    except OSError as e:  # a file of the study that cannot be read or written
        print(f"intruder.study: {write_error(e)}", file=sys.stderr)
        return 1


def _command(a) -> int:
    try:
        stall_seconds()
    except ValueError as e:
        raise StudyError(str(e)) from None
    if a.command == "export":
        from . import export

        if a.archive is not None and a.out is None:
            raise StudyError("export --archive: give --out FILE.nc")
        if a.study is not None and not (a.study / "study.json").exists():
            raise StudyError(f"--study {a.study}: no study there (no study.json)")
        try:
            out = export.export(
                a.out or a.study / "study.nc", Study(a.study) if a.study else None, a.archive
            )
        except export.ExportError as e:
            raise StudyError(str(e)) from None
        print(f"wrote {out.resolve()} ({out.stat().st_size / 1e6:.2f} MB)")
        return 0
    if getattr(a, "driver", None):
        # through the environment, so every run (a thread here, a SLURM task) uses it
        try:
            os.environ["INTRUDER_DRIVER"] = str(find_driver(a.driver))
        except FileNotFoundError as e:
            raise StudyError(str(e)) from None
    if a.command in ("run", "slurm") and a.ranks < 1:
        raise StudyError(f"--ranks must be >= 1, got {a.ranks}")
    if a.command == "run" and a.jobs < 1:
        raise StudyError(f"--jobs must be >= 1, got {a.jobs}")
    if a.command == "status" and not a.profile and not (a.study / "study.json").exists():
        raise StudyError(
            f"{a.study}: no study there (no study.json); start one with "
            f"`run --study {a.study} --profile NAME`"
        )
    study = Study(a.study, PROFILES[a.profile] if a.profile else None, getattr(a, "archive", None))
    if a.command == "run":
        if a.packings_from is not None:
            study.adopt_packings(a.packings_from)
        return 1 if study.run(a.jobs, a.ranks, a.packing, a.launcher) else 0
    if a.command == "slurm":
        script, notes = study.write_slurm(
            a.ranks,
            a.time,
            a.partition,
            driver=a.driver,
            account=a.account,
            mem=a.mem,
            cpus_per_task=a.cpus_per_task,
            preamble=a.preamble,
            cost_from=a.cost_from,
            force=a.force,
        )
        for note in notes:
            print(f"intruder.study slurm: {note}", file=sys.stderr)
        print(script)
        return 0
    if a.command == "rearchive":
        study.rearchive()
        return 0
    print("\n".join(status_report(study)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
