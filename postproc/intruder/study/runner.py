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
to its own only after :func:`intruder.runs.verify_outputs` found everything it writes whole;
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
(``runs.check_run_folder``). SIGTERM, SIGINT and SIGHUP end every LIGGGHTS
process group the runner started (``runs.end_children_on_signals``).

Progress: a tqdm bar in run-seconds (the measured wall time of the finished
runs plus :func:`eta_seconds` for the rest, so its ETA weighs each drag by its
simulated time 1/V), with one line per finished run.

    intruder-study run    --study runs/ci     --profile ci  [--jobs 2] [--ranks 1] [--driver EXE]
    intruder-study slurm  --study runs/paper  --profile paper --ranks 4
    intruder-study status --study runs/ci
"""
from __future__ import annotations

import argparse
import contextlib
import errno
import fcntl
import itertools
import json
import math
import os
import platform
import shutil
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from .. import runs
from . import archive as compact

# Table 2 of the paper
PAPER_RATES = [0.25, 0.5, 1, 2, 4, 8, 16, 32]   # m/s
PAPER_STIFFNESSES = [100, 1000, 10000, 100000]  # N/m (0.1, 1, 10, 100 kN/m)

# A small parametric bed for CI: 8 x 8 diameters, 6 cm of cover
SMALL_BED = {"n_cells_x": 8, "n_cells_y": 8, "cover": 0.06, "z_start": 0.04,
             "x_start": 2, "y_start": 4, "x_stop_d": 5}

PROFILES = {
    # a handful of small runs, minutes in all
    "ci": {"setup": "parametric", "rates": [0.5, 4], "stiffnesses": [1000, 100000],
           "packings": 1, "variables": SMALL_BED},
    # all 32 cases on one packing of the paper's domain (measured cost: docs/study.md)
    "laptop": {"setup": "parametric", "rates": PAPER_RATES, "stiffnesses": PAPER_STIFFNESSES,
               "packings": 1, "variables": {}},
    # the laptop profile on four packings: every figure with error bars (docs/reconciliation.md)
    "laptop4": {"setup": "parametric", "rates": PAPER_RATES, "stiffnesses": PAPER_STIFFNESSES,
                "packings": 4, "variables": {}},
    # exactly Table 2 on the paper's domain: 640 drags, for a cluster
    "paper": {"setup": "parametric", "rates": PAPER_RATES, "stiffnesses": PAPER_STIFFNESSES,
              "packings": 20, "variables": {}},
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
            raise StudyError(f"{where}: {key!r} must be a non-empty list of numbers, got {values!r}")
        for x in values:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0:
                raise StudyError(f"{where}: {key!r} holds {x!r}: every value must be a number > 0")
        return values

    try:
        inputs = runs.find_inputs(inputs)
    except FileNotFoundError:
        inputs = None
    setup = programme["setup"]
    setups = sorted(p.name[6:-3] for p in inputs.glob("setup_*.in")) if inputs else ["parametric", "calibration"]
    if setup not in setups:
        raise StudyError(f"{where}: setup {setup!r} is not a set-up of the decks; one of {', '.join(setups)}")
    rates, stiffnesses = number_list("rates"), number_list("stiffnesses")
    packings = programme["packings"]
    if isinstance(packings, bool) or not isinstance(packings, int) or not 1 <= packings <= MAX_PACKINGS:
        raise StudyError(f"{where}: 'packings' must be a whole number from 1 to {MAX_PACKINGS}, got {packings!r}")
    variables = programme["variables"]
    if not isinstance(variables, dict):
        raise StudyError(f"{where}: 'variables' must be an object of NAME: VALUE, got {variables!r}")
    if inputs is None:
        return
    known = runs.deck_variables(inputs)
    rules = runs.deck_rules(inputs, setup)
    for name, value in variables.items():
        if name in RUN_VARIABLES:
            raise StudyError(f"{where}: 'variables' sets {name}, which the runner sets for every run")
        if name not in known:
            raise StudyError(f"{where}: 'variables' sets {name}, not a variable of the decks")
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise StudyError(f"{where}: 'variables' {name} = {value!r}: a number or a word is expected")
        for deck, rule in rules.get(name, []):
            why = runs.rule_violation(rule, str(value))
            if why:
                raise StudyError(f"{where}: 'variables' {name} = {value!r} {why} ({deck.rstrip(':')})")
    limits = runs.drag_limits(setup, variables, inputs)
    if limits:
        for key, values, bound, unit in (("rates", rates, limits["V_max"], "m/s"),
                                         ("stiffnesses", stiffnesses, limits["K_max"], "N/m")):
            over = [x for x in values if x > bound]
            if over:
                what = ("moves the tether more than 0.1 of the smallest grain diameter per timestep"
                        if key == "rates" else "gives the intruder a period on the spring under 10 timesteps")
                raise StudyError(f"{where}: {key!r} holds {over[0]!r} {unit}, which {what} "
                                 f"(dt = {limits['dt']:.3g} s): at most {bound:.4g} {unit}")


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
        p = runs.packing_folder(self.packing)
        return f"packings/{p}" if self.is_settle else f"{case_name(self.k, self.v)}/{p}"


def run_weight(run: Run) -> float:
    """Expected cost of a drag relative to others: its simulated time, the fixed distance
    over the drag rate, so proportional to 1/V (settles are estimated separately)."""
    return 1.0 / abs(run.v)


def eta_seconds(finished: list[tuple[Run, float]], remaining: list[Run]) -> float:
    """Remaining wall time from the runs finished so far [(run, wall s)]: settles at the
    mean settle time, drags at the measured wall time per unit of run_weight."""
    settles = [w for r, w in finished if r.is_settle]
    drags = [(r, w) for r, w in finished if not r.is_settle]
    per_settle = sum(settles) / len(settles) if settles else 0.0
    per_weight = (sum(w for _, w in drags) / sum(run_weight(r) for r, _ in drags)) if drags else None
    eta = 0.0
    for r in remaining:
        if r.is_settle:
            eta += per_settle
        elif per_weight is not None:
            eta += per_weight * run_weight(r)
        else:  # no drag finished yet: a drag costs about one settle per nominal second
            eta += per_settle * run_weight(r)
    return eta


def case_name(k: float, v: float) -> str:
    return runs.case_folder(k, v)


def expand(programme: dict) -> list[Run]:
    """Settles first (one per packing), then every (packing, K, V) drag."""
    settles = [Run(p) for p in range(programme["packings"])]
    drags = [Run(p, float(k), float(v)) for p, k, v in itertools.product(
        range(programme["packings"]), programme["stiffnesses"], programme["rates"])]
    return settles + drags


sha256 = runs.sha256


def outputs(run: Run) -> list[str]:
    return ["packing.restart", "packing.restart.in", "settle.txt", "meta.json"] if run.is_settle else \
           ["series.csv", "fast.csv", "drag.txt", "meta.json"]


class Study:
    """A study folder: its programme, its manifest, and how to run its runs."""

    def __init__(self, root: Path, programme: dict | None = None, archive: Path | None = None):
        self.root = Path(root).resolve()
        if self.root.exists() and not self.root.is_dir():
            raise StudyError(f"--study {root}: is a file, not a study folder")
        # compact results (intruder.study.archive), committed: a run archived there is
        # finished even when its folder is gone, and is not run again
        self.archive = Path(archive).resolve() if archive else None
        stored = self.root / "study.json"
        hint = (f"; it is the study's programme, written once: restore it, or start the study "
                f"again in a new --study folder")
        if programme is None:
            if not stored.exists():
                raise StudyError(f"{stored} does not exist: {self.root} is not a study; "
                                 "give --profile to create it")
            programme = runs.read_json(stored, hint)
        elif stored.exists():
            old = runs.read_json(stored, hint)
            if old != json.loads(json.dumps(programme)):
                name = next((n for n, p in PROFILES.items() if json.loads(json.dumps(p)) == old), None)
                raise StudyError(f"{self.root} holds a different programme ({stored}"
                                 f"{', profile ' + name if name else ''}); leave out --profile to "
                                 "go on with it, or use another --study folder")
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
                runs.write_json_atomic(stored, programme)
        except OSError as e:
            raise StudyError(f"--study {root}: cannot write there ({e.strerror})") from None
        except runs.WriteError as e:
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
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    f.seek(0)
                    holder = f.read().strip() or "unknown"
                    f.close()
                    raise StudyError(f"{self.root}: packing p{p:02d} is being run by another runner "
                                     f"({holder}); wait for it to finish or end it (a second runner "
                                     "would run the same runs)") from None
                f.seek(0)
                f.truncate()
                f.write(f"pid {os.getpid()} on {platform.node()}, started "
                        f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n")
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
            raise runs.write_error(e, str(self.root / "manifest.lock")) from None
        with self._lock, lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            manifest = self.manifest()
            path = self._manifest_path()
            if entry is None:
                manifest.pop(key, None)
            else:
                manifest[key] = entry
            runs.write_json_atomic(path, manifest)

    def manifest(self) -> dict:
        path = self._manifest_path()
        if not path.exists():
            return {}
        return runs.read_json(path, "; it lists the finished runs with their checksums (written "
                                    "atomically, so something else changed it): remove it, and every "
                                    "run is checked and run again")

    def is_done(self, run: Run, manifest: dict | None = None, verify: bool = False) -> bool:
        """Whether `run` is finished: the manifest lists it as ok with the SHA-256 of every
        output, and the files still have those. With `verify`, a packing is also read back
        (runs.check_packing, once per runner): the manifest is not trusted on its own."""
        entry = (manifest if manifest is not None else self.manifest()).get(run.key)
        if not isinstance(entry, dict) or entry.get("status") != "ok":
            return False
        digests = entry.get("sha256")
        if not isinstance(digests, dict) or not set(outputs(run)) <= set(digests):
            return False  # recorded before the run wrote all it writes now, or damaged: rerun
        folder = self.root / run.key
        if runs.changed_output(folder, digests) is not None:
            return False
        if verify and run.is_settle and run.key not in self._verified:
            if runs.check_packing(folder / "packing.restart") is not None:
                return False
            self._verified.add(run.key)
        return True

    # -- running --------------------------------------------------------------
    def variables(self, run: Run) -> dict:
        v = {"setup": self.programme["setup"], **self.programme["variables"]}
        if run.is_settle:
            v.update(runs.packing_seeds(run.packing))
        else:
            v.update({"K": run.k, "V": run.v,
                      "packing": self.root / Run(run.packing).key / "packing.restart"})
        return v

    def execute(self, run: Run, ranks: int = 1, launcher: str = "mpirun",
                driver: Path | None = None) -> dict:
        """Run one run from an empty folder of a temporary name, rename it to its own once
        its outputs are verified whole, and record it in the manifest. A file that cannot be
        written raises runs.WriteError; nothing half-written is recorded."""
        folder = self.root / run.key
        part = folder.with_name(f".{folder.name}.part")
        runs.check_run_folder(folder)  # a live run there (an orphan) is refused
        runs.check_run_folder(part)
        self._update_manifest(run.key, None)
        try:
            for old in (part, folder):
                if old.exists():
                    shutil.rmtree(old)
        except OSError as e:
            raise runs.write_error(e) from None
        meta = runs.run_stage("settle" if run.is_settle else "drag", part, self.variables(run),
                              ranks=ranks, driver=driver, launcher=launcher)
        if meta["status"] != "ok":
            free = runs.free_bytes(part)
            if free is not None and free < (1 << 20):  # what failed it fails every further run
                raise runs.WriteError(f"{run.key} failed ({meta.get('error')}) on a file system with "
                                      f"{free} bytes free: free space, then run again (what finished "
                                      "is kept, the rest resumes)", errno.ENOSPC)
            return meta
        # the folder under its own name, with its own paths in meta.json
        meta = json.loads(json.dumps(meta).replace(str(part), str(folder)))
        try:
            os.replace(part, folder)
        except OSError as e:
            raise runs.write_error(e, str(folder)) from None
        runs.write_json_atomic(folder / "meta.json", meta)
        if self.archive is not None:
            try:
                compact.save(self.archive, run.key, folder, extra={"packing": run.packing})
            except OSError as e:
                raise runs.write_error(e) from None
        digests = {name: sha256(folder / name) for name in outputs(run)}
        self._update_manifest(run.key, {"status": "ok", "sha256": digests,
                                        "wall_time_s": meta["wall_time_s"], "ranks": ranks})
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

    def run(self, jobs: int = 1, ranks: int = 1, packings: list[int] | None = None,
            launcher: str = "mpirun", out=sys.stdout) -> int:
        """Run everything not yet finished; settles before the drags that read them.

        Returns the number of failed runs. Progress with an ETA goes to `out`.
        """
        if jobs < 1:
            raise StudyError(f"--jobs must be >= 1, got {jobs}")
        if ranks < 1:
            raise StudyError(f"--ranks must be >= 1, got {ranks}")
        all_packings = list(range(self.programme["packings"]))
        for p in packings or []:
            if p not in all_packings:
                raise StudyError(f"--packing {p}: the study has packings 0 .. {all_packings[-1]}")
        runs.end_children_on_signals()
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
        finished: list[tuple[Run, float]] = []
        remaining = list(todo)
        # progress in run-seconds: the wall time of the finished runs plus the estimate of
        # the rest (eta_seconds: drags weighed by 1/V), so tqdm's rate is the runs' parallelism
        # and its remaining time is eta_seconds over that
        bar = tqdm(total=None, file=out, unit="run-s", smoothing=0, mininterval=0,
                   ascii=not getattr(out, "isatty", lambda: False)(), dynamic_ncols=False, ncols=100,
                   bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} run-s [{elapsed}<{remaining}]{postfix}")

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
                    raise runs.write_error(e) from None
            except runs.WriteError as e:
                if e.disk_wide and not halted:
                    halted.append(str(e))
                return {"status": "failed", "error": str(e)}
            except runs.RunInterrupted as e:
                return {"status": "failed", "error": str(e)}
            except RuntimeError as e:  # a live run in its folder (check_run_folder)
                return {"status": "failed", "error": str(e)}

        # packing after packing: a packing's drags start as soon as its settle is done, and
        # before the settles of later packings, so finished packings (not half of every case)
        # accumulate, and an interrupted study leaves few settled packings whose drags are
        # still to do (a settle's restart file is not archived)
        manifest = self.manifest()
        settled = {r.packing for r in expand(self.programme) if r.is_settle and self.is_done(r, manifest)}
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
                        if meta["status"] == "ok" and not runs.stopping() and not halted:
                            ready.extend(drags)
                        else:  # a drag needs its packing: those of a failed settle are not started
                            for d in drags:
                                progress(d, {"status": "failed", "error": "not started: packing "
                                             f"{runs.packing_folder(d.packing)} failed"})
        finally:
            bar.close()
        if halted:
            print(f"intruder.study: stopped: {halted[0]}", file=sys.stderr)
        return failed

    # -- SLURM ----------------------------------------------------------------
    def write_slurm(self, ranks: int = 1, time_limit: str = "24:00:00",
                    partition: str | None = None, python: str = sys.executable) -> Path:
        """A job array with one task per packing: settle it, then its drags.

        Each task runs this resumable runner for its packing only, so a
        requeued or restarted task skips what is already finished; MPI ranks
        are started with srun inside the task's allocation.
        """
        folder = self.root / "slurm"
        folder.mkdir(parents=True, exist_ok=True)
        n = self.programme["packings"]
        lines = [
            "#!/bin/bash",
            f"#SBATCH --job-name=intruder-{self.root.name}",
            f"#SBATCH --array=0-{n - 1}",
            f"#SBATCH --ntasks={ranks}",
            f"#SBATCH --time={time_limit}",
            "#SBATCH --requeue",
            f"#SBATCH --output={folder}/task_%a.out",
        ]
        if partition:
            lines.append(f"#SBATCH --partition={partition}")
        lines += [
            "set -euo pipefail",
            f"exec {python} -m intruder.study run --study {self.root.resolve()} "
            f"--packing $SLURM_ARRAY_TASK_ID --jobs 1 --ranks {ranks} --launcher srun"
            + (f" --archive {self.archive}" if self.archive is not None else ""),
        ]
        script = folder / "array.sh"
        script.write_text("\n".join(lines) + "\n")
        script.chmod(0o755)
        return script


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="the grain-intruder test programme as a study")
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("run", "slurm", "status"):
        s = sub.add_parser(name)
        s.add_argument("--study", required=True, type=Path, help="the study folder")
        s.add_argument("--profile", choices=sorted(PROFILES), help="programme of a new study")
        if name in ("run", "slurm"):
            s.add_argument("--ranks", type=int, default=1, help="MPI ranks per run")
            s.add_argument("--driver", type=Path, help="the liggghts-intruder executable (default: "
                           "$INTRUDER_DRIVER, then liggghts-intruder on PATH, then the checkout's build/)")
        if name == "run":
            s.add_argument("--jobs", type=int, default=1, help="runs at once")
            s.add_argument("--packing", type=int, action="append", help="only this packing (repeatable)")
            s.add_argument("--launcher", choices=["mpirun", "srun"], default="mpirun")
            s.add_argument("--archive", type=Path,
                           help="compact results (docs/study/<study>): archive every finished run "
                                "there and skip the runs archived already")
        if name == "slurm":
            s.add_argument("--archive", type=Path, help="the tasks archive their runs there (intruder.study.archive)")
            s.add_argument("--time", default="24:00:00")
            s.add_argument("--partition")
    a = p.parse_args(argv)
    try:
        return _command(a)
    except runs.WriteError as e:
        print(f"intruder.study: {e}", file=sys.stderr)
        return 1
    except (StudyError, runs.RunFileError) as e:
        print(f"intruder.study: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("intruder.study: interrupted (SIGINT); every LIGGGHTS run it started was ended, "
              "the study resumes where it stopped", file=sys.stderr)
        return 128 + 2
    except SystemExit:
        if runs.stopping():  # SIGTERM, SIGHUP: the handler of runs.end_children_on_signals
            print(f"intruder.study: stopped: {runs.stopping()}; every LIGGGHTS run it started was "
                  "ended, the study resumes where it stopped", file=sys.stderr)
        raise
    except OSError as e:  # a file of the study that cannot be read or written
        print(f"intruder.study: {runs.write_error(e)}", file=sys.stderr)
        return 1


def _command(a) -> int:
    try:
        runs.stall_seconds()
    except ValueError as e:
        raise StudyError(str(e)) from None
    if getattr(a, "driver", None):
        # through the environment, so every run (a thread here, a SLURM task) uses it
        try:
            os.environ["INTRUDER_DRIVER"] = str(runs.find_driver(a.driver))
        except FileNotFoundError as e:
            raise StudyError(str(e)) from None
    if a.command != "status" and a.ranks < 1:
        raise StudyError(f"--ranks must be >= 1, got {a.ranks}")
    if a.command == "run" and a.jobs < 1:
        raise StudyError(f"--jobs must be >= 1, got {a.jobs}")
    if a.command == "status" and not a.profile and not (a.study / "study.json").exists():
        raise StudyError(f"{a.study}: no study there (no study.json); start one with "
                         f"`run --study {a.study} --profile NAME`")
    study = Study(a.study, PROFILES[a.profile] if a.profile else None, getattr(a, "archive", None))
    if a.command == "run":
        return 1 if study.run(a.jobs, a.ranks, a.packing, a.launcher) else 0
    if a.command == "slurm":
        print(study.write_slurm(a.ranks, a.time, a.partition))
        return 0
    runs_all = expand(study.programme)
    manifest = study.manifest()
    finished = sum(study.is_done(r, manifest) for r in runs_all)
    print(f"{study.root}: {finished}/{len(runs_all)} runs finished")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
