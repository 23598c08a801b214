"""intruder.diagnosis.report: the report renders a finished diagnosis and says what a `none` does not
rule out."""
import json

import pytest

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import effects as fx
from intruder.diagnosis import recording as rec
from intruder.diagnosis import report

from diagnosis_toy import ToySimulator, detect_points, toy_drag, write_recording


def test_the_report_names_what_a_none_does_not_rule_out_and_only_that():
    det = detect_points(
        {
            "wall_friction": [(0.05, 0.1, 3, 0), (0.8, 0.0, 3, 1)],
            "rolling_resistance": [(0.05, 0.9, 3, 0), (0.2, 4.6, 3, 3)],
            "rolling_resistance_epsd2": [(0.05, 0.0, 3, 0), (0.2, 7.0, 3, 2)],
            "sensor_lowpass": [(500.0, 0.3, 8, 3), (300.0, 0.5, 8, 4)],
            "sensor_lowpass_2nd": [(500.0, 0.3, 8, 0)],
        }
    )
    # a physics is shown when any of its variants' drags are called at half of them or more
    assert report.unseen(det) == ["wall_friction (0.05-0.8)"]
    words = report.plain_words({"mismatch": False, "detectability": det})
    assert "does not rule out" in words and "wall_friction (0.05-0.8)" in words
    assert "rolling" not in words and "lowpass" not in words
    assert "rule out" not in report.plain_words(
        {
            "mismatch": False,
            "detectability": detect_points({"rolling_resistance": [(0.2, 4.6, 3, 3)]}),
        }
    )
    rows = dict(report.detect_rows(det))
    assert rows["rolling_resistance"] == "0.05: t 0.9, 0 %, 0/3; **0.2: t 4.6, 43 %, 3/3**"
    # ordered by value; 4 of 8 called is half: shown (bold), 3 of 8 is not
    assert rows["sensor_lowpass"] == "**300: t 0.5, 0 %, 4/8**; 500: t 0.3, 0 %, 3/8"


@pytest.mark.slow
def test_the_report_renders_a_finished_diagnosis_alone(tmp_path):
    """A diagnosis read back from its diagnosis.json, with its figures' data and nothing else (no
    simulator, no stage), renders the same report; and a diagnosis given a recording already
    read does not read its file again (here deleted)."""
    path = write_recording(
        tmp_path / "rec.csv", toy_drag(501), [(fx.EFFECTS["pulley_friction"], 0.3)]
    )
    recording = rec.load(path)
    path.unlink()
    summary = dg.diagnose(
        recording,
        tmp_path / "a",
        sim=ToySimulator(),
        seeds=12,
        max_seeds=12,
        effect_names=["pulley_friction", "sensor_lowpass"],
        log=lambda *a: None,
    )
    assert summary["diagnosis"] == "pulley_friction"
    d = dg.run(
        recording,
        ToySimulator(),
        12,
        12,
        ["pulley_friction", "sensor_lowpass"],
        log=lambda *a: None,
    )
    again = dg.Diagnosis(json.loads((tmp_path / "a" / "diagnosis.json").read_text()), d.figures)
    report.write(again, tmp_path / "b")
    assert (tmp_path / "a" / "report.md").read_text() == (tmp_path / "b" / "report.md").read_text()
    assert {p.name for p in (tmp_path / "b").glob("*.png")} == {
        "recording_vs_baseline.png",
        "ranking.png",
        "recording_vs_fitted.png",
    }
    # the fitted figure shows the model with the named effect on the gate's held-out packings
    assert (
        len(d.figures.fitted) == len(summary["ensemble"]["heldout"])
        and "pulley_friction" in d.figures.fitted_label
    )


def test_the_report_says_which_features_place_the_recording_between_the_two():
    """The gate's pointers (gate.pointers) as the report's line: each feature with its term of
    the position, the recording's value and the two candidates' held-out means."""
    single = {
        "effect": "chain_compliance",
        "margin": {
            "runner_up": "sensor_lowpass",
            "pointers": [
                {
                    "feature": "stick_stiffness",
                    "term": 0.318,
                    "recording": 2364.0,
                    "candidate": 2603.0,
                    "runner_up": 3338.0,
                },
                {
                    "feature": "wait_median",
                    "term": -0.243,
                    "recording": 0.017,
                    "candidate": 0.02194,
                    "runner_up": 0.01694,
                },
            ],
        },
    }
    assert report.pointer_words(single) == (
        "- what places the recording between chain_compliance (+) and sensor_lowpass (-), each "
        "feature's term of the position (recording; candidate's, runner-up's held-out mean): "
        "stick_stiffness +0.32 (2364; 2603, 3338); wait_median -0.24 (0.017; 0.02194, 0.01694)."
    )


def test_the_report_gives_the_margin_over_each_close_competitor():
    """A candidate judged against two close competitors: the report gives each margin, as the
    gate record holds them (position, distance ratio, paired t against its bar)."""
    rival = {"position": 1.31, "ratio": 2.4, "t": 4.02, "critical": 3.04}
    single = {
        "effect": "intruder_density",
        "margin": {
            "rivals": [
                {**rival, "runner_up": "intruder_diameter"},
                {**rival, "runner_up": "sensor_lowpass", "position": 0.42, "t": 1.5},
            ]
        },
    }
    assert report.rival_words(single) == (
        "- the margin over each close competitor (the runner-up above is the binding one): "
        "intruder_diameter: position 1.31 (needs >= 0.5), distance ratio 2.40, paired t 4.02 "
        "(needs > 3.04); sensor_lowpass: position 0.42 (needs >= 0.5), distance ratio 2.40, "
        "paired t 1.50 (needs > 3.04)."
    )
