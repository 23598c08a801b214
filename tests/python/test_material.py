"""The decks' contact model (inputs/material.in and the wall files), checked on the physics it
must give: a sphere rolling on the base plane under rolling resistance.

For a sphere of mass m and radius R rolling without slipping against a resisting torque
M = mu_r R F_n = mu_r R m g, the contact friction F and the torque act together:
m a = F, (2/5) m R^2 a / R = -F R - M, so a = -mu_r g / (1 + 2/5) = -mu_r g / 1.4 whatever
the law that caps the torque at M (LIGGGHTS' `cdt` from the first rotation, `epsd2` once its
rolling spring has wound up). Without rolling resistance the sphere rolls on (a = 0).
"""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from intruder.paths import find_driver, find_inputs

pytestmark = pytest.mark.driver

G = 9.81
V0 = 0.14  # m/s, launched sliding without spin: it rolls at 5/7 V0 = 0.1 m/s after ~14 ms
R = 0.005


def roll(tmp_path, **variables):
    inputs = find_inputs()
    deck = tmp_path / "in.roll"
    deck.write_text(
        f"""
atom_style granular
atom_modify map array
boundary p p f
newton off
communicate single vel yes
units si
region box block 0 1 0 0.05 0 0.05 units box
create_box 2 box
variable r_min equal {R}
variable neigh_skin equal {0.2 * 2 * R}
include {inputs}/material.in
include {inputs}/walls_parametric.in
create_atoms 1 single 0.1 0.025 {R} units box
set atom 1 diameter {2 * R} density 2650
velocity all set {V0} 0 0 units box
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix integr all nve/sphere
variable t equal time
variable vx equal vx[1]
variable wy equal omegay[1]
fix out all print 200 "${{t}} ${{vx}} ${{wy}}" file roll.txt screen no title none
run 15000
"""
    )
    cmd = [str(find_driver()), "-in", str(deck), "-log", "log.roll"]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    with open(tmp_path / "screen.txt", "wb") as f:
        p = subprocess.run(
            cmd,
            cwd=tmp_path,
            stdout=f,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            timeout=300,
        )
    screen = (tmp_path / "screen.txt").read_text(errors="replace")
    return p.returncode, screen, (np.loadtxt(tmp_path / "roll.txt") if p.returncode == 0 else None)


def rolling(rows: np.ndarray) -> np.ndarray:
    """The rows of the rolling stage: v = omega R within 1 %, still moving (v > V0 / 5)."""
    v, w = rows[:, 1], rows[:, 2]
    return (np.abs(v - w * R) < 0.01 * np.abs(v)) & (v > V0 / 5)


def deceleration(rows: np.ndarray) -> float:
    """The mean deceleration over the rolling stage."""
    sel = rolling(rows)
    assert sel.sum() >= 10, "the sphere never rolled"
    return -float(np.polyfit(rows[sel, 0], rows[sel, 1], 1)[0])


@pytest.mark.parametrize("law", ["cdt", "epsd2"])
def test_rolling_resistance_decelerates_a_rolling_sphere_at_mu_r_g_over_1_4(tmp_path, law):
    mu_r = 0.1
    code, screen, rows = roll(tmp_path, mu_roll=mu_r, roll_model=law)
    assert code == 0, screen[-2000:]
    assert f"rolling_friction {law}" in screen
    a = deceleration(rows)
    assert a == pytest.approx(mu_r * G / 1.4, rel=0.05), (law, a)
    # it rolls from the end of the sliding stage (~14 ms) until it has nearly stopped
    assert rows[rolling(rows), 0].min() < 0.03


def test_without_rolling_resistance_the_sphere_rolls_on(tmp_path):
    code, screen, rows = roll(tmp_path)
    assert code == 0, screen[-2000:]
    assert "rolling_friction" not in screen.split("material.in: pair_style")[1].splitlines()[0]
    assert abs(deceleration(rows)) < 0.01 * 0.1 * G / 1.4


def test_an_unknown_rolling_law_is_refused_by_name(tmp_path):
    code, screen, _ = roll(tmp_path, mu_roll=0.1, roll_model="epsd9")
    assert code == 1
    assert "ERROR: material.in: roll_model must be cdt or epsd2, got epsd9" in screen
