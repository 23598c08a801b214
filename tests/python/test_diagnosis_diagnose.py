"""intruder.diagnosis.diagnose: the whole data flow on a toy simulator whose answers are known, and
the command line's refusals before any run."""
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from intruder.diagnosis import effects as fx
from intruder.diagnosis import gate, method_hash

from diagnosis_toy import run_toy, toy_drag, write_recording


DIAGNOSE = [str(Path(sys.executable).parent / "intruder-diagnose")]


@pytest.mark.slow
def test_toy_null_recording_claims_nothing(tmp_path):
    path = write_recording(tmp_path / "null.csv", toy_drag(500))
    r = run_toy(path, tmp_path)
    assert r["mismatch"] is False and r["diagnosis"] == "none" and r["fitted"] == {}
    assert r["start_s"] == pytest.approx(0.12, abs=2e-3)
    assert "no missing physics is claimed" in (tmp_path / "report" / "report.md").read_text()
    # what the setup can show, from the model alone: a capstan's gain grows with mu, so does
    # its expected t; the strongest pulley and the slowest low-pass are called on every drag
    det = r["detectability"]
    pulley = sorted(det["effects"]["pulley_friction"], key=lambda x: x["value"])
    ts = [x["expected_t"] for x in pulley]
    assert ts == sorted(ts) and ts[-1] > det["critical_t"]
    assert pulley[-1]["calls"] == pulley[-1]["packings"] > 0
    slow = min(det["effects"]["sensor_lowpass"], key=lambda x: x["value"])
    assert slow["calls"] == slow["packings"] and slow["power"] > 0.99


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,value", [("sensor_lowpass", 20.0), ("sensor_lowpass_2nd", 20.0), ("pulley_friction", 0.3)]
)
def test_toy_concealed_chain_effect_is_named_and_fitted(tmp_path, name, value):
    path = write_recording(tmp_path / "rec.csv", toy_drag(501), [(fx.EFFECTS[name], value)])
    r = run_toy(path, tmp_path)
    assert r["mismatch"] is True
    # the physics is named (a low-pass of either order is the load cell's low-pass), and the
    # variant the fit picked is the one concealed
    assert r["diagnosis"] == fx.EFFECTS[name].physics, (r["diagnosis"], r["gate"])
    assert r["variant"] == name
    par = fx.EFFECTS[name].parameter
    assert r["fitted"][par]["value"] == pytest.approx(value, rel=0.25)
    assert r["fit_after"]["chi2"] < r["fit_before"]["chi2"]
    assert (tmp_path / "report" / "recording_vs_fitted.png").exists()


@pytest.mark.slow
def test_toy_concealed_ramp_is_named_and_fitted(tmp_path):
    path = write_recording(tmp_path / "rec.csv", toy_drag(502, ramp=0.15))
    r = run_toy(path, tmp_path)
    assert r["diagnosis"] == "drag_ramp", (r["diagnosis"], r["gate"])
    assert r["fitted"]["ramp_time"]["value"] == pytest.approx(0.15, rel=0.25)


@pytest.mark.slow
def test_toy_physics_outside_the_library_is_unidentified_not_misnamed(tmp_path):
    # a load cell whose gain drifts from 1 to 2 along the drag: no library effect is that
    s = toy_drag(503)
    drift = 1.0 + s["time_s"] / s["time_s"].iloc[-1]
    s = s.assign(tension_N=s["tension_N"] * drift)
    r = run_toy(write_recording(tmp_path / "rec.csv", s), tmp_path)
    assert r["mismatch"] is True
    assert r["diagnosis"] == "unidentified", (r["diagnosis"], r["gate"])
    assert (
        r["candidates"] and "outside the library" in (tmp_path / "report" / "report.md").read_text()
    )


@pytest.mark.slow
def test_toy_two_effects_at_once_are_named_as_a_pair(tmp_path):
    chain = [(fx.EFFECTS["pulley_friction"], 0.3), (fx.EFFECTS["sensor_lowpass"], 20.0)]
    r = run_toy(
        write_recording(tmp_path / "rec.csv", toy_drag(504), chain),
        tmp_path,
        effects=["sensor_lowpass", "pulley_friction", "chain_compliance"],
    )
    assert r["diagnosis"] in ("pulley_friction+sensor_lowpass", "sensor_lowpass+pulley_friction"), (
        r["diagnosis"],
        r["gate"],
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "hidden",
    [{"sensor_lowpass"}, {"sensor_lowpass", "pulley_friction", "drag_ramp", "chain_compliance"}],
)
def test_an_effect_the_setup_does_not_show_is_neither_candidate_nor_runner_up(
    tmp_path, monkeypatch, hidden
):
    """A concealed pulley (the low-pass its usual runner-up): with the low-pass marked as not
    shown, the gate judges the pulley against another runner-up; with nothing shown, nothing
    is rerun and the outcome is unidentified, said in the report."""
    real = gate.shown
    monkeypatch.setattr(gate, "shown", lambda det: real(det) - hidden)
    path = write_recording(
        tmp_path / "rec.csv", toy_drag(501), [(fx.EFFECTS["pulley_friction"], 0.3)]
    )
    r = run_toy(path, tmp_path)
    marks = {x["physics"]: x["shown"] for x in r["ranking"]}
    assert all(marks[p] is False for p in hidden if p in marks) and r["mismatch"] is True
    text = (tmp_path / "report" / "report.md").read_text()
    if "pulley_friction" in hidden:
        assert r["diagnosis"] == "unidentified" and r["gate"]["single"] is None and r["candidates"]
        assert "no effect the setup shows explains the mismatch" in text
        assert "No effect that this setup can show explains it" in text
    else:
        assert r["diagnosis"] == "pulley_friction", r["gate"]
        assert r["gate"]["single"]["margin"]["runner_up"] not in hidden
        assert "Not candidates for the gate" in text and "sensor_lowpass" in text


