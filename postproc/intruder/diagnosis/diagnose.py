"""Mismatch diagnosis: a load-cell recording against the model of its drag.

    intruder-diagnose RECORDING.csv --out DIR [--setup calibration|parametric]
                      [--set NAME=VALUE ...] [--seeds N] [--max-seeds N] [--jobs J]
                      [--effects a,b,...] [--cache DIR] [--no-positions] [--no-spin]

:func:`run` is the diagnosis as a data flow, each stage a public function of its own module
from the values the stages before it returned to the next value (none is changed in place):

1. :func:`intruder.diagnosis.recording.load` -> :class:`~intruder.diagnosis.recording.Recording`:
   the recording read once, validated, its drag start found, zeroed;
2. :func:`intruder.diagnosis.ensemble.members` -> :class:`~intruder.diagnosis.ensemble.Ensemble`:
   the set-up's drag on ``--seeds`` packings (:mod:`.simulator`, cached);
3. :func:`intruder.diagnosis.observation.observe` -> :class:`~intruder.diagnosis.observation.Observation`:
   what is compared, and every drag seen through the recording's measuring chain;
4. :func:`intruder.diagnosis.mismatch.test` -> :class:`~intruder.diagnosis.mismatch.MismatchTest`:
   the mismatch test with every effect's fingerprint (:mod:`.fingerprints`), packings added
   while the call is borderline; :func:`~intruder.diagnosis.mismatch.detectability`: what the
   set-up can show; :func:`~intruder.diagnosis.mismatch.locate`: where the recording differs;
5. :func:`intruder.diagnosis.ranking.rank` -> :class:`~intruder.diagnosis.ranking.Ranking`:
   each effect fitted on the fit packings, ranked;
6. :func:`intruder.diagnosis.gate.claim` -> :class:`~intruder.diagnosis.gate.GateResult`: the
   claim gate on held-out packings (a named effect, a pair, or ``unidentified``);
7. :func:`summarise` -> :class:`Diagnosis`: ``diagnosis.json``'s content and the figures' data,
   which :func:`intruder.diagnosis.report.write` renders without calling any stage again.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import method_hash
from . import effects as fx
from . import gate as gt
from . import mismatch, prepare, stats
from . import recording as rec
from .chain import as_recorded
from .ensemble import FINGERPRINT_PACKINGS, HELDOUT, members
from .mismatch import MismatchTest
from .observation import Observation, observe
from .ranking import Ranking, rank
from .recording import Recording
from .simulator import CacheError, Simulator
from .. import add_version_option
from ..decks import (
    deck_defaults,
    deck_lines,
    deck_names,
    deck_rules,
    deck_variables,
    drag_limits,
    parse_number,
    rule_violation,
)
from ..files import RunFileError, write_error
from ..paths import REPO, find_driver, find_inputs

RESERVED = {"setup", "inputs", "out", "packing", "seed", "seed_sizes"}
#: at most this many baseline packings (--seeds, --max-seeds): each is a settle and a drag of
#: the model (about 7 s each on one core for the calibration set-up, docs/diagnose.md), and the
#: effects' runs come on top; 1000 packings are some hours on one core already
MAX_SEEDS = 1000


@dataclass(frozen=True)
class Figures:
    """What the report's figures show: the recording's trace (`t`, `recording`) over the compared
    duration, each baseline member's drag as recorded (`baseline`), the windows that differ
    (`shade`, (from, to) in s), and, when a candidate was rerun on the held-out packings, the
    model with it there (`fitted`, labelled `fitted_label`)."""

    t: np.ndarray
    recording: np.ndarray
    baseline: tuple = ()
    shade: tuple = ()
    fitted: tuple = ()
    fitted_label: str = ""


@dataclass(frozen=True)
class Diagnosis:
    """A finished diagnosis: `summary`, the content of ``diagnosis.json`` (docs/diagnose.md,
    "What it writes"), and the data of its figures."""

    summary: dict
    figures: Figures = field(default_factory=lambda: Figures(np.zeros(0), np.zeros(0)))


def quality(
    obs: Observation, tested: MismatchTest, ranking: Ranking, rows: np.ndarray, heldout
) -> dict:
    """The recording against held-out drags `rows`: chi2 and max |z| with the fit packings' sd,
    and the features beyond every baseline member's LOO |z| of that feature."""
    mean = stats.colmean(rows, axis=0)
    z = np.nan_to_num((obs.r - mean) / ranking.sd_fit)
    loo_max = np.nanmax(np.abs(tested.loo), axis=0)
    return {
        "chi2": float(z @ z),
        "max_abs_t": float(np.max(np.abs(z))),
        "features_off": int(np.sum(np.abs(z) > loo_max)),
        "packings": list(heldout),
    }


