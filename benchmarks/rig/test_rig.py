"""Tests of the independent rig's own measuring chain and spring (docs/rig.md).

    /usr/bin/python3 -m pytest -q -p no:cacheprovider benchmarks/rig/test_rig.py

The spring tests run the rig's deck (`rig.in`, stock /usr/bin/liggghts) without a bed:
one anchored grain, the piston pulling slowly (1 cm/s) for 0.05 s, well below the chain's
own mode (~400 Hz), so the pull is quasi-static.
"""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import chain  # noqa: E402
import make_recordings as mk  # noqa: E402

LIGGGHTS = "/usr/bin/liggghts"


# ------------------------------------------------------------------ load cell low-pass


def steady_gain(f_hz: float, fc: float, fs: float = chain.FINE_HZ) -> float:
    t = np.arange(0, 40 / f_hz + 1.0, 1 / fs)
    y = chain.lowpass(np.sin(2 * math.pi * f_hz * t), fc, fs)
    tail = t > t[-1] - 10 / f_hz  # steady state: the last 10 periods
    return float(np.sqrt(2 * np.mean(y[tail] ** 2)))


@pytest.mark.parametrize("fc", [5.0, 20.0, 50.0])
def test_butterworth_minus_3db_at_cutoff(fc):
    # |H(fc)| = 1/sqrt(2) (pre-warped bilinear transform: exact at fc); rms of a sine over whole
    # periods, so the tolerance is the discretisation of the rms only
    assert steady_gain(fc, fc) == pytest.approx(1 / math.sqrt(2), rel=2e-3)


def test_butterworth_second_order_rolloff_and_dc():
    fc = 10.0
    assert steady_gain(0.5, fc) == pytest.approx(1.0, abs=1e-3)  # flat: 1 - (f/fc)^4 / 2
    # 2nd-order Butterworth: |H| = 1 / sqrt(1 + (f/fc)^4) -> 1/100.005 at 10 fc
    assert steady_gain(10 * fc, fc) == pytest.approx(1 / math.sqrt(1 + 10**4), rel=0.02)


def test_butterworth_rejects_cutoff_above_nyquist():
    with pytest.raises(ValueError, match="cut-off"):
        chain.butterworth2_coefficients(12000.0, 20000.0)


# ------------------------------------------------------------------ pulley


def test_capstan_factor():
    mu = 0.2
    assert chain.capstan_factor(mu, 1.0) == pytest.approx(math.exp(mu * 2 * math.pi / 3), rel=1e-9)
    assert chain.capstan_factor(mu, 0.0) == pytest.approx(1.0)  # a wire at rest: no friction
    # Euler-Eytelwein for the rig's 120 deg wrap: T_cell / T = e^(0.2 x 2.094) = 1.5203
    assert chain.capstan_factor(mu, 1.0) == pytest.approx(1.5203, abs=1e-4)


def synthetic_wire(t_end=1.0, tension=50.0, v=1.0):
    t = np.arange(1e-4, t_end, 1e-4)
    return {
        "t_s": t,
        "T_wire_N": np.full_like(t, tension),
        "tether_x_m": 0.1 + v * t,
        "intruder_x_m": 0.1 + v * t - tension / 20000.0,
        "tether_v_m_s": np.full_like(t, v),
    }


def test_record_applies_capstan_offset_noise_and_lead_in():
    s = chain.ChainSettings(zero_N=3.0, lead_in_s=0.2, mu_pulley=0.25, seed=7)
    rec = chain.record(synthetic_wire(), s)
    dt = np.diff(rec["time_s"])
    assert np.allclose(dt, 1e-3, atol=1e-9)  # 1 kHz
    idle = rec["time_s"] < 0.19
    loaded = rec["time_s"] > 0.25
    # idle: the zero offset and 0.3 N of noise (sd of 190 samples: +-0.05 N at 3 sigma)
    assert np.mean(rec["tension_N"][idle]) == pytest.approx(3.0, abs=0.1)
    assert np.std(rec["tension_N"][idle]) == pytest.approx(0.3, abs=0.05)
    assert np.mean(rec["tension_N"][loaded]) - 3.0 == pytest.approx(
        50 * math.exp(0.25 * chain.WRAP), abs=0.05
    )
    # encoders: tether within its noise of the truth
    x_true = 0.1 + (rec["time_s"][loaded] - 0.2)
    assert np.std(rec["tether_x_m"][loaded] - x_true) < 5e-5


