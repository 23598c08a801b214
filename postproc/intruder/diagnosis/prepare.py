"""A set-up's fingerprints as a product of their own: ``intruder-diagnose prepare``.

    intruder-diagnose prepare --setup calibration|parametric [--set NAME=VALUE ...] [--cache DIR]
                              [--packings N] [--effects a,b,...] [--jobs J]
                              [--task I | --slurm [--time T] [--partition P]]

Most of an empty-cache diagnosis is the same for every recording of a set-up: the baseline
drags on the ensemble's packings and the deck effects' fingerprint drags (:func:`plan`). This
command runs them once into a cache (`--cache`, the diagnosis's own by default) and writes
``prepared.json`` beside them (the setup, the ``--set`` values, the model's hash, the packings,
the effects, the runs, those that failed). A diagnosis then reads that cache, read-only, with
``--prepared DIR`` (any number of users at once; ``chmod -R a+rX DIR``), and writes only what is
its own (the claim gate's reruns at the fitted values, packings added while a call is
borderline) into its own ``--cache``.

``--task I`` runs the plan's run number I only (its packing settled first if it is not yet:
one process at a time per folder, so tasks that share a packing wait for each other);
``--slurm`` writes ``DIR/slurm/prepare.sh``, a SLURM job array with one task per run of the
plan, each this command with ``--task $SLURM_ARRAY_TASK_ID``. Run the command once more without
either when the array is done: it finds every run finished and writes ``prepared.json``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from . import effects as fx
from .ensemble import FINGERPRINT_PACKINGS
from .fingerprints import deck_jobs
from .simulator import CacheError, Simulator
from ..files import write_json_atomic
from ..paths import REPO, find_driver
from ..stage import package_version

MANIFEST = "prepared.json"
PACKINGS = 20  # baseline packings prepared: a diagnosis's 12, 4 more while a call is borderline, a second look's 4


def plan(effects, base: dict, packings: int = PACKINGS) -> list[tuple[int, dict]]:
    """The runs a diagnosis of this set-up makes before it sees a recording: the baseline drag
    of packings 0 .. `packings`-1, then every deck effect's fingerprint drags at its
    magnitudes and at its prior's edges on the first FINGERPRINT_PACKINGS packings."""
    fp = list(range(FINGERPRINT_PACKINGS))
    jobs, edges = deck_jobs(effects, base, fp)
    return (
        [(p, {}) for p in range(packings)]
        + jobs
        + [(p, e.variables(m, base)) for e, m in edges for p in fp]
    )


def manifest_path(sim: Simulator, cache: Path) -> Path:
    """Where `cache` holds the manifest of this set-up and model (in its drags' folder)."""
    return sim.roots(cache)[0] / MANIFEST


def check_prepared(sim: Simulator, cache: Path) -> dict:
    """The manifest of a prepared cache for `sim`'s setup, settings and model; ValueError naming
    what `cache` holds instead when it has none for them."""
    path = manifest_path(sim, cache)
    if path.exists():
        return json.loads(path.read_text())
    found = []
    for m in sorted(Path(cache).glob(f"*/{MANIFEST}")):
        try:
            d = json.loads(m.read_text())
            found.append(
                f"{d.get('setup')} {d.get('settings') or '(deck defaults)'} model {d.get('model_hash')}"
            )
        except (ValueError, OSError):
            continue
    raise ValueError(
        f"{cache}: not prepared for setup {sim.setup} {sim.settings or '(deck defaults)'} with this "
        f"model ({sim.model}); it holds {'; '.join(found) or 'no prepared set-up'} (run "
        f"intruder-diagnose prepare --setup {sim.setup} ... --cache {cache})"
    )


def prepare(
    sim: Simulator, jobs: list[tuple[int, dict]], effects, packings: int, log=print
) -> dict:
    """Every run of `jobs` (those a cache holds are read, not run), then the manifest. A drag
    at a prior's edge may fail (a bed that jams): it is listed, the diagnosis leaves that
    magnitude out; any other failure raises CacheError."""
    t0 = time.monotonic()
    fp_edges = {(e.name, m) for e in effects for m in e.prior_edges}
    edge_of = {}
    for e, m in fp_edges:
        for p in range(FINGERPRINT_PACKINGS):
            edge_of[
                (p, json.dumps(fx.EFFECTS[e].variables(m, sim.base_settings()), sort_keys=True))
            ] = f"{e} {m:g}"
    failed = []
    log(
        f"prepare: {len(jobs)} runs for {sim.setup} {sim.settings or '(deck defaults)'} into {sim.root.parent}"
    )
    for i, job in enumerate(jobs):
        try:
            sim.drags([job])
        except CacheError as err:
            edge = edge_of.get((job[0], json.dumps(job[1], sort_keys=True)))
            if edge is None:
                raise
            log(
                f"prepare: the fingerprint at the prior's edge {edge} failed on packing {job[0]} ({err})"
            )
            failed.append(f"{edge} p{job[0]}")
        if (i + 1) % 10 == 0 or i + 1 == len(jobs):
            log(
                f"prepare: {i + 1} of {len(jobs)} runs ready ({sim.ran} run here, {time.monotonic() - t0:.0f} s)"
            )
    manifest = {
        "setup": sim.setup,
        "settings": sim.settings,
        "model_hash": sim.model,
        "settle_model_hash": sim.settle_model,
        "packings": packings,
        "effects": [e.name for e in effects],
        "runs": len(jobs),
        "failed": failed,
        "package_version": package_version(),
    }
    write_json_atomic(sim.root / MANIFEST, manifest)
    return manifest


