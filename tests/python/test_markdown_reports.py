"""The Markdown tables of the diagnosis report, the reconciliation study and the proofs go
through the one table writer (intruder.tables.markdown): each is a pipe table whose cells
hold the numbers the inputs fix (counts, cosines of known vectors, distances travelled)."""
import importlib.util
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from intruder.diagnosis import method_hash, report
from intruder.study import hypotheses

REPO = Path(__file__).resolve().parents[2]


def script(path):
    spec = importlib.util.spec_from_file_location(Path(path).stem, REPO / path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def tables(text):
    """{first header cell: [header, row, ...]} of every pipe table in `text`, cells stripped; a
    later table with the same first header cell is under (first cell, second cell). The
    separator line is checked and left out."""
    out, cur = {}, []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            cur.append(line)
            continue
        if cur:
            assert set(cur[1]) <= set("|:- ") and cur[1].count("|") == cur[0].count("|"), cur[:2]
            rows = [
                [c.strip() for c in re.split(r"(?<!\\)\|", r.strip()[1:-1])]
                for r in cur[:1] + cur[2:]
            ]
            assert all(len(r) == len(rows[0]) for r in rows), rows
            out[rows[0][0] if rows[0][0] not in out else tuple(rows[0][:2])] = rows
            cur = []
    return out


def result(features, ranking=()):
    """A diagnosis result as Diagnosis.run returns it, no mismatch found."""
    return {
        "recording": "rec.csv",
        "setup": "calibration",
        "settings": {},
        "model_hash": "abc",
        "ensemble": {"n": 12, "heldout": [9, 10, 11]},
        "start_s": 0.12,
        "zero_N": 1.3,
        "noise_N": 0.3,
        "rate_hz": 1000.0,
        "compared_duration_s": 0.8,
        "positions_used": False,
        "mismatch": False,
        "test": {
            "verdict": "no mismatch",
            "p": 0.26,
            "tests": {
                "feature": {
                    "feature": "p90_w3",
                    "z": 2.344,
                    "loo_max": 2.9,
                    "inflation": 1.0,
                    "p_bonferroni": 0.5,
                },
                "sumsq": {"statistic": 40.04, "loo_max": 61.0, "p": 0.26},
            },
        },
        "located": {"features": features},
        "ranking": list(ranking),
    }


def test_the_diagnosis_report_tables():
    feats = [
        {
            "feature": "mean",
            "recording": 31.234,
            "ensemble_mean": 30.0,
            "ensemble_sd": 0.5,
            "z": 2.468,
            "off": True,
        },
        {
            "feature": "p90",
            "recording": 70.0,
            "ensemble_mean": 71.0,
            "ensemble_sd": 2.0,
            "z": -0.5,
            "off": False,
        },
    ]
    t = tables(report.markdown(result(feats)))
    assert t["test"][1:] == [
        ["feature", "p90_w3", "z = +2.34", "2.90", "1.00", "0.5"],
        ["z.z", "all features", "40.0", "61.0", "-", "0.26"],
    ]
    assert t["feature"] == [
        ["feature", "recording", "baseline mean", "sd", "z", "off"],
        ["mean", "31.23", "30", "0.5", "+2.5", "**yes**"],
        ["p90", "70", "71", "2", "-0.5", ""],
    ]
    # no feature located: the table is its header
    assert tables(report.markdown(result([])))["feature"] == [
        ["feature", "recording", "baseline mean", "sd", "z", "off"]
    ]


def test_a_variants_law_is_printed_as_a_word_in_the_ranking():
    # a deck variant's shape parameter is a word (the rolling law), the fitted one a number
    ranking = [
        {
            "effect": "rolling_resistance_epsd2",
            "explained": 0.81,
            "evidence": {"chi2_fitted": 12.34},
            "parameters": {
                "mu_roll": {"value": 0.2134, "unit": "-"},
                "law": {"value": "epsd2", "unit": ""},
            },
        }
    ]
    # (shown by the setup: '-' for a diagnosis from before the detectability, else yes or no)
    assert report.ranking_rows(ranking) == [
        ["rolling_resistance_epsd2", "mu_roll = 0.213; law = epsd2", "0.81", "12.3", "-"]
    ]
    assert report.ranking_rows([{**ranking[0], "shown": False}])[0][-1] == "**no**"
    # a fitted value's sd, with its two parts when both are known
    ranking[0]["parameters"]["mu_roll"].update(
        {"sd": 0.0326, "sd_chi2": 0.0255, "sd_packing": 0.0251, "sd_fingerprint": 0.0208}
    )
    assert report.ranking_rows(ranking)[0][1] == (
        "mu_roll = 0.213 ± 0.033 (packing 0.025, fingerprint 0.021); law = epsd2"
    )
    # a measurement part of 0 (a step start) is not printed; one that is not 0 is
    ranking[0]["parameters"]["mu_roll"]["sd_measurement"] = 0.0
    assert report.ranking_rows(ranking)[0][1] == (
        "mu_roll = 0.213 ± 0.033 (packing 0.025, fingerprint 0.021); law = epsd2"
    )
    ranking[0]["parameters"]["mu_roll"]["sd_measurement"] = 0.0058
    assert report.ranking_rows(ranking)[0][1] == (
        "mu_roll = 0.213 ± 0.033 (packing 0.025, fingerprint 0.021, "
        "measurement 0.0058); law = epsd2"
    )


def test_partial_reads_the_travel_in_the_averaging_window(tmp_path):
    # a running drag: the intruder from 0.1 m to 0.2 m; the window starts 2 delta = 0.02 m on,
    # so 0.08 m of travel in it; T = 5 N throughout, 9 N once
    folder = tmp_path / "d25" / "k1000_v0.25" / "p00"
    folder.mkdir(parents=True)
    t = np.linspace(0, 0.4, 401)
    x = 0.1 + 0.25 * t
    f = np.full_like(t, 5.0)
    f[7] = 9.0
    pd.DataFrame(
        {"time_s": t, "tether_x_m": 0.05 + 0.25 * t, "intruder_x_m": x, "tension_N": f}
    ).to_csv(folder / "series.csv", index=False)
    (folder / "meta.json").write_text(
        json.dumps({"status": "running", "variables": {"delta": 0.01}})
    )
    t = tables(hypotheses.partial(tmp_path))["drag (running)"]
    assert t[1] == ["d25/k1000_v0.25/p00", "0.400", "0.150", "0.200", "0.080", "5", "9"]


def test_prove_scores_into_tables(tmp_path):
    prove = script("benchmarks/rig/prove.py")
    rec, out = tmp_path / "rec", tmp_path / "out"
    nuis = {
        "weighting": "volume",
        "dwell_s": 0.5,
        "rho": 2500.0,
        "dt_over_rayleigh": 0.1,
        "lead_in_s": 0.1,
        "zero_N": 1.0,
    }
    seeds = {"fill1": 10007, "fill2": 10009, "sizes": 10037}
    truth = {
        "rig_00": ("none", None, "null", "none", None),
        "rig_01": ("drag_ramp", 0.2, "plain", "drag_ramp", 0.25),
        "rig_02": ("pulley_friction", 0.3, "plain", "unidentified", None),
    }
    manifest = {
        "profile": "test",
        "box_x": 1.0,
        "x_stop": 0.9,
        "pulley_wrap_rad": math.pi / 2,
        "recordings": {},
    }
    for name, (effect, value, strength, got, fitted) in truth.items():
        manifest["recordings"][name] = {
            "effect": effect,
            "value": value,
            "strength": strength,
            "nuisance": nuis,
            "seeds": seeds,
        }
        d = out / "diag" / "rec" / name
        d.mkdir(parents=True)
        (d / "diagnosis.json").write_text(
            json.dumps(
                {
                    "diagnosis": got,
                    "fitted": {"ramp_time": {"value": fitted, "sd": 0.05, "interval": [0.21, 0.3]}}
                    if fitted
                    else {},
                    "fit_before": {"chi2": 100.0} if fitted else None,
                    "fit_after": {"chi2": 40.0} if fitted else None,
                }
            )
        )
        (d / "wall_s.txt").write_text("12.5\n")
    (rec / "truth").mkdir(parents=True)
    (rec / "truth" / "manifest.json").write_text(json.dumps(manifest))
    t = tables(prove.score([rec], out, "tension")[0])
    assert t["concealed \\ diagnosed"] == [
        ["concealed \\ diagnosed", "drag_ramp", "none", "unidentified"],
        ["none", "0", "1", "0"],
        ["drag_ramp", "1", "0", "0"],
        ["pulley_friction", "0", "0", "1"],
    ]
    assert t["target"][1] == [
        "plain magnitudes: right effect named in >= 3 of 4 (of those the set-up shows)",
        "1 of 2 (50 %) (1 of 2 (50 %) of all plain)",
        "**not met**",
    ]
    ramp = next(r for r in t["recording"][1:] if r[0] == "rec/rig_01")
    # the fitted value with its reported sd and 90 % interval, which misses the truth 0.2
    # (the diagnosis holds no detectability: what the model shows is left blank)
    assert ramp == [
        "rec/rig_01",
        "drag_ramp",
        "plain",
        "0.2",
        "drag_ramp",
        "right",
        "0.25 ± 0.05",
        "0.21-0.3",
        "**no**",
        "+25 %",
        "100 -> 40",
        "",
        "12.5",
    ]
    assert t["target"][5] == [
        "90 % intervals hold the truth in about 90 % (at least 80 %)",
        "0 of 1 (0 %)",
        "**not met**",
    ]
    assert t["recording"][0][:3] == ["recording", "concealed", "strength"]
    assert t[("recording", "weighting")][1] == [
        "rec/rig_00",
        "volume",
        "0.50",
        "2500",
        "0.100",
        "0.100",
        "+1.00",
        "10007, 10009, 10037",
    ]


def test_identifiability_tables_of_known_directions():
    ident = script("benchmarks/identifiability.py")
    pos, rot = np.array([False, False, True, False]), np.array([False, False, False, True])
    groups = {
        "tension features only": ~pos & ~rot,
        "with positions": ~rot,
        "with positions and spin": ~pos | pos,
    }
    # a and b parallel in the tension features, c opposite to a there; b has a position part,
    # c a spin part
    shifts = {
        "a": (0.5, np.array([3.0, 4.0, 0.0, 0.0])),
        "b": (2.0, np.array([6.0, 8.0, 10.0, 0.0])),
        "c": (1e5, np.array([-3.0, -4.0, np.nan, 5.0])),
    }
    t = tables(ident.report("calibration", {}, [0, 1, 2, 3], shifts, groups))
    assert t["effect"][0] == ["effect", "magnitude", *groups]
    assert t["effect"][1:] == [
        ["a", "0.5", "5.0", "5.0", "5.0"],
        ["b", "2", "10.0", "14.1", "14.1"],
        ["c", "100000", "5.0", "5.0", "7.1"],
    ]
    assert t[""][0] == ["", "a", "b", "c"]
    assert t[""][1:] == [
        ["a", "+1.00", "+1.00", "-1.00"],
        ["b", "+1.00", "+1.00", "-1.00"],
        ["c", "-1.00", "-1.00", "+1.00"],
    ]
    # with positions, cos(a, b) = 50 / (5 * sqrt(200)) = 0.71; with the spin, cos(b, c) =
    # -50 / (sqrt(200) * sqrt(50)) = -0.50 and cos(a, c) = -25 / (5 * sqrt(50)) = -0.71
    assert t["pair"][1:] == [
        ["a / b", "+1.00", "+0.71", "+0.71"],
        ["b / c", "-1.00", "-0.71", "-0.50"],
        ["a / c", "-1.00", "-1.00", "-0.71"],
    ]
    # with the paired rows behind each mean (two rows m +- d: the mean's variance d^2 per
    # feature): the length beyond the noise, sqrt(25 - 2 * 4.5) = 4 for a, 0 (not negative)
    # when the noise (4) exceeds the shift (1)
    d = math.sqrt(4.5)
    noisy = {
        "a": (
            0.5,
            np.array([3.0, 4.0, 0.0, 0.0]),
            np.array([[3 + d, 4 + d, 0, 0], [3 - d, 4 - d, 0, 0]]),
        ),
        "b": (2.0, np.array([1.0, 0.0, 0.0, 0.0]), np.array([[3.0, 0, 0, 0], [-1.0, 0, 0, 0]])),
    }
    t = tables(ident.report("calibration", {}, [0, 1, 2, 3], noisy, groups))
    assert t["effect"][1:] == [
        ["a", "0.5", "5.0 (4.0)", "5.0 (4.0)", "5.0 (4.0)"],
        ["b", "2", "1.0 (0.0)", "1.0 (0.0)", "1.0 (0.0)"],
    ]


def test_bench_diagnose_tables_count_the_confusions():
    """The own generator's cases scored as the rig's (benchmarks/scoring.py): the fitted value
    scored only where the variant fitted is the one concealed; a pair named as its two is right."""
    bench = script("benchmarks/bench_diagnose.py")
    det = {"effects": {"drag_ramp": [{"value": 0.15, "calls": 3, "packings": 3}]}}
    res = {"fit_before": {"chi2": 500.0}, "fit_after": {"chi2": 50.0}, "detectability": det}
    ramp = bench.case([("drag_ramp", 0.2)], "plain")
    lp = bench.case([("sensor_lowpass", 10.0)], "plain")
    pair = bench.case([("chain_compliance", 1.2), ("sensor_lowpass", 25.0)], "")
    fitted = {"ramp_time": {"value": 0.16, "sd": 0.02, "interval": [0.13, 0.19]}}
    rows = [
        (
            "null_0",
            bench.score_row(
                bench.case([], ""),
                {**res, "diagnosis": "none", "fitted": {}, "fit_before": None, "fit_after": None},
            ),
        ),
        (
            ramp["name"],
            bench.score_row(
                ramp, {**res, "diagnosis": "drag_ramp", "variant": "drag_ramp", "fitted": fitted}
            ),
        ),
        (
            lp["name"],
            bench.score_row(
                lp,
                {
                    **res,
                    "diagnosis": "sensor_lowpass",
                    "variant": "sensor_lowpass_2nd",
                    "fitted": {"cutoff_hz": {"value": 7.0}},
                },
            ),
        ),
        (
            pair["name"],
            bench.score_row(
                pair, {**res, "diagnosis": "sensor_lowpass+chain_compliance", "fitted": {}}
            ),
        ),
    ]
    for _, r in rows:
        r["wall_s"] = 12.6
    text, counts = bench.table(rows, "t", "bench_diagnose.py ...", "cost")
    t = tables(text)
    assert t["concealed \\ diagnosed"] == [
        [
            "concealed \\ diagnosed",
            "drag_ramp",
            "none",
            "sensor_lowpass",
            "sensor_lowpass+chain_compliance",
        ],
        ["chain_compliance+sensor_lowpass", "0", "0", "0", "1"],
        ["drag_ramp", "1", "0", "0", "0"],
        ["none", "0", "1", "0", "0"],
        ["sensor_lowpass", "0", "0", "1", "0"],
    ]
    # the ramp: fitted 20 % low, its interval misses the truth 0.2; the low-pass's 2nd-order
    # variant is not the 1st-order one concealed: named right, its value not scored
    assert t["recording"][2] == [
        "drag_ramp_0.2",
        "drag_ramp",
        "plain",
        "drag_ramp",
        "right",
        "0.16 ± 0.02",
        "0.13-0.19",
        "**no**",
        "-20%",
        "500 -> 50",
        "13",
    ]
    assert t["recording"][3][4:] == ["right", "7", "", "", "", "500 -> 50", "13"]
    assert t["recording"][4][4] == "right" and counts["hard"] == 1 and counts["hard_wrong"] == 0
    assert counts["scored"] == 1 and counts["in_interval"] == 0 and counts["plain_shown_right"] == 2
    # the method of diagnoses that recorded none (the proof's summary counts it with the targets)
    assert counts["methods"] == ["not recorded"]


def test_the_proofs_table_reads_a_proof_folder_and_committed_counts_alike(tmp_path):
    """benchmarks/diagnosis_results.py: one row per proof, from its OUT folder's summary.json or
    from the counts committed beside its table (<generator>-<channels>.json); each cell is the
    pair of counts the summary holds, and the command that regenerates the table names both."""
    dr = script("benchmarks/diagnosis_results.py")
    counts = {
        "plain_shown_right": 4,
        "plain_shown": 6,
        "plain_right": 4,
        "plain": 9,
        "hard_wrong": 1,
        "hard": 11,
        "wrong": 1,
        "diagnosed": 42,
        "nulls_clean": 21,
        "nulls": 22,
        "within_25": 5,
        "scored": 6,
        "in_interval": 6,
        "intervals": 6,
        "intruder_wrong": 0,
        "intruder": 6,
    }
    folder = tmp_path / "proof-tension"
    folder.mkdir()
    one = {"generator": "rig", "channels": "tension", "profile": "full", "recordings": 42}
    (folder / "summary.json").write_text(json.dumps({**one, **counts}))
    committed = tmp_path / "results" / "own-spin.json"
    committed.parent.mkdir()
    two = {"generator": "own", "channels": "spin", "profile": "full", "recordings": 30}
    committed.write_text(
        json.dumps(
            {
                **two,
                **counts,
                "plain_shown_right": 5,
                "nulls_clean": 9,
                "nulls": 10,
                "methods": [method_hash()],
            }
        )
    )
    out = tmp_path / "results" / "README.md"
    assert dr.main(["--proof", str(folder), "--proof", str(committed), "--out", str(out)]) == 0
    text = out.read_text()
    t = tables(text)["generator"]
    assert t[1][:4] == ["[rig](rig-tension.md)", "full, 42", "tension", "4/6"]
    assert t[1][4:11] == ["4/9", "1/11", "1/42", "21/22", "5/6", "6/6", "0/6"]
    assert t[2][:4] == ["[own](own-spin.md)", "full, 30", "spin", "5/6"] and t[2][7] == "9/10"
    # the method: a proof without it is marked earlier, one by the present code is not
    assert t[1][11] == "not recorded (**earlier**)"
    assert t[2][11] == f"`{method_hash()}`"
    assert f"the present code's is `{method_hash()}`" in text
    assert f"--proof {folder} --proof {committed} --out {out}" in text


def test_a_proof_counts_the_methods_its_diagnoses_were_made_by():
    """benchmarks/scoring.py methods: the distinct method hashes of a proof's diagnosed rows,
    "not recorded" for a diagnosis without one, a recording not run or failed left out; two
    methods in one proof (a resumed proof across a change of method) are both named."""
    scoring = script("benchmarks/scoring.py")
    rows = [
        {"got": "none", "method": "aaa"},
        {"got": "drag_ramp", "method": "aaa"},
        {"got": "not run", "method": None},
        {"got": "failed", "method": None},
    ]
    assert scoring.methods(rows) == ["aaa"]
    assert scoring.methods(rows + [{"got": "unidentified", "method": None}]) == [
        "aaa",
        "not recorded",
    ]
    assert scoring.methods(rows + [{"got": "none", "method": "bbb"}]) == ["aaa", "bbb"]