def test_gyroscope_first_order_step_response_bias_and_noise():
    """The gyroscope's first-order low-pass answers a step with 1 - exp(-2 pi fc t) taken half a
    sample later (the bilinear transform's delay), within its error (T/tau)^2/12 = 8e-5 at 31.8
    samples per time constant (measured 1.2e-4; bound 5e-4), and the recording's spin
    channel carries the bias and the noise: idle mean GYRO_BIAS and sd GYRO_SD within 3 sd of
    their estimators on 190 samples; once spinning at a steady 30 rad/s, 30 + bias."""
    fs, fc = chain.FINE_HZ, chain.GYRO_BANDWIDTH_HZ
    t = np.arange(0, 0.02, 1 / fs)
    y = chain.first_order(np.ones_like(t), fc, fs)
    assert np.max(np.abs(y - (1 - np.exp(-2 * math.pi * fc * (t + 0.5 / fs))))) < 5e-4
    w = synthetic_wire()
    w["omega_y_rad_s"] = np.full_like(w["t_s"], 30.0)
    s = chain.ChainSettings(lead_in_s=0.2, seed=11)
    rec = chain.record(w, s)
    idle, spinning = rec["time_s"] < 0.19, rec["time_s"] > 0.3
    n = idle.sum()
    assert np.mean(rec["intruder_wy_rad_s"][idle]) == pytest.approx(
        chain.GYRO_BIAS, abs=3 * chain.GYRO_SD / n**0.5
    )
    assert np.std(rec["intruder_wy_rad_s"][idle]) == pytest.approx(
        chain.GYRO_SD, rel=3 / (2 * n) ** 0.5
    )
    assert np.mean(rec["intruder_wy_rad_s"][spinning]) == pytest.approx(
        30.0 + chain.GYRO_BIAS, abs=0.1
    )
    assert "intruder_wy_rad_s" not in chain.record(synthetic_wire(), s)  # a deck output without it


# ------------------------------------------------------------------ nuisance draws


def test_nuisance_timestep_within_a_fifth_of_rayleigh_and_seeds_prime():
    plan = mk.make_plan("full", 20, 1, 20260)
    assert len(plan["recordings"]) == 32
    for it in plan["recordings"].values():
        n = it["nuisance"]
        t_r = mk.rayleigh_time(n["rho"], 0.45 * mk.D_NOM)
        assert n["dt"] <= 0.2 * t_r * (1 + 1e-12)
        assert abs(n["rho"] / 2650 - 1) <= 0.05
        for k in ("fill1", "fill2", "sizes"):
            assert it["seeds"][k] > 900000 and mk.is_prime(it["seeds"][k])
    seeds = [
        it["seeds"][k] for it in plan["recordings"].values() for k in ("fill1", "fill2", "sizes")
    ]
    assert len(set(seeds)) == len(seeds)


def test_a_restricted_plan_repeats_one_effect_on_other_packings():
    """--effects/--strengths: only those items, their values in the strength's range, and with
    a plan seed of another residue mod 97 seeds disjoint from the full plan's."""
    full = mk.make_plan("full", 20, 1, 20260)
    rep = mk.make_plan("full", 0, 4, 20283, ["rolling_resistance"], ["plain"])
    lo, hi = mk.MAGNITUDES["rolling_resistance"]["plain"]
    assert len(rep["recordings"]) == 4
    for it in rep["recordings"].values():
        assert (
            it["effect"] == "rolling_resistance"
            and it["strength"] == "plain"
            and lo <= it["value"] <= hi
        )
    seeds = lambda plan: {
        it["seeds"][k] for it in plan["recordings"].values() for k in ("fill1", "fill2", "sizes")
    }
    assert len(seeds(rep)) == 12 and not seeds(rep) & seeds(full)


