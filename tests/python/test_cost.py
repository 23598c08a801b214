"""intruder.study.cost: per-packing core-hours from archived CPU times, against the model."""
import gzip
import json

import pytest

from intruder.study import cost


def record(folder, key, cpu, wall):
    path = folder / (key + ".json.gz")
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "stage": "settle" if key.startswith("packings/") else "drag",
        "status": "ok",
        "cpu_time_s": cpu,
        "wall_time_s": wall,
        "ranks": 1,
    }
    with gzip.open(path, "wt") as f:
        json.dump({"format": 2, "key": key, "meta": meta, "extra": {}}, f)


def test_per_packing_cost_and_the_programme_against_the_model(tmp_path):
    # packing 0 complete: a settle of 360 CPU-s and 2 drags of 1800 CPU-s each (4 h wall in
    # all: a quarter of a core); packing 1: its settle only
    record(tmp_path, "packings/p00", 360.0, 720.0)
    record(tmp_path, "k100_v1/p00", 1800.0, 7200.0)
    record(tmp_path, "k100_v2/p00", 1800.0, 6480.0)
    record(tmp_path, "packings/p01", 400.0, 800.0)
    df = cost.per_packing(tmp_path).set_index("packing")
    assert df.loc["p00", "core_h"] == pytest.approx((360 + 3600) / 3600)
    assert df.loc["p00", "drags"] == 2
    assert df.loc["p01", "drags"] == 0 and df.loc["p01", "core_h"] == pytest.approx(400 / 3600)
    text = cost.report(tmp_path, drags_per_packing=2)
    per = 3960 / 3600
    assert f"per packing {per:.3f} core-h" in text
    assert f"ratio {per / (cost.MODEL_PROGRAMME_CORE_H / cost.MODEL_PACKINGS):.2f}" in text
    assert "4.00 h at 28% of a core" in text  # 1.1 core-h over 4.0 h of wall time