def figures(
    recording: Recording,
    obs: Observation,
    tested: MismatchTest,
    located: dict,
    gated: gt.GateResult | None,
) -> Figures:
    """The figures' data (:class:`Figures`): the drags as the load cell would record them, without
    its noise, at the recording's samples."""
    t = recording.t[recording.t <= obs.t_end]
    ens = tested.ensemble
    base = tuple(as_recorded(s, t, 0.0, 0) for s in ens.drags(ens.packings))
    shade = tuple((w["t_from_s"], w["t_to_s"]) for w in located["windows"] if w["off"])
    fitted, label = (), ""
    judged = None if gated is None else gated.judged
    if judged is not None:
        fitted = tuple(as_recorded(s, t, 0.0, 0, judged.chain) for s in judged.series)
        label = f"model with {' + '.join(n for n, _ in judged.items)} (held-out packings)"
    return Figures(t, recording.f[: len(t)], base, shade, fitted, label)


def summarise(
    recording: Recording,
    sim,
    obs: Observation,
    tested: MismatchTest,
    detect: dict,
    ranking: Ranking | None,
    gated: gt.GateResult | None,
    timing: dict,
) -> Diagnosis:
    """The finished diagnosis from the stages' values: what each found, in the layout of
    ``diagnosis.json``, and the figures' data."""
    ens = tested.ensemble
    test = tested.result
    located = mismatch.locate(obs, tested)
    summary = {
        "recording": str(recording.path),
        "setup": sim.setup,
        "settings": sim.settings,
        "model_hash": sim.model,
        "method_hash": method_hash(),
        "start_s": recording.start,
        "zero_N": recording.zero,
        "noise_N": recording.noise,
        "rate_hz": recording.rate,
        "compared_duration_s": obs.t_end,
        "positions_used": obs.positions,
        "spin_used": obs.spin,
        "features": list(obs.names),
        "tether_onset_s": recording.onset if obs.positions else None,
        "measurement_sd": {n: float(e) for n, e in zip(obs.names, obs.r_err) if e > 0},
        "ensemble": {
            "packings": ens.packings,
            "n": ens.n,
            "heldout": list(gated.heldout) if gated is not None else ens.heldout,
        },
        "test": {k: v for k, v in test.items() if k not in ("z", "mean", "sd", "Zloo")},
        "mismatch": tested.mismatch,
        "detectability": detect,
        "located": located,
        "ranking": [],
        "diagnosis": "none",
        "fitted": {},
        "gate": None,
        "fit_before": None,
        "fit_after": None,
        "candidates": [],
    }
    if ranking is not None and gated is not None:
        seen = gt.shown(detect)
        entries = [{**x, "shown": seen is None or x["physics"] in seen} for x in ranking.entries]
        g = gated.record
        summary["ranking"] = entries
        summary["gate"] = g
        summary["fit_before"] = quality(obs, tested, ranking, gated.before, gated.heldout)
        best = None if g["single"] is None else ranking.entry(g["single"]["effect"])
        if g["outcome"] == "single":
            summary["diagnosis"] = best["physics"]
            summary["variant"] = best["effect"]
            summary["fitted"] = best["parameters"]
            summary["fit_after"] = quality(
                obs, tested, ranking, gated.reruns[best["effect"]].rows, gated.heldout
            )
        elif g["outcome"] == "pair":
            pj = g["pair"]
            summary["diagnosis"] = "+".join(fx.EFFECTS[n].physics for n in pj["effects"])
            summary["variant"] = "+".join(pj["effects"])
            summary["fitted"] = {
                f"{fx.EFFECTS[n].physics}.{fx.EFFECTS[n].parameter or 'on'}": {
                    "value": v,
                    "unit": fx.EFFECTS[n].unit,
                }
                for n, v in zip(pj["effects"], pj["values"])
            }
            for n in pj["effects"]:
                summary["fitted"].update(
                    {
                        f"{fx.EFFECTS[n].physics}.{k}": {"value": v, "unit": ""}
                        for k, v in fx.EFFECTS[n].shape.items()
                    }
                )
            summary["fit_after"] = quality(
                obs, tested, ranking, gated.reruns["+".join(pj["effects"])].rows, gated.heldout
            )
        else:
            summary["diagnosis"] = "unidentified"
            summary["fit_after"] = (
                None
                if best is None
                else quality(obs, tested, ranking, gated.reruns[best["effect"]].rows, gated.heldout)
            )
            summary["candidates"] = [
                {
                    "effect": x["physics"],
                    "variant": x["effect"],
                    "value": x["value"],
                    "explained": x["explained"],
                }
                for x in entries[:4]
            ]
    summary["timing"] = timing
    summary["simulations_run"] = sim.ran
    return Diagnosis(summary, figures(recording, obs, tested, located, gated))