@pytest.mark.parametrize(
    "arg,value,named",
    [("--effects", "rolling,wall_friction", "rolling"), ("--strengths", "strong", "strong")],
)
def test_an_unknown_effect_or_strength_is_refused_by_name_before_anything_is_made(
    tmp_path, arg, value, named
):
    """As a batch job runs it, output to files: exit 2, the message names the option and the
    bad value, and no output folder (no plan, no drag) is made."""
    out = tmp_path / "rec"
    with open(tmp_path / "stdout.txt", "w") as so, open(tmp_path / "stderr.txt", "w") as se:
        rc = subprocess.run(
            [sys.executable, str(HERE / "make_recordings.py"), "--out", str(out), arg, value],
            stdout=so,
            stderr=se,
        ).returncode
    err = (tmp_path / "stderr.txt").read_text()
    assert rc == 2 and f"{arg}: unknown {named} " in err and not out.exists()


# ------------------------------------------------------------------ the deck's spring (LIGGGHTS)


def run_no_bed(tmp: Path, **variables) -> dict:
    args = [
        LIGGGHTS,
        "-in",
        str(HERE / "rig.in"),
        "-log",
        str(tmp / "log.lammps"),
        "-screen",
        str(tmp / "screen.txt"),
        "-var",
        "out",
        str(tmp),
        "-var",
        "bed",
        "0",
        "-var",
        "hold",
        "1",
        "-var",
        "V",
        "0.01",
        "-var",
        "t_drag_max",
        "0.05",
        "-var",
        "dt",
        "5e-5",
    ]
    for k, v in variables.items():
        args += ["-var", k, str(v)]
    with open(tmp / "stdout.txt", "w") as out:
        rc = subprocess.run(args, stdout=out, stderr=subprocess.STDOUT, cwd=tmp).returncode
    assert rc == 0, (tmp / "log.lammps").read_text()[-2000:]
    return chain.read_wire(tmp / "wire.csv")


needs_liggghts = pytest.mark.skipif(shutil.which(LIGGGHTS) is None, reason="no stock LIGGGHTS")


def loading_slope(w: dict) -> float:
    ext = w["tether_x_m"] - w["intruder_x_m"]
    half = len(ext) // 2  # after the chain's start-up transient
    return float(np.polyfit(ext[half:], w["T_wire_N"][half:], 1)[0])


@needs_liggghts
@pytest.mark.parametrize("ratio", [0.5, 2.0])
def test_series_spring_effective_stiffness(tmp_path, ratio):
    # the load cell reads K_c (x_t - x_n) + damper; quasi-statically T = K K_c / (K + K_c) (x_t - x_i).
    # Tolerance 0.5 %: the damper adds c (v_t - v_n) ~ 0.02 N, constant, which the slope ignores;
    # the node's inertia at 1 cm/s is below 1e-6 N.
    K = 20000.0
    kc = K / ratio
    w = run_no_bed(tmp_path, kc_ratio=ratio)
    assert loading_slope(w) == pytest.approx(K * kc / (K + kc), rel=5e-3)


@needs_liggghts
def test_rigid_chain_reads_the_spring(tmp_path):
    w = run_no_bed(tmp_path)
    assert loading_slope(w) == pytest.approx(20000.0, rel=1e-6)