def write_slurm(
    cache: Path,
    argv: list[str],
    tasks: int,
    time_limit: str = "4:00:00",
    partition: str | None = None,
    python: str = sys.executable,
) -> Path:
    """`cache`/slurm/prepare.sh: a SLURM job array of `tasks` tasks, task I running this command
    (`argv`: its arguments, without --slurm and its options) with ``--task I``, one core each."""
    folder = Path(cache) / "slurm"
    folder.mkdir(parents=True, exist_ok=True)
    lines = [
        "#!/bin/bash",
        "#SBATCH --job-name=intruder-prepare",
        f"#SBATCH --array=0-{tasks - 1}",
        "#SBATCH --ntasks=1",
        "#SBATCH --cpus-per-task=1",
        f"#SBATCH --time={time_limit}",
        "#SBATCH --requeue",
        f"#SBATCH --output={folder.resolve()}/task_%a.out",
    ]
    if partition:
        lines.append(f"#SBATCH --partition={partition}")
    lines += [
        "set -euo pipefail",
        "exec "
        + " ".join(
            [
                python,
                "-m",
                "intruder.diagnosis",
                "prepare",
                *argv,
                "--jobs",
                "1",
                "--task",
                "$SLURM_ARRAY_TASK_ID",
            ]
        ),
    ]
    script = folder / "prepare.sh"
    script.write_text("\n".join(lines) + "\n")
    script.chmod(0o755)
    return script


def main(argv: list[str]) -> int:
    from .diagnose import UsageError, check_out, parse_settings
    from ..decks import deck_names

    p = argparse.ArgumentParser(
        prog="intruder-diagnose prepare", description=__doc__.splitlines()[0]
    )
    p.add_argument("--setup", choices=["calibration", "parametric"], default="calibration")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument(
        "--cache",
        type=Path,
        help="where the runs go (default: the diagnosis's cache, runs/diagnose-cache)",
    )
    p.add_argument(
        "--packings",
        type=int,
        default=PACKINGS,
        help=f"baseline packings to prepare (default {PACKINGS}: a diagnosis's 12, 4 more "
        f"while a call is borderline, a second look's 4)",
    )
    p.add_argument("--effects", help="comma-separated subset of: " + ",".join(fx.EFFECTS))
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument(
        "--task", type=int, help="run only the plan's run number TASK (a SLURM array task)"
    )
    p.add_argument(
        "--slurm", action="store_true", help="write CACHE/slurm/prepare.sh, a job array of the plan"
    )
    p.add_argument("--time", default="4:00:00", help="SLURM time limit per task (with --slurm)")
    p.add_argument("--partition", help="SLURM partition (with --slurm)")
    a = p.parse_args(argv)
    try:
        if a.jobs < 1:
            raise UsageError(f"--jobs {a.jobs}: must be at least 1")
        if a.packings < FINGERPRINT_PACKINGS + 5:
            raise UsageError(
                f"--packings {a.packings}: must be at least {FINGERPRINT_PACKINGS + 5}"
            )
        names = [n.strip() for n in a.effects.split(",")] if a.effects else None
        unknown = [n for n in names or [] if n not in fx.EFFECTS]
        if unknown:
            raise UsageError(
                f"--effects: unknown effect(s) {', '.join(unknown)}; known: {', '.join(fx.EFFECTS)}"
            )
        if a.task is not None and a.slurm:
            raise UsageError(
                "--task and --slurm: give one (--slurm writes the array whose tasks use --task)"
            )
        settings = parse_settings(a.set, deck_names())
        cache = a.cache or REPO / "runs" / "diagnose-cache"
        check_out(cache)
        try:
            find_driver()
        except FileNotFoundError as e:
            raise UsageError(str(e)) from None
        sim = Simulator(cache, a.setup, settings, a.jobs)
        effects = fx.select(names)
        jobs = plan(effects, sim.base_settings(), a.packings)
        if a.task is not None and not 0 <= a.task < len(jobs):
            raise UsageError(f"--task {a.task}: the plan has runs 0-{len(jobs) - 1}")
    except UsageError as e:
        print(f"intruder-diagnose prepare: {e}", file=sys.stderr)
        return 2
    if a.slurm:  # the same plan, task by task
        args = [
            "--setup",
            a.setup,
            *[x for kv in a.set for x in ("--set", kv)],
            "--cache",
            str(Path(cache).resolve()),
            "--packings",
            str(a.packings),
        ] + (["--effects", a.effects] if a.effects else [])
        print(write_slurm(cache, args, len(jobs), a.time, a.partition))
        return 0
    try:
        if a.task is not None:
            sim.drags([jobs[a.task]])
            print(
                f"intruder-diagnose prepare: run {a.task} of {len(jobs)} ready ({sim.ran} LIGGGHTS run)"
            )
            return 0
        m = prepare(sim, jobs, effects, a.packings)
    except CacheError as e:
        print(f"intruder-diagnose prepare: a model run failed: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            "intruder-diagnose prepare: interrupted; the cache keeps every finished run",
            file=sys.stderr,
        )
        return 130
    print(
        f"intruder-diagnose prepare: {m['runs']} runs ready ({sim.ran} run now, {len(m['failed'])} failed at a "
        f"prior's edge); {manifest_path(sim, cache)}"
    )
    return 0
