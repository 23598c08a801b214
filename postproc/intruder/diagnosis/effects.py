"""The library of effects a baseline simulation of a drag may leave out.

Each effect is a piece of physics with one physical parameter (or none), a
prior range, and the value at which it is absent. Two kinds:

- ``deck``: the effect is in the simulated grains or the spring; it is
  switched on through deck variables (``inputs/material.in``, ``drag.in``) and
  needs new drags. They start from the baseline packing (the packing was
  settled without the effect: a drag-stage hypothesis).
- ``chain``: the effect is in the measuring chain between the wire and the
  recorded number; it is applied to a simulated tension trace, exactly and
  cheaply, with no new drag.

Parameters are in physical units; ``absent`` is the value without the effect
(the baseline), so an effect of magnitude ``v`` is the change ``absent -> v``. The absent
values of the material's effects (the friction coefficients, the restitution) and the density
the intruder's is relative to are the decks' defaults (``inputs/material.in``, Table 1 of the
paper), read on first use: :func:`material`; ``MU_GG``, ``MU_GW``, ``E_REST``, ``RHO`` and
:data:`EFFECTS` are module attributes made from them then. The spring's K is the drag's own
(``base``, :meth:`intruder.diagnosis.simulator.Simulator.base_settings`).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from ..decks import deck_variables

RATIO_EFFECTS = ("intruder_density", "intruder_diameter")  # fitted in log(value)
PULLEY_WRAP = math.pi / 2  # the wire turns a quarter round the pulley (Fig. 1a)


@dataclass(frozen=True)
class Effect:
    name: str
    kind: str  # "deck" or "chain"
    parameter: str  # name of the physical parameter ("" for none)
    unit: str
    absent: float  # the parameter's value without the effect
    prior: tuple[float, float]  # the range searched by the fit
    magnitudes: tuple[float, ...]  # fingerprint values (deck effects: one drag each per packing)
    words: str  # what it is, in plain words
    deck: object = field(default=None, compare=False, repr=False)  # value -> {deck variable: value}
    chain: object = field(default=None, compare=False, repr=False)  # (t, T, value) -> T seen
    # the physics named when this effect is diagnosed: variants of one piece of physics (the
    # load cell's low-pass of order 1 or 2, the rolling resistance's law) share it, and the
    # ranking keeps the best variant of each family only, so a variant never competes with its
    # sibling for the claim
    family: str = ""
    shape: dict = field(default_factory=dict, compare=False)  # what tells the variant apart
    # the wider range the fit is given when it sits at an edge of `prior` (the value there is a
    # bound, not a fit; deck effects get drags at its ends): () for none
    wide: tuple[float, ...] = ()

    @property
    def physics(self) -> str:
        return self.family or self.name

    @property
    def wide_edges(self) -> tuple[float, ...]:
        """The ends of the wide range beyond the prior, where a widened deck effect needs
        fingerprint drags."""
        if self.kind != "deck" or not self.wide:
            return ()
        return tuple(v for v in self.wide if v < min(self.prior) or v > max(self.prior))

    def widened(self) -> "Effect":
        """This effect with its wide range as its prior (itself when it has none)."""
        return replace(self, prior=tuple(self.wide)) if self.wide else self

    @property
    def prior_edges(self) -> tuple[float, ...]:
        """The ends of the prior a deck effect's fingerprint must also reach (those that are
        not the absent value and lie beyond its magnitudes): without them a fit near the
        prior's edge extrapolates the shift linearly from the inner magnitudes (a 0.28 s
        ramp was fitted at 0.12 s from fingerprints at 0.05 and 0.15 s)."""
        if self.kind != "deck" or len(set(self.prior)) < 2:
            return ()
        lo, hi = min(self.magnitudes), max(self.magnitudes)
        return tuple(v for v in self.prior if v != self.absent and (v < lo or v > hi))

    def variables(self, value: float, base: dict) -> dict:
        return self.deck(value, base) if self.deck else {}

    def apply(self, t: np.ndarray, tension: np.ndarray, value: float) -> np.ndarray:
        return self.chain(t, tension, value) if self.chain else tension


def lowpass(t: np.ndarray, f: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """First-order low-pass (an RC / a load cell with one dominant pole), exact for a
    piecewise-linear input: y' = 2 pi fc (x - y)."""
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0:
        return np.asarray(f, float)
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    y = np.empty_like(f)
    y[0] = f[0]
    w = 2 * math.pi * cutoff_hz
    a = np.exp(-w * np.diff(t))
    # exact for x linear between samples: y(tau) = x(tau) - s/w + (y0 - x0 + s/w) exp(-w tau)
    for n in range(1, len(f)):
        dt = t[n] - t[n - 1]
        slope = (f[n] - f[n - 1]) / dt
        y[n] = f[n] - slope / w + a[n - 1] * (y[n - 1] - f[n - 1] + slope / w)
    return y