@needs_liggghts
def test_piston_cosine_start(tmp_path):
    # cosine start over t_r: v = V/2 (1 - cos(pi t / t_r)); after t_r the tether lags the
    # step start by V t_r / 2
    tr, V = 0.02, 0.01
    w = run_no_bed(tmp_path, ramp=tr)
    t, x, v = w["t_s"], w["tether_x_m"], w["tether_v_m_s"]
    mid = np.argmin(abs(t - tr / 2))
    assert v[mid] == pytest.approx(V / 2 * (1 - math.cos(math.pi * t[mid] / tr)), rel=1e-6)
    late = t > 1.5 * tr
    assert np.allclose(x[late] - x[0], V * (t[late] - tr / 2), atol=1e-9)


# ------------------------------------------------------------------ the proof's scoring


def test_prove_scores_the_targets_on_every_set_and_converts_the_wrap_angle(tmp_path):
    """Scored against a plan's truth: an effect-free recording named unidentified is clean; the
    plain pulley named with mu 10 % above the model's 90-degree equivalent of the rig's 120 is
    right, +10 %, its 90 % interval holding the truth; every other effect named grain friction is
    wrong. In a second set, a pair named as the pair is right, named by one of its two partly
    right (not wrong), and a bed outside the library named anything is wrong."""
    import json
    import prove

    plan = mk.make_plan("full", 20, 1, 20260)
    beyond = mk.make_plan(
        "beyond", 0, 1, 20261, effects=["chain_compliance+sensor_lowpass", "dense_pour"]
    )
    out = tmp_path / "out"
    sets = {}
    for folder, p in (("full", plan), ("beyond", beyond)):
        rec = tmp_path / folder
        (rec / "truth").mkdir(parents=True)
        (rec / "truth" / "manifest.json").write_text(json.dumps(p))
        sets[folder] = rec
    answers = {}
    names = {}
    for name, t in plan["recordings"].items():
        names.setdefault((t["effect"], t["strength"]), name)
    for (effect, strength), name in names.items():
        if effect == "none":
            answers[("full", name)] = ("unidentified", None)
        elif effect == "pulley_friction" and strength == "plain":
            mu = plan["recordings"][name]["value"] * 4 / 3
            answers[("full", name)] = (
                effect,
                {"value": mu * 1.1, "interval": [0.9 * mu, 1.3 * mu]},
            )
        else:
            answers[("full", name)] = ("grain_friction", {"value": 0.5})
    for name, t in beyond["recordings"].items():
        answers[("beyond", name)] = (
            "sensor_lowpass" if "+" in t["effect"] else "rolling_resistance",
            None,
        )
    for (folder, name), (got, par) in answers.items():
        d = out / "diag" / folder / name
        d.mkdir(parents=True)
        (d / "diagnosis.json").write_text(
            json.dumps(
                {
                    "diagnosis": got,
                    "fitted": {} if par is None else {"p": par},
                    "fit_before": {"chi2": 50.0},
                    "fit_after": {"chi2": 10.0},
                }
            )
        )
        (d / "wall_s.txt").write_text("1\n0\n")
    table, counts = prove.score([sets["full"], sets["beyond"]], out, "tension", "prove.py ...")
    rows = [
        [c.strip() for c in line.strip()[1:-1].split("|")]
        for line in table.splitlines()
        if line.startswith("|")
    ]
    assert "prove.py ..." in table  # the command that regenerates it
    # one null diagnosed, unidentified: counted as not named
    assert ["effect-free: no effect named on >= 95 %", "1 of 1 (100 %)", "**met**"] in rows
    # plain: only the pulley named right, of 6
    assert counts["plain"] == 6 and counts["plain_right"] == 1
    # the pulley's fitted value is scored against mu x (2 pi/3)/(pi/2), its interval holds it
    assert any("+10 %" in r for r in rows) and counts["in_interval"] == counts["intervals"] == 1
    # 6 subtle named wrong, the pair partly right, the dense bed wrong: 7 wrong of 8
    assert counts["hard"] == 8 and counts["hard_wrong"] == 7 and counts["wrong"] == 12
    assert (
        prove.kind("chain_compliance+sensor_lowpass") == "pair"
        and prove.kind("dense_pour") == "beyond"
    )


