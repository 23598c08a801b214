"""intruder.diagnosis.simulator: the cache's keys follow the model, and a prepared effect is settled
with its own variables."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import effects as fx


def test_the_packings_key_ignores_the_drag_deck_and_nothing_else(tmp_path):
    """A change of drag.in gives the drags a new key and keeps the packings'; a change of any
    other deck (settle.in, material.in) or a new deck gives both new keys. settle.in, and every
    deck it includes, never reads drag.in (so it can stay out of the packings' key)."""
    import re
    import shutil
    from intruder.paths import find_inputs
    from intruder.diagnosis.simulator import DRAG_ONLY_DECKS, model_hash

    src = find_inputs()
    inputs = tmp_path / "inputs"
    shutil.copytree(src, inputs)
    driver = tmp_path / "driver"
    driver.write_text("binary")
    keys = lambda: (model_hash(inputs, driver), model_hash(inputs, driver, "settle"))
    drag0, settle0 = keys()
    (inputs / "drag.in").write_text((inputs / "drag.in").read_text() + "# a new column\n")
    drag1, settle1 = keys()
    assert drag1 != drag0 and settle1 == settle0
    for name in ("settle.in", "material.in", "new.in"):
        f = inputs / name
        f.write_text((f.read_text() if f.exists() else "") + "# changed\n")
        drag2, settle2 = keys()
        assert drag2 != drag1 and settle2 != settle1, name
        drag1, settle1 = drag2, settle2
    with pytest.raises(ValueError, match="stage"):
        model_hash(inputs, driver, "pour")
    # what settle.in reads: itself and its includes (${setup} stands for either setup)
    seen, todo = set(), ["settle.in"]
    while todo:
        name = todo.pop()
        seen.add(name)
        text = (src / name).read_text()
        for inc in re.findall(r"^\s*include\s+\$\{inputs\}/(\S+)", text, re.M):
            for setup in ("calibration", "parametric"):
                n = inc.replace("${setup}", setup)
                if n not in seen:
                    todo.append(n)
    assert len(seen) >= 5
    for name in seen:  # no command names it (comments may)
        code = [ln.split("#", 1)[0] for ln in (src / name).read_text().splitlines()]
        assert not any(d in ln for ln in code for d in DRAG_ONLY_DECKS), name


def test_a_prepared_effect_is_settled_with_its_variables_and_others_read_the_baseline_packing(
    tmp_path, monkeypatch
):
    """A drag whose variables name some as prepared (the epsd2 rolling law: LIGGGHTS refuses
    to restart a packing written with another contact-history layout) reads a packing settled
    with those variables, in a folder of its own, and the drag-only ones (a ramp) stay out of
    the settle; every other drag reads the baseline's."""
    import json
    from intruder.diagnosis import simulator as simmod
    from intruder.diagnosis.simulator import Simulator

    calls = []

    def fake_run_stage(stage, folder, variables):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        calls.append((stage, folder, dict(variables)))
        if stage == "settle":
            (folder / "packing.restart").write_text("packing")
        else:
            t = np.linspace(0, 1, 11)
            pd.DataFrame({"time_s": t, "tension_N": t, "tether_x_m": t, "intruder_x_m": t}).to_csv(
                folder / "series.csv", index=False
            )
        meta = {"status": "ok", "stage": stage}
        (folder / "meta.json").write_text(json.dumps(meta))
        return meta

    monkeypatch.setattr(simmod, "run_stage", fake_run_stage)
    sim = Simulator(tmp_path, "calibration", {}, log=lambda *a: None, model="m")
    e = fx.EFFECTS["rolling_resistance_epsd2"]
    sim.drags(
        [
            (3, {**e.variables(0.2, {}), "ramp": 0.1}),
            (3, fx.EFFECTS["rolling_resistance"].variables(0.2, {})),
        ]
    )
    settles = {str(f.relative_to(sim.settle_root)): v for s, f, v in calls if s == "settle"}
    drags = {str(f.relative_to(sim.root)): v for s, f, v in calls if s == "drag"}
    assert set(settles) == {"packings/p003", "packings/mu_roll=0.2_roll_model=epsd2/p003"}
    assert settles["packings/mu_roll=0.2_roll_model=epsd2/p003"]["roll_model"] == "epsd2"
    assert "mu_roll" not in settles["packings/p003"]
    assert "ramp" not in settles["packings/mu_roll=0.2_roll_model=epsd2/p003"]
    epsd2 = drags["drags/mu_roll=0.2_prepare=mu_roll,roll_model_ramp=0.1_roll_model=epsd2/p003"]
    assert epsd2["ramp"] == 0.1
    assert (
        epsd2["packing"]
        == sim.settle_root / "packings/mu_roll=0.2_roll_model=epsd2/p003/packing.restart"
    )
    assert "prepare" not in epsd2  # not a deck variable
    assert (
        drags["drags/mu_roll=0.2/p003"]["packing"]
        == sim.settle_root / "packings/p003/packing.restart"
    )
    assert sim.cached(3, fx.EFFECTS["rolling_resistance"].variables(0.2, {}))  # finished: status ok
    assert not sim.cached(4, fx.EFFECTS["rolling_resistance"].variables(0.2, {}))
