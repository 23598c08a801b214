#!/usr/bin/python3
"""Which effects can the tension trace alone tell apart, and which need a position or spin channel?

    .venv/bin/python benchmarks/identifiability.py [--cache runs/diagnose-cache] [--set wire_guide=0]
                     [--out results/diagnosis/identifiability.md]

From the model's own fingerprints (the diagnosis's cache: baseline drags and the deck
effects' paired drags on packings 0-2; chain effects applied exactly to the baseline traces),
each effect's predicted shift of the features at its larger fingerprint magnitude, standardised
by the baseline's packing-to-packing sd, is a direction in feature space. Two effects whose
directions are nearly parallel move the signature the same way: only their size along it tells
them apart, and a recording cannot say which one it is. Every effect's parameter moves one way
from its absent value (a ratio, a time, a friction), so anti-parallel shifts (cos < 0) are told
apart by their sign; the confusable pairs are those with cos near +1. The table gives cos
between every pair of effects, with the tension features only, with the position features
(K_eff directly, the tether's lag) added, and with the spin features (the intruder's mean
omega_y and |omega_y|) added too when the cache's drags have the spin column; and the length of
each shift in units of the packing-to-packing scatter (how visible the effect is at that
magnitude).

The measured counterpart is the confusion matrix of the proofs (results/diagnosis/).
"""
from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

from intruder.diagnosis import effects as fx
from intruder.diagnosis import stats
from intruder.diagnosis.chain import virtual
from intruder.diagnosis.diagnose import UsageError, parse_settings
from intruder.diagnosis.features import (
    POSITION_FEATURES,
    SPIN_FEATURES,
    feature_names,
    features,
    resolution,
)
from intruder.diagnosis.simulator import Simulator
from intruder.decks import deck_names
from intruder.paths import REPO
from intruder.schema import SPIN
from intruder.tables import markdown

RATE, NOISE, POS_NOISE, SPIN_NOISE = 1000.0, 0.3, 2e-5, 0.6


def cos(u: np.ndarray, v: np.ndarray, mask: np.ndarray) -> float:
    """cos of the angle between u and v over the features in `mask` (a missing feature counts 0)."""
    u, v = np.nan_to_num(u[mask]), np.nan_to_num(v[mask])
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    return float(u @ v / (nu * nv)) if nu > 0 and nv > 0 else float("nan")


def size(entry: tuple, mask: np.ndarray) -> str:
    """An effect's shift length over the features of `mask`; when the entry carries the paired
    drags' rows (one per packing, standardised), also the length beyond their own noise
    (:func:`intruder.diagnosis.stats.unbiased_length2`, floored at 0; features finite on every
    packing), in brackets: three paired drags of an effect that changes nothing have a raw
    length of about sqrt(2 F / 3)."""
    raw = float(np.linalg.norm(np.nan_to_num(entry[1][mask])))
    if len(entry) < 3:
        return f"{raw:.1f}"
    return f"{raw:.1f} ({math.sqrt(max(stats.unbiased_length2(entry[2][:, mask]), 0.0)):.1f})"