def test_prove_reads_what_the_model_shows_at_the_nearest_magnitude_of_the_variant_meant():
    import prove

    det = {
        "effects": {
            "rolling_resistance": [{"value": 0.2, "calls": 3, "packings": 3}],
            "rolling_resistance_epsd2": [
                {"value": 0.05, "calls": 0, "packings": 3},
                {"value": 0.2, "calls": 2, "packings": 3},
                {"value": 0.3, "calls": 3, "packings": 3},
            ],
            "wall_friction": [
                {"value": 0.5, "calls": 0, "packings": 3},
                {"value": 0.8, "calls": 1, "packings": 3},
            ],
            "sensor_lowpass_2nd": [
                {"value": 23.2, "calls": 8, "packings": 8},
                {"value": 64.6, "calls": 5, "packings": 8},
            ],
        }
    }
    diag = {"detectability": det}
    # the rig's rolling resistance is epsd2's: that variant's table, not the cdt's
    assert prove.shown(diag, "rolling_resistance", 0.211) == "2/3 at 0.2"
    assert prove.shown(diag, "wall_friction", 0.724) == "1/3 at 0.8"
    # nearest on a log scale: 41.5 Hz is nearer 64.6 (x1.56) than 23.2 (x1.79)
    assert prove.shown(diag, "sensor_lowpass", 41.5) == "5/8 at 64.6"
    assert prove.shown(diag, "none", None) == "" and prove.shown({}, "wall_friction", 0.7) == ""


def test_a_proof_killed_mid_diagnosis_leaves_its_recording_to_the_next(tmp_path, monkeypatch):
    """A proof's claim on a recording is a lock that dies with its process: a proof killed
    mid-diagnosis (kill -9) leaves the claim file, and the next proof diagnoses that recording;
    a recording a live proof holds is skipped, and taken once it is released; a recording
    already diagnosed is not diagnosed again."""
    import os
    import signal
    import prove

    rec = tmp_path / "full"
    (rec / "tension").mkdir(parents=True)
    (rec / "setup.json").write_text('{"setup": "calibration", "diagnose_set": []}')
    for n in ("rig_00", "rig_01"):
        (rec / "tension" / f"{n}.csv").write_text("time_s,tension_N\n0,0\n")
    out = tmp_path / "proof"
    calls = tmp_path / "calls.txt"
    fake = tmp_path / "fake.py"  # the diagnosis: writes its diagnosis.json, counts its calls
    fake.write_text(
        "import sys, pathlib\n"
        "o = pathlib.Path(sys.argv[sys.argv.index('--out') + 1])\n"
        "(o / 'diagnosis.json').write_text('{}')\n"
        f"open({str(calls)!r}, 'a').write(o.name + '\\n')\n"
    )
    monkeypatch.setattr(prove, "DIAGNOSE", [sys.executable, str(fake)])
    # a proof that claimed rig_00 and was killed before it finished
    d0 = out / "diag" / "full" / "rig_00"
    d0.mkdir(parents=True)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; sys.path.insert(0, sys.argv[1]); import prove; "
            "from pathlib import Path; fd = prove.claim_recording(Path(sys.argv[2])); "
            "print(fd is not None, flush=True); time.sleep(60)",
            str(HERE),
            str(d0),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "True"
        assert prove.claim_recording(d0) is None  # held by a live process
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # a live proof holds rig_01
    d1 = out / "diag" / "full" / "rig_01"
    d1.mkdir(parents=True)
    held = prove.claim_recording(d1)
    assert held is not None and (d0 / "claim").exists()
    prove.diagnose_all(rec, out, "tension", 1, None, None)
    assert calls.read_text().split() == ["rig_00"]
    assert (d0 / "wall_s.txt").read_text().split()[1] == "0"  # its exit status
    assert not (d1 / "diagnosis.json").exists()
    os.close(held)
    prove.diagnose_all(rec, out, "tension", 1, None, None)
    assert calls.read_text().split() == ["rig_00", "rig_01"]