def run(
    recording: Recording,
    sim,
    seeds: int = 12,
    max_seeds: int = 20,
    effect_names: list[str] | None = None,
    log=print,
    use_positions: bool = True,
    use_spin: bool = True,
) -> Diagnosis:
    """The diagnosis of `recording` against the model `sim` simulates: the stages of the module
    docstring in turn."""
    if seeds < FINGERPRINT_PACKINGS + HELDOUT + 1:
        raise ValueError(
            f"--seeds must be at least {FINGERPRINT_PACKINGS + HELDOUT + 1}, got {seeds}"
        )
    positions, spin = rec.channels(recording, use_positions, use_spin)  # before any simulation
    effects = fx.select(effect_names)
    base = sim.base_settings()
    t0 = time.monotonic()
    ens = members(sim, seeds, log=log)
    obs = observe(recording, ens, base["V"], positions, spin)
    tested = mismatch.test(sim, obs, ens, effects, base, max(max_seeds, seeds), log)
    timing = {"fingerprints_s": tested.fingerprints.seconds, "baseline_s": time.monotonic() - t0}
    if tested.fingerprints.failed_edges:
        timing["fingerprint_edges_failed"] = list(tested.fingerprints.failed_edges)
    detect = mismatch.detectability(tested, obs)
    ranking = gated = None
    if tested.mismatch:
        ranking = rank(obs, tested, effects, base, sim, log)
        gated = gt.claim(sim, obs, tested, ranking, detect, base, log)
        timing["gate_s"] = gated.seconds
    timing["total_s"] = time.monotonic() - t0
    return summarise(recording, sim, obs, tested, detect, ranking, gated, timing)


# ------------------------------------------------------------------------ CLI


class UsageError(ValueError):
    """A bad argument: the message names it (exit status 2, before any simulation)."""


def parse_settings(
    items: list[str], known: set[str], setup: str = "calibration", inputs: Path | None = None
) -> dict:
    """--set NAME=VALUE pairs: NAME a deck variable, VALUE a number within the deck's own bounds
    (``error unless_numbers``), or a word for a variable that takes words (cable yes|no, a
    rolling law); canonical strings so that the cache key does not depend on how a number
    was typed."""
    defaults = deck_variables(inputs, setup)
    rules = deck_rules(inputs, setup)
    out = {}
    for it in items or []:
        if "=" not in it:
            raise UsageError(f"--set {it!r}: expected NAME=VALUE")
        k, v = (s.strip() for s in it.split("=", 1))
        if k in RESERVED:
            raise UsageError(f"--set {k}: set by the diagnosis itself, not settable")
        if k not in known:
            raise UsageError(
                f"--set {k}: not a variable of the decks; known: {', '.join(sorted(known - RESERVED))}"
            )
        if k in out:
            raise UsageError(f"--set {k}: given twice")
        if parse_number(defaults.get(k, "0")) is None:  # a variable that takes a word
            words = word_choices(k, defaults.get(k), inputs)
            if words and v not in words:
                raise UsageError(f"--set {k}={v}: {k} must be {' or '.join(words)}")
            if not v or any(c.isspace() for c in v):
                raise UsageError(f"--set {k}={v!r}: a word without blanks is expected")
            out[k] = v
            continue
        for deck, rule in rules.get(k, []) or [("", k)]:
            why = rule_violation(rule, v)
            if why:
                raise UsageError(
                    f"--set {k}={v}: {k} {why}" + (f" ({deck.rstrip(':')})" if deck else "")
                )
        out[k] = format(float(v), ".12g")
    limits = drag_limits(setup, out, inputs)
    for k, bound, what in (
        (
            "V",
            "V_max",
            "moves the tether more than 0.1 of the smallest grain diameter per timestep",
        ),
        ("K", "K_max", "gives the intruder a period on the spring under 10 timesteps"),
    ):
        if k in out and limits and float(out[k]) > limits[bound]:
            raise UsageError(
                f"--set {k}={out[k]}: {what} (dt = {limits['dt']:.3g} s): {k} must be "
                f"<= {limits[bound]:.4g}"
            )
    return out


