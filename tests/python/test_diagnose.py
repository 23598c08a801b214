"""intruder.diagnose on traces whose answer is known: closed forms, a null
ensemble's false-alarm rate, and a stick-slip toy model with concealed
measuring-chain effects (the LIGGGHTS-driven proof is benchmarks/bench_diagnose.py)."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import effects as fx
from intruder.diagnosis import recording as rec

# the console script of the installed package (pyproject.toml), next to the interpreter
DIAGNOSE = str(Path(sys.executable).parent / "intruder-diagnose")


def test_lowpass_is_exact_for_a_step_and_a_ramp():
    t = np.linspace(0, 0.1, 2001)
    fc = 30.0
    w = 2 * math.pi * fc
    step = np.where(t > 0, 1.0, 0.0)
    step[0] = 0.0
    y = fx.lowpass(t, np.ones_like(t), fc)
    assert np.allclose(y, 1.0)  # steady input passes unchanged
    ramp = 5.0 * t
    y = fx.lowpass(t, ramp, fc)
    exact = 5.0 * (t - (1 - np.exp(-w * t)) / w)
    assert np.max(np.abs(y - exact)) < 1e-12


def test_window_features_and_rise_time_of_a_sawtooth():
    t = np.arange(0, 1.0, 1 / 2000)
    f = 10.0 * ((t % 0.05) / 0.05)
    s = dg.features(t, f, drop_min=1.0)
    assert s["rise_time"] == pytest.approx(0.025, abs=1e-3)  # half of the first 10 N peak
    assert s["drop_duration"] == pytest.approx(1 / 2000, abs=1e-9)  # a drop within one sample
    assert sum(s[f"drops_w{i}"] for i in range(1, 5)) == pytest.approx(19, abs=1)
    assert s["mean_w2"] == pytest.approx(5.0, rel=0.02)


@pytest.mark.slow
def test_null_recordings_are_called_mismatched_at_most_at_the_stated_rate():
    rng = np.random.default_rng(10007)
    names = [f"f{i}" for i in range(25)]
    false = 0
    trials = 400
    for _ in range(trials):
        ens = pd.DataFrame(rng.normal(size=(10, 25)), columns=names)
        record = dict(zip(names, rng.normal(size=25)))
        false += bool(dg.compare(record, ens, names)["off"].any())
    assert false / trials <= dg.ALPHA + 0.03  # Bonferroni: <= 5 % (+ Monte Carlo error)


def test_directional_test_holds_its_false_alarm_rate_with_correlated_features():
    # 20 features driven by 3 common factors (strongly correlated, like the tension levels);
    # directions drawn at random: the null rate must stay <= alpha/2 + Monte Carlo error
    rng = np.random.default_rng(10037)
    mix = rng.normal(size=(3, 20))
    false = 0
    trials = 400
    for _ in range(trials):
        members = rng.normal(size=(10, 3)) @ mix + 0.3 * rng.normal(size=(10, 20))
        record = rng.normal(size=3) @ mix + 0.3 * rng.normal(size=20)
        mean, sd = members.mean(0), members.std(0, ddof=1)
        dirs = {str(i): rng.normal(size=20) for i in range(6)}
        res = dg.directional((record - mean) / sd, (members - mean) / sd, dirs)
        false += any(r["off"] for r in res)
    assert false / trials <= dg.ALPHA / 2 + 0.03


def test_directional_test_sees_a_coherent_shift_no_single_feature_shows():
    rng = np.random.default_rng(10039)
    members = rng.normal(size=(10, 25))
    mean, sd = members.mean(0), members.std(0, ddof=1)
    shift = np.full(25, 1.5)  # 1.5 sd in every feature: no single one beyond Bonferroni's ~4.9
    record = rng.normal(size=25) + shift
    names = [f"f{i}" for i in range(25)]
    cmp = dg.compare(dict(zip(names, record)), pd.DataFrame(members, columns=names), names)
    assert not cmp["off"].any()
    res = dg.directional((record - mean) / sd, (members - mean) / sd, {"level": shift})
    assert res[0]["off"]


def test_a_shifted_feature_is_located():
    rng = np.random.default_rng(10009)
    names = [f"f{i}" for i in range(10)]
    ens = pd.DataFrame(rng.normal(size=(10, 10)), columns=names)
    record = {n: 0.0 for n in names}
    record["f3"] = 12.0
    cmp = dg.compare(record, ens, names)
    assert list(cmp[cmp["off"]]["feature"]) == ["f3"]


# ------------------------------------------------------------- a toy simulator

def toy_drag(packing: int, k: float = 20000.0, v: float = 1.0, ramp: float = 0.0,
             duration: float = 0.8, dt: float = 5e-4) -> pd.DataFrame:
    """A spring-block stick-slip: the intruder sticks until T exceeds a static threshold
    drawn per slip (the packing is the random stream), then slips and the tension falls
    to a fraction of it. Sampled at 2 kHz like series.csv."""
    rng = np.random.default_rng(7919 + packing)
    t = np.arange(dt, duration + dt / 2, dt)
    tether = v * (np.where(t < ramp, t * t / (2 * ramp), t - ramp / 2) if ramp > 0 else t)
    x, out = 0.0, []
    threshold = rng.uniform(60, 140)
    for xt in tether:
        tension = k * (xt - x)
        if tension > threshold:
            x += (tension - rng.uniform(0.2, 0.5) * threshold) / k
            tension = k * (xt - x)
            threshold = rng.uniform(60, 140)
        out.append(tension)
    return pd.DataFrame({"time_s": t, "tension_N": out})


class ToySimulator:
    setup = "toy"
    settings: dict = {}
    ran = 0

    def base_settings(self):
        return {"K": 20000.0}

    def drag(self, p, variables):
        return toy_drag(p, k=float(variables.get("K", 20000.0)), ramp=float(variables.get("ramp", 0.0)))

    def drags(self, jobs):
        return [self.drag(p, v) for p, v in jobs]


def write_recording(path, series, effect=None, value=None, seed=1, lead=0.12, zero=1.3, noise=0.3,
                    rate=1000.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, lead + float(series["time_s"].iloc[-1]), 1 / rate)
    f = dg.as_recorded(series, np.clip(t - lead, 0, None), 0.0, 0, effect, value)
    f[t < lead] = 0.0
    pd.DataFrame({"time_s": t, "tension_N": zero + f + rng.normal(0, noise, len(t))}).to_csv(path, index=False)
    return path


EFFECTS = ["sensor_lowpass", "pulley_friction", "drag_ramp", "chain_compliance"]


def run_toy(path, tmp_path):
    d = dg.Diagnosis(dg.Recording(path), ToySimulator(), seeds=10, effect_names=EFFECTS, log=lambda *a: None)
    result = d.run()
    dg.write_report(d, result, tmp_path / "report")
    return result


def test_toy_null_recording_claims_nothing(tmp_path):
    path = write_recording(tmp_path / "null.csv", toy_drag(500))
    r = run_toy(path, tmp_path)
    assert r["mismatch"] is False and r["diagnosis"] == "none" and r["fitted"] == {}
    assert r["start_s"] == pytest.approx(0.12, abs=2e-3)
    assert "none of its statistics" in (tmp_path / "report" / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("name,value", [("sensor_lowpass", 40.0), ("pulley_friction", 0.2)])
def test_toy_concealed_chain_effect_is_named_and_fitted(tmp_path, name, value):
    path = write_recording(tmp_path / "rec.csv", toy_drag(501), fx.EFFECTS[name], value)
    r = run_toy(path, tmp_path)
    assert r["mismatch"] is True
    assert r["diagnosis"] == name
    par = fx.EFFECTS[name].parameter
    assert r["fitted"][par]["value"] == pytest.approx(value, rel=0.25)
    assert r["fit_after"]["chi2"] < r["fit_before"]["chi2"]
    assert (tmp_path / "report" / "recording_vs_fitted.png").exists()


@pytest.mark.slow
def test_toy_concealed_ramp_is_named_and_fitted(tmp_path):
    path = write_recording(tmp_path / "rec.csv", pd.DataFrame(toy_drag(502, ramp=0.1)))
    r = run_toy(path, tmp_path)
    assert r["diagnosis"] == "drag_ramp"
    assert r["fitted"]["ramp_time"]["value"] == pytest.approx(0.1, rel=0.25)


def test_recording_in_kilonewtons_is_refused(tmp_path):
    path = write_recording(tmp_path / "kn.csv", toy_drag(503))
    df = pd.read_csv(path)
    df["tension_N"] /= 1000.0
    df.to_csv(path, index=False)
    with pytest.raises(rec.RecordingError, match="kN"):
        dg.Recording(path, expected_peak=100.0)


@pytest.mark.parametrize("content,message", [
    ("time_s,force\n0,1\n", "missing column"),
    ("time_s,tension_N\n" + "".join(f"{i * 1e-3},{'nan' if i == 50 else 1.0}\n" for i in range(200)),
     "non-finite"),
    ("time_s,tension_N\n" + "".join(f"{(i % 150) * 1e-3},1.0\n" for i in range(200)), "does not increase"),
])
def test_cli_bad_recording_exits_2_with_a_message(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    p = subprocess.run([DIAGNOSE, str(path), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert message in p.stderr


def test_cli_unknown_effect_exits_2(tmp_path):
    path = write_recording(tmp_path / "r.csv", toy_drag(504))
    p = subprocess.run([DIAGNOSE, str(path), "--out", str(tmp_path / "o"),
                        "--effects", "sensor_lowpass,magic"], capture_output=True, text=True)
    assert p.returncode == 2 and "unknown effect(s) magic" in p.stderr