def lowpass2(t: np.ndarray, f: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Second-order Butterworth low-pass (a strain-gauge amplifier's usual anti-aliasing
    filter: damping ratio 1/sqrt 2, -3 dB at f_c), exact for a piecewise-linear input: the
    continuous filter discretised with a first-order hold (scipy.signal.cont2discrete, 'foh')
    and run by scipy.signal.lfilter from rest at the first value. An unevenly sampled trace is
    filtered on an even grid of its median step and read back by linear interpolation."""
    from scipy import signal

    f = np.asarray(f, float)
    if not np.isfinite(cutoff_hz) or cutoff_hz <= 0 or len(f) < 3:
        return f.copy()
    t = np.asarray(t, float)
    dt = float(np.median(np.diff(t)))
    even = np.allclose(np.diff(t), dt, rtol=1e-6, atol=0.0)
    tg = t if even else t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 2)
    xg = f if even else np.interp(tg, t, f)
    b, a = signal.butter(2, 2 * math.pi * cutoff_hz, analog=True)
    bd, ad, _ = signal.cont2discrete((b, a), dt, method="foh")
    bd = np.ravel(bd)
    y, _ = signal.lfilter(bd, ad, xg, zi=signal.lfilter_zi(bd, ad) * xg[0])
    return y if even else np.interp(t, tg, y)


def _friction_angle(mu: float) -> float:
    return math.degrees(math.atan(mu))


def _stiffness_in_series(value: float, base: dict) -> dict:
    k = float(base["K"])  # the drag's own stiffness (the deck's default or --set)
    return {"K": k / (1.0 + value)}  # value = K / K_chain: K_eff = K K_c / (K + K_c)


@functools.lru_cache(maxsize=None)
def material() -> MappingProxyType:
    """The grains' material as the decks set it by default (``inputs/material.in``): the
    grain-grain and grain-wall friction coefficients ``MU_GG``, ``MU_GW`` (tan of the friction
    angles phi_gg, phi_gw), the restitution ``E_REST`` and the density ``RHO`` [kg/m3]."""
    d = deck_variables()
    return MappingProxyType(
        {
            "MU_GG": math.tan(math.radians(float(d["phi_gg"]))),
            "MU_GW": math.tan(math.radians(float(d["phi_gw"]))),
            "E_REST": float(d["e_rest"]),
            "RHO": float(d["rho"]),
        }
    )


@functools.lru_cache(maxsize=None)
def _table() -> MappingProxyType:
    """The effects by name (:data:`EFFECTS`), made once the decks' material is read."""
    MU_GG, MU_GW, E_REST, RHO = (material()[k] for k in ("MU_GG", "MU_GW", "E_REST", "RHO"))
    return MappingProxyType(_effects(MU_GG, MU_GW, E_REST, RHO))


def __getattr__(name: str):
    """``EFFECTS`` and the material's ``MU_GG``, ``MU_GW``, ``E_REST``, ``RHO``: read from the
    decks on first use (importing this module reads no file)."""
    if name == "EFFECTS":
        return _table()
    if name in ("MU_GG", "MU_GW", "E_REST", "RHO"):
        return material()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _effects(MU_GG: float, MU_GW: float, E_REST: float, RHO: float) -> dict[str, Effect]:
    return {
        e.name: e
        for e in [
            Effect(
                "rolling_resistance",
                "deck",
                "mu_roll",
                "-",
                0.0,
                (0.0, 0.3),
                (0.05, 0.2),
                "the grains resist rolling (rough or non-spherical grains): a constant torque "
                "mu_r R F_n against any rotation (LIGGGHTS' cdt), grain-grain and grain-wall",
                deck=lambda v, b: {"mu_roll": v},
                shape={"law": "cdt"},
                wide=(0.0, 0.6),
            ),
            Effect(
                "rolling_resistance_epsd2",
                "deck",
                "mu_roll",
                "-",
                0.0,
                (0.0, 0.3),
                (0.05, 0.2),
                "the grains resist rolling (rough or non-spherical grains): an elastic rolling "
                "spring whose torque is capped at mu_r R F_n (LIGGGHTS' epsd2), grain-grain and "
                "grain-wall, from the pour on (the bed is settled with it)",
                deck=lambda v, b: {
                    "mu_roll": v,
                    "roll_model": "epsd2",
                    "prepare": "mu_roll,roll_model",
                },
                family="rolling_resistance",
                shape={"law": "epsd2"},
                wide=(0.0, 0.6),
            ),
            Effect(
                "wall_friction",
                "deck",
                "mu_wall",
                "-",
                MU_GW,
                (0.05, 0.8),
                (0.15, 0.5),
                "sliding friction between the grains and the box's walls and base",
                deck=lambda v, b: {"phi_gw": _friction_angle(v)},
                wide=(0.02, 1.2),
            ),
            Effect(
                "grain_friction",
                "deck",
                "mu_grain",
                "-",
                MU_GG,
                (0.1, 0.9),
                (0.25, 0.5),
                "sliding friction between grains",
                deck=lambda v, b: {"phi_gg": _friction_angle(v)},
                wide=(0.05, 1.5),
            ),
            Effect(
                "restitution",
                "deck",
                "e",
                "-",
                E_REST,
                (0.1, 0.95),
                (0.3, 0.8),
                "how much of the energy of a collision between grains is kept",
                deck=lambda v, b: {"e_rest": v},
            ),
            Effect(
                "cohesion",
                "deck",
                "cohesion_energy_density",
                "J/m3",
                0.0,
                (0.0, 2e5),
                (2e4, 8e4),
                "the grains stick together (moisture, fines): SJKR cohesion energy density",
                deck=lambda v, b: {"cohesion": v},
                wide=(0.0, 6e5),
            ),
            Effect(
                "cable_slack",
                "deck",
                "",
                "",
                0.0,
                (1.0, 1.0),
                (1.0,),
                "the wire goes slack instead of pushing when the intruder overtakes the puller",
                deck=lambda v, b: {"cable": "yes"} if v > 0.5 else {},
            ),
            Effect(
                "chain_compliance",
                "deck",
                "K_over_K_chain",
                "-",
                0.0,
                (0.0, 4.0),
                (0.5, 1.5),
                "the wire and load cell stretch too: a spring K_chain in series with the modelled "
                "one (parameter K / K_chain)",
                deck=_stiffness_in_series,
                wide=(0.0, 12.0),
            ),
            Effect(
                "drag_ramp",
                "deck",
                "ramp_time",
                "s",
                0.0,
                (0.0, 0.4),
                (0.05, 0.15),
                "the piston accelerates to the drag rate over a finite time instead of at once",
                deck=lambda v, b: {"ramp": v},
                wide=(0.0, 1.0),
            ),
            Effect(
                "intruder_density",
                "deck",
                "rho_over_rho_grains",
                "-",
                1.0,
                (0.2, 3.0),
                (0.5, 2.0),
                "the intruder is lighter or heavier than the grains (an instrumented intruder: a "
                "shell with a sensor inside, or a steel one): its density over the grains'",
                deck=lambda v, b: {"rho_intr": v * float(b.get("rho", RHO))},
                wide=(0.1, 8.0),
            ),
            Effect(
                "intruder_diameter",
                "deck",
                "d_over_delta",
                "-",
                1.0,
                (0.6, 2.0),
                (0.8, 1.4),
                "the intruder is smaller or larger than the grains: its diameter over the grains' "
                "mean diameter, from the pour on (the bed is settled around it)",
                deck=lambda v, b: {"d_intr_ratio": v, "prepare": "d_intr_ratio"},
                wide=(0.4, 3.0),
            ),
            Effect(
                "intruder_friction",
                "deck",
                "mu_intruder",
                "-",
                MU_GG,
                (0.05, 0.9),
                (0.15, 0.6),
                "the intruder's surface is smoother or rougher than the grains': its sliding "
                "friction with the grains, from the pour on (the bed is settled around it)",
                deck=lambda v, b: {"mu_intr": v, "prepare": "mu_intr"},
                wide=(0.01, 1.5),
            ),
            Effect(
                "pulley_friction",
                "chain",
                "mu_pulley",
                "-",
                0.0,
                (0.0, 0.8),
                (0.1, 0.3),
                "friction where the wire turns round the pulley: the load cell, on the piston side, "
                "reads the wire tension times exp(mu pi/2) (capstan)",
                chain=lambda t, f, v: np.asarray(f, float) * math.exp(v * PULLEY_WRAP),
                wide=(0.0, 1.6),
            ),
            Effect(
                "sensor_lowpass",
                "chain",
                "cutoff_hz",
                "Hz",
                math.inf,
                (5.0, 500.0),
                (30.0, 100.0),
                "the load cell and its amplifier cannot follow fast changes: a first-order low-pass "
                "of cut-off f_c",
                chain=lambda t, f, v: lowpass(t, f, v),
                shape={"order": 1},
                wide=(1.5, 2000.0),
            ),
            Effect(
                "sensor_lowpass_2nd",
                "chain",
                "cutoff_hz",
                "Hz",
                math.inf,
                (5.0, 500.0),
                (30.0, 100.0),
                "the load cell and its amplifier cannot follow fast changes: a second-order "
                "(Butterworth) low-pass of cut-off f_c, the usual anti-aliasing filter of a "
                "strain-gauge amplifier",
                chain=lambda t, f, v: lowpass2(t, f, v),
                family="sensor_lowpass",
                shape={"order": 2},
                wide=(1.5, 2000.0),
            ),
        ]
    }


def deck_of(items, base: dict, extra: dict | None = None) -> dict:
    """The drag's deck variables for several effects at once, `items` [(Effect, value), ...]
    (chain effects add none), with `extra` variables: merged, and the variables that act from
    the pour on (``prepare``) of all of them joined."""
    out = dict(extra or {})
    prepare = [x for x in str(out.pop("prepare", "")).split(",") if x]
    for e, v in items:
        d = dict(e.variables(v, base))
        prepare += [x for x in str(d.pop("prepare", "")).split(",") if x and x not in prepare]
        out.update(d)
    if prepare:
        out["prepare"] = ",".join(prepare)
    return out


def select(names: list[str] | None) -> list[Effect]:
    """The effects searched for `names` (all when None): a name selects its family's variants
    too (``sensor_lowpass``: both orders)."""
    if not names:
        return list(_table().values())
    return [e for e in _table().values() if e.name in names or e.physics in names]


def fit_coordinate(effect: Effect, value: float) -> float:
    """A coordinate in which an effect's signature moves roughly linearly, 0 when absent:
    the low-pass as 1/f_c (its time constant); the ramp as sqrt(t_r) (the tether's travel
    V t^2 / 2 t_r puts the time to reach a given load at sqrt(2 t_r x / V)); the chain
    compliance as 1 - K_eff / K = x / (1 + x) (the loading slope is K_eff V); the intruder's
    density and diameter ratios as their logarithms; every other parameter as its change."""
    if effect.physics == "sensor_lowpass":
        return 0.0 if not np.isfinite(value) else 1.0 / value
    if effect.name == "drag_ramp":
        return math.sqrt(max(value, 0.0))
    if effect.name == "chain_compliance":
        return value / (1.0 + value)
    if effect.name in RATIO_EFFECTS:
        return math.log(value) if value > 0 else -math.inf
    return value - effect.absent


def from_coordinate(effect: Effect, u: float) -> float:
    if effect.physics == "sensor_lowpass":
        return math.inf if u <= 0 else 1.0 / u
    if effect.name == "drag_ramp":
        return u * u
    if effect.name == "chain_compliance":
        return u / (1.0 - u) if u < 1.0 else math.inf
    if effect.name in RATIO_EFFECTS:
        return math.exp(u)
    return u + effect.absent