def report(
    setup: str, settings: dict, have: list[int], shifts: dict, groups: dict, command: str = ""
) -> str:
    """The Markdown report: `shifts` maps each effect to (magnitude, standardised shift of the
    features[, the paired drags' rows behind that mean]); `groups` maps a channel set's title to
    the mask of its features."""
    eff = list(shifts)
    titles = list(groups)
    sizes = [
        [k, f"{v[0]:g}"] + [size(v, mask) for mask in groups.values()] for k, v in shifts.items()
    ]
    lines = [f"# Identifiability of the effects (model fingerprints, {setup} {settings})", ""]
    if command:
        lines += ["Regenerate with:", "", "```sh", command, "```", ""]
    lines += [
        f"Baseline packings {have}; fingerprints on packings 0-2 at each effect's larger "
        f"fingerprint magnitude; features as the diagnosis sees a {RATE:.0f} Hz recording with "
        f"{NOISE} N noise. cos of the standardised shifts: near +1, the two effects move the "
        f"signature the same way (a parameter moves one way from its absent value, so cos < 0 is "
        f"told apart by its sign).",
        "",
        "## Size of each shift (units of the packing-to-packing scatter)",
        "",
        "In brackets: the length beyond the paired drags' own noise (0: the effect's shift is "
        "within it; the diagnosis's detectability (docs/diagnose.md, what the set-up can show) counts how often the "
        "mismatch test calls such drags). An effect whose length beyond the noise is 0 has a "
        "direction of noise: its cos below say nothing.",
        "",
        *markdown(sizes, columns=["effect", "magnitude"] + titles).splitlines(),
    ]
    for title, mask in groups.items():
        between = [
            [k] + [f"{cos(shifts[k][1], shifts[j][1], mask):+.2f}" for j in eff] for k in eff
        ]
        lines += [
            "",
            f"## cos between effects, {title}",
            "",
            *markdown(between, columns=[""] + eff).splitlines(),
        ]
    worst = sorted(
        (
            [cos(shifts[i][1], shifts[j][1], mask) for mask in groups.values()] + [i, j]
            for i, j in itertools.combinations(eff, 2)
        ),
        key=lambda r: r[:-2],
        reverse=True,
    )
    alike = [[f"{r[-2]} / {r[-1]}"] + [f"{c:+.2f}" for c in r[:-2]] for r in worst[:8]]
    lines += [
        "",
        "## The most alike pairs",
        "",
        *markdown(alike, columns=["pair"] + titles).splitlines(),
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache", type=Path, default=REPO / "runs" / "diagnose-cache")
    p.add_argument(
        "--prepared", type=Path, help="a prepared set-up, read-only (intruder-diagnose prepare)"
    )
    p.add_argument("--setup", default="calibration")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        help="a deck variable NAME=VALUE of the baseline (repeatable; default wire_guide=0)",
    )
    p.add_argument("--packings", type=int, default=12, help="baseline packings for the scatter")
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)
    try:
        settings = parse_settings(a.set or ["wire_guide=0"], deck_names())
    except UsageError as e:
        p.error(str(e))
    sim = Simulator(
        a.cache, a.setup, settings, log=lambda *x: None, shared=[a.prepared] if a.prepared else []
    )
    base = sim.base_settings()
    have = [q for q in range(a.packings) if sim.cached(q, {})]
    if len(have) < 4 or any(q not in have for q in range(3)):
        print(
            f"identifiability: needs cached baseline drags of packings 0-2 and at least 4 in all; "
            f"found {have} in {sim.root}",
            file=sys.stderr,
        )
        return 2
    series = {q: sim.drag(q, {}) for q in have}
    t_end = min(float(s["time_s"].iloc[-1]) for s in series.values()) - 0.02
    drop_min = 0.05 * float(np.median([np.percentile(s["tension_N"], 99) for s in series.values()]))
    spin = all(SPIN in s.columns for s in series.values())
    names = feature_names(True, spin)

    def vec(s, q, chain=()):
        tr = virtual(
            s, RATE, NOISE, t_end, 1000 + q, chain, POS_NOISE, SPIN_NOISE if spin else None
        )
        f = features(tr, drop_min, base["V"])
        return np.array([f.get(n, np.nan) for n in names])

    X = np.array([vec(series[q], q) for q in have])
    floor = np.array([resolution(RATE).get(n, 0.0) for n in names])
    mean, sd = stats.scale(X, floor)
    fp = [0, 1, 2]
    shifts = {}
    for e in fx.EFFECTS.values():
        m = max(e.magnitudes, key=lambda v: abs(fx.fit_coordinate(e, v)))
        if e.kind == "deck":
            if not all(sim.cached(q, e.variables(m, base)) for q in fp):
                continue
            rows = [vec(sim.drag(q, e.variables(m, base)), q) for q in fp]
        else:
            rows = [vec(series[q], q, [(e, m)]) for q in fp]
        paired = (np.array(rows) - X[:3]) / sd
        shifts[e.name] = (m, stats.colmean(paired), paired)
    pos = np.array([n in POSITION_FEATURES for n in names])
    rot = np.array([n in SPIN_FEATURES for n in names])
    groups = {"tension features only": ~pos & ~rot, "with positions": ~rot}
    if spin:
        groups["with positions and spin"] = np.ones_like(pos)
    command = " ".join(
        ["benchmarks/identifiability.py", "--cache", str(a.cache)]
        + (["--prepared", str(a.prepared)] if a.prepared else [])
        + [
            "--setup",
            a.setup,
            *[x for kv in (a.set or ["wire_guide=0"]) for x in ("--set", kv)],
            "--packings",
            str(a.packings),
        ]
        + (["--out", str(a.out)] if a.out else [])
    )
    text = report(a.setup, sim.settings, have, shifts, groups, command)
    if a.out:
        a.out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