def word_choices(name: str, default: str | None, inputs: Path | None = None) -> list[str]:
    """The words a word-valued deck variable takes: those of its ``error unless_in`` check, or
    yes and no for a yes/no switch; [] when any word goes."""
    for f in sorted(Path(inputs or find_inputs()).glob("*.in")):
        for line in deck_lines(f):
            w = line.split()
            if w[:2] == ["error", "unless_in"] and len(w) > 3 and w[2] == "${" + name + "}":
                return line.split('"')[1].split()
    return ["yes", "no"] if default in ("yes", "no") else []


def check_out(out: Path, option: str = "--out") -> None:
    if out.exists() and not out.is_dir():
        raise UsageError(f"{option} {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UsageError(f"{option} {out}: not writable ({e.strerror or e})") from None


#: the decks' gravity [m/s2] (``fix grav all gravity 9.81`` in settle.in and drag.in)
GRAVITY = 9.81


def expected_peak(sim: Simulator) -> float:
    """The tension scale a recording must be near, without running anything: the cached
    first baseline drag's 99th percentile, or else 40 times the overburden force on the
    intruder's cross-section (measured: calibration p99 ~ 100 N at sigma A ~ 1 N; the
    recording is refused only beyond a factor 100). The overburden sigma = phi_fill rho g
    cover and the intruder's diameter delta d_intr_ratio are the set-up's, from its decks
    and the ``--set`` values."""
    folder = sim.finished_drag(0, {})
    if folder is not None:
        try:
            import pandas as pd

            return float(
                np.percentile(
                    pd.read_csv(folder / "series.csv", usecols=["tension_N"])["tension_N"], 99
                )
            )
        except (ValueError, OSError):
            pass
    v = {**deck_defaults(sim.setup), **sim.settings}
    sigma = float(v["phi_fill"]) * float(v["rho"]) * GRAVITY * float(v["cover"])
    d = float(v["delta"]) * float(v["d_intr_ratio"])
    return 40.0 * sigma * math.pi * d * d / 4


def diagnose(
    recording: Recording | Path,
    out: Path,
    setup: str = "calibration",
    settings: dict | None = None,
    seeds: int = 12,
    jobs: int = 1,
    effect_names: list[str] | None = None,
    cache: Path | None = None,
    log=print,
    max_seeds: int = 20,
    use_positions: bool = True,
    sim: Simulator | None = None,
    use_spin: bool = True,
    prepared: tuple | list = (),
) -> dict:
    """:func:`run` and :func:`intruder.diagnosis.report.write` into `out`; `recording` a
    :class:`~intruder.diagnosis.recording.Recording` or the path of one (then read here).
    Returns the summary (``diagnosis.json``)."""
    from . import report

    sim = sim or Simulator(
        cache or REPO / "runs" / "diagnose-cache", setup, settings, jobs, log, shared=prepared
    )
    if not isinstance(recording, Recording):
        recording = rec.load(recording, expected_peak(sim))
    d = run(recording, sim, seeds, max_seeds, effect_names, log, use_positions, use_spin)
    report.write(d, out)
    return d.summary


def _terminate(signum, frame):
    """SIGTERM/SIGINT: end the LIGGGHTS children (their runs are left unfinished, so the cache
    reruns them), then unwind with KeyboardInterrupt. The runs go in worker threads, which a
    signal does not interrupt: their children are ended here, so the threads return."""
    kids = subprocess.run(
        ["pgrep", "-P", str(os.getpid())], capture_output=True, text=True
    ).stdout.split()
    for pid in kids:
        try:
            os.killpg(int(pid), signal.SIGTERM) if os.getpgid(int(pid)) == int(pid) else os.kill(
                int(pid), signal.SIGTERM
            )
        except (ProcessLookupError, PermissionError):
            pass
    raise KeyboardInterrupt(f"signal {signum}")


def _progress(*args) -> None:
    """The diagnosis's progress lines, on stderr (the result line goes to stdout)."""
    print(*args, file=sys.stderr, flush=True)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # an inherited SIG_IGN (nohup, a script's background job) stays ignored
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        if signal.getsignal(sig) != signal.SIG_IGN:
            signal.signal(sig, _terminate)
    if argv[:1] == ["prepare"]:  # a set-up's fingerprints, once (intruder.diagnosis.prepare)
        return prepare.main(argv[1:])
    p = argparse.ArgumentParser(
        prog="intruder-diagnose",
        description=__doc__.splitlines()[0],
        epilog="The recording's format and the method: docs/diagnose.md. "
        "intruder-diagnose prepare --help: a set-up's fingerprints, computed once.",
    )
    add_version_option(p)
    p.add_argument(
        "recording",
        type=Path,
        help="the load-cell recording, CSV: time_s, tension_N "
        "[, tether_x_m, intruder_x_m] [, intruder_wy_rad_s]",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="folder for diagnosis.json, report.md and the figures",
    )
    p.add_argument(
        "--setup",
        choices=["calibration", "parametric"],
        default="calibration",
        help="the model's set-up of the recorded drag (default calibration: the box)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a deck variable of the recorded drag (repeatable; e.g. --set K=20000)",
    )
    p.add_argument(
        "--seeds", type=int, default=12, help="baseline packings to start with (default 12)"
    )
    p.add_argument(
        "--max-seeds",
        type=int,
        default=20,
        help="packings the ensemble may grow to while the call is borderline (default 20)",
    )
    p.add_argument("--jobs", type=int, default=1, help="LIGGGHTS runs at once (default 1)")
    p.add_argument(
        "--effects",
        help="comma-separated subset of: "
        + ",".join(fx.EFFECTS)
        + " (a family name selects its variants: sensor_lowpass both orders)",
    )
    p.add_argument(
        "--cache",
        type=Path,
        help="the model runs' cache, shared between diagnoses "
        "(default: runs/diagnose-cache of the checkout, or of the working folder)",
    )
    p.add_argument(
        "--prepared",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="a set-up prepared by intruder-diagnose prepare, read-only (repeat for several)",
    )
    p.add_argument(
        "--no-positions",
        action="store_true",
        help="ignore tether_x_m/intruder_x_m even when the recording has them",
    )
    p.add_argument(
        "--no-spin",
        action="store_true",
        help="ignore intruder_wy_rad_s even when the recording has it",
    )
    a = p.parse_args(argv)
    try:
        # every argument is checked before the first LIGGGHTS run
        if a.jobs < 1:
            raise UsageError(f"--jobs {a.jobs}: must be at least 1")
        least = FINGERPRINT_PACKINGS + HELDOUT + 1
        if a.seeds < least:
            raise UsageError(f"--seeds {a.seeds}: must be at least {least}")
        if a.seeds > MAX_SEEDS or a.max_seeds > MAX_SEEDS:
            raise UsageError(
                f"--seeds {a.seeds}, --max-seeds {a.max_seeds}: at most {MAX_SEEDS} packings "
                "(each is a settle and a drag of the model, the effects' runs on top)"
            )
        if a.max_seeds < a.seeds:
            raise UsageError(f"--max-seeds {a.max_seeds}: must be at least --seeds ({a.seeds})")
        names = [n.strip() for n in a.effects.split(",")] if a.effects is not None else None
        if names is not None and not any(names):
            raise UsageError(
                f"--effects {a.effects!r}: names no effect; leave --effects out for all of "
                f"them, or name some of: {', '.join(fx.EFFECTS)}"
            )
        unknown = [n for n in names or [] if n not in fx.EFFECTS]
        if unknown:
            raise UsageError(
                f"--effects: unknown effect(s) {', '.join(unknown)}; known: {', '.join(fx.EFFECTS)}"
            )
        settings = parse_settings(a.set, deck_names(), a.setup)
        check_out(a.out)
        if a.cache is not None:
            check_out(a.cache, "--cache")
        try:
            find_driver()
        except FileNotFoundError as e:
            raise UsageError(str(e)) from None
        sim = Simulator(
            a.cache or REPO / "runs" / "diagnose-cache",
            a.setup,
            settings,
            a.jobs,
            log=_progress,
            shared=a.prepared,
        )
        for d in a.prepared:
            try:
                prepare.check_prepared(sim, d)
            except ValueError as e:
                raise UsageError(f"--prepared {e}") from None
        # the recording, its scale and its drag start, before any simulation; read once
        recording = rec.load(a.recording, expected_peak(sim))
        result = diagnose(
            recording,
            a.out,
            a.setup,
            settings,
            a.seeds,
            a.jobs,
            names,
            log=_progress,
            max_seeds=a.max_seeds,
            use_positions=not a.no_positions,
            sim=sim,
            use_spin=not a.no_spin,
        )
    except (UsageError, rec.RecordingError) as e:
        print(f"intruder-diagnose: {e}", file=sys.stderr)
        return 2
    except CacheError as e:
        print(f"intruder-diagnose: a model run failed: {e}", file=sys.stderr)
        return 1
    except RunFileError as e:  # a cache or report file that cannot be written or read
        print(f"intruder-diagnose: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"intruder-diagnose: {write_error(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:
        print(
            f"intruder-diagnose: interrupted ({e or 'SIGINT'}); the cache keeps every finished run",
            file=sys.stderr,
        )
        return 130
    print(
        f"intruder-diagnose: mismatch {result['mismatch']}, diagnosis {result['diagnosis']}; "
        f"{a.out / 'report.md'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