@pytest.mark.parametrize(
    "content,message",
    [
        ("time_s,force\n0,1\n", "missing column"),
        (
            "time_s,tension_N\n"
            + "".join(f"{i * 1e-3},{'nan' if i == 50 else 1.0}\n" for i in range(200)),
            "non-finite",
        ),
        (
            "time_s,tension_N,intruder_wy_rad_s\n"
            + "".join(f"{i * 1e-3},1.0,{'inf' if i == 60 else 0.0}\n" for i in range(200)),
            "column intruder_wy_rad_s has 1 missing or non-finite value(s), first at row 62",
        ),
        (
            "time_s,tension_N\n" + "".join(f"{(i % 150) * 1e-3},1.0\n" for i in range(200)),
            "does not increase",
        ),
        ("time_s,tension_N\n" + "".join(f"{i * 1e-3},1.0\n" for i in range(300)), "no drag found"),
    ],
)
def test_cli_bad_recording_exits_2_with_a_message(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.run(
            DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")],
            stdout=out,
            stderr=err,
        )
    assert p.returncode == 2
    assert message in (tmp_path / "stderr").read_text()
    assert not list((tmp_path / "c").glob("*/packings"))  # nothing was simulated


@pytest.mark.parametrize(
    "args,message",
    [
        (["--jobs", "0"], "--jobs 0"),
        (["--seeds", "3"], "--seeds 3"),
        (["--set", "phi_gg"], "expected NAME=VALUE"),
        (["--set", "wire_gide=0"], "--set wire_gide: not a variable"),
        (["--set", "K=soft"], "--set K=soft: K is not a number"),
        (["--set", "K=nan"], "--set K=nan: K is not a number: a finite decimal number is expected"),
        (["--set", "seed=10007"], "--set seed: set by the diagnosis"),
        (["--set", "K=1", "--set", "K=2"], "--set K: given twice"),
        (["--effects", "sensor_lowpass,magic"], "unknown effect(s) magic"),
    ],
)
def test_cli_bad_arguments_exit_2_before_any_run(tmp_path, args, message):
    path = write_recording(tmp_path / "r.csv", toy_drag(506))
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.run(
            DIAGNOSE
            + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")]
            + args,
            stdout=out,
            stderr=err,
        )
    assert p.returncode == 2
    assert message in (tmp_path / "stderr").read_text()
    assert not list((tmp_path / "c").glob("*/packings"))


def test_cli_tether_channel_that_never_moves_exits_2_before_any_run(tmp_path):
    """The position channels used (the default) with a tether encoder that reads one value
    throughout: exit 2, the message (to a file, as a batch job sees it) names the channel and
    the way out, and nothing is simulated."""
    path = write_recording(tmp_path / "r.csv", toy_drag(509), positions=True)
    df = pd.read_csv(path)
    df["tether_x_m"] = 0.1
    df.to_csv(path, index=False)
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.run(
            DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")],
            stdout=out,
            stderr=err,
        )
    assert p.returncode == 2
    text = (tmp_path / "stderr").read_text()
    assert "the tether channel never moves" in text and "--no-positions" in text
    assert not list((tmp_path / "c").glob("*/packings"))


def test_cli_out_that_is_a_file_exits_2(tmp_path):
    path = write_recording(tmp_path / "r.csv", toy_drag(507))
    (tmp_path / "o").write_text("")
    p = subprocess.run(
        DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "--out" in p.stderr and "not a folder" in p.stderr


def test_cli_a_set_up_prepared_for_another_exits_2_before_any_run(tmp_path):
    """--prepared DIR holding no prepared set-up for this setup, --set values and model: exit 2,
    the message says what DIR holds and how to prepare it; nothing is simulated. Prepare's own
    bad arguments exit 2 too."""
    path = write_recording(tmp_path / "r.csv", toy_drag(510))
    (tmp_path / "prep").mkdir()
    p = subprocess.run(
        DIAGNOSE
        + [
            str(path),
            "--out",
            str(tmp_path / "o"),
            "--cache",
            str(tmp_path / "c"),
            "--prepared",
            str(tmp_path / "prep"),
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2, p.stderr
    assert "--prepared" in p.stderr and "not prepared for setup calibration" in p.stderr
    assert "no prepared set-up" in p.stderr and "intruder-diagnose prepare" in p.stderr
    assert not list((tmp_path / "c").glob("*/packings"))
    for args, message in (
        (["--packings", "3"], "--packings 3"),
        (["--effects", "magic"], "unknown effect(s) magic"),
        (["--task", "1", "--slurm"], "--task and --slurm"),
        (["--task", "100000"], "--task 100000"),
    ):
        p = subprocess.run(
            DIAGNOSE + ["prepare", "--cache", str(tmp_path / "c")] + args,
            capture_output=True,
            text=True,
        )
        assert p.returncode == 2 and message in p.stderr, (args, p.stderr)
    assert not list((tmp_path / "c").glob("*/packings"))


@pytest.mark.slow
def test_sigterm_ends_the_diagnosis_and_its_liggghts_child(tmp_path):
    """SIGTERM while the baseline is being simulated: exit 130, no LIGGGHTS process of this
    cache left, and the interrupted run is not taken as finished by the next diagnosis."""
    import signal
    import time
    from intruder.diagnosis.simulator import Simulator

    cache = tmp_path / "cache"
    path = write_recording(tmp_path / "r.csv", toy_drag(508))
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.Popen(
            DIAGNOSE
            + [
                str(path),
                "--out",
                str(tmp_path / "o"),
                "--cache",
                str(cache),
                "--set",
                "box_x=0.6",
                "--set",
                "x_stop_m=0.5",
            ],
            stdout=out,
            stderr=err,
        )

        def children():
            q = subprocess.run(
                ["pgrep", "-f", f"liggghts-intruder .*{cache}"], capture_output=True, text=True
            )
            return [int(x) for x in q.stdout.split()]

        deadline = time.monotonic() + 120
        while not children() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert children(), "no LIGGGHTS run started"
        time.sleep(1.0)
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=60) == 130
    time.sleep(1.0)
    assert children() == [], "a LIGGGHTS child outlived the diagnosis"
    assert "interrupted" in (tmp_path / "stderr").read_text()
    sim = Simulator(cache, "calibration", {"box_x": "0.6", "x_stop_m": "0.5"}, log=lambda *a: None)
    folder = sim.packing_folder(0)
    assert folder.exists() and not sim._done(folder)


def test_the_expected_tension_without_a_cached_drag_is_the_set_ups_overburden_from_its_decks():
    """Before any drag is cached, the scale a recording's tension must be near is 40 times the
    overburden phi_fill rho g cover on the intruder's cross-section, all from the set-up's decks
    and its --set values (no constants of its own)."""
    import math
    from types import SimpleNamespace

    from intruder.decks import deck_defaults
    from intruder.diagnosis.diagnose import GRAVITY, expected_peak

    for setup in ("calibration", "parametric"):
        d = deck_defaults(setup)
        sigma = float(d["phi_fill"]) * float(d["rho"]) * GRAVITY * float(d["cover"])
        area = math.pi * (float(d["delta"]) * float(d["d_intr_ratio"])) ** 2 / 4
        sim = SimpleNamespace(setup=setup, settings={}, finished_drag=lambda p, v: None)
        assert expected_peak(sim) == pytest.approx(40.0 * sigma * area)
        deeper = SimpleNamespace(
            setup=setup,
            settings={"cover": str(2 * float(d["cover"]))},
            finished_drag=lambda p, v: None,
        )
        assert expected_peak(deeper) == pytest.approx(2 * expected_peak(sim))
    assert (
        20.0
        < expected_peak(
            SimpleNamespace(setup="calibration", settings={}, finished_drag=lambda p, v: None)
        )
        < 60.0
    )


def test_the_method_hash_follows_the_code_not_its_wording(tmp_path):
    """intruder.diagnosis.method_hash: a docstring or a comment reworded keeps it, a changed
    constant gives another; the package's own hash is what a diagnosis records."""
    src = Path(gate.__file__).parent
    for f in src.glob("*.py"):
        (tmp_path / f.name).write_text(f.read_text())
    assert method_hash(tmp_path) == method_hash() == method_hash(src)
    gate_py = tmp_path / "gate.py"
    text = gate_py.read_text()
    reworded = text.replace('"""The claim gate', '"""The gate that names an effect', 1).replace(
        "# nominal one-sided level", "# the one-sided level, nominal,", 1
    )
    assert reworded != text
    (tmp_path / "gate.py").write_text(reworded)
    method_hash.cache_clear()
    assert method_hash(tmp_path) == method_hash(src)
    changed = reworded.replace("MARGIN = 0.5", "MARGIN = 0.6", 1)
    assert changed != reworded
    gate_py.write_text(changed)
    method_hash.cache_clear()
    assert method_hash(tmp_path) != method_hash(src)
