"""intruder.paper.figure5: the share of the strong chains' grains ahead of the intruder, on
hand-written dumps whose answer is known."""
from pathlib import Path

import numpy as np
import pytest

from intruder.paper import figure5


def write_frames(folder: Path, frames):
    """frames: [(step, {id: x}, [(chain, id_from, id_to, force)])] in a periodic 0.2 m box."""
    atoms, chains = [], []
    for step, xs, contacts in frames:
        atoms += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(len(xs)),
                  "ITEM: BOX BOUNDS pp pp ff", "0 0.2", "0 0.2", "0 0.6", "ITEM: ATOMS id x y z radius"]
        atoms += [f"{i} {x} 0.1 0.1 0.005" for i, x in xs.items()]
        chains += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ENTRIES", str(len(contacts)),
                   "ITEM: BOX BOUNDS pp pp ff", "0 0.2", "0 0.2", "0 0.6",
                   "ITEM: ENTRIES c_ch[1] c_ch[2] c_ch[3] c_ch[4] c_ch[5]"]
        chains += [f"{c} {a} {b} {f} {f}" for c, a, b, f in contacts]
    (folder / "atoms.dump").write_text("\n".join(atoms) + "\n")
    (folder / "chains.dump").write_text("\n".join(chains) + "\n")


def test_front_share_at_rest_and_moving(tmp_path):
    # at rest: grains 2, 3 ahead of the intruder (x = 0.05), 4, 5 behind: half in front.
    # moving (the intruder at 0.07, then 0.19: more than one diameter on): 3 of 4 ahead; then,
    # across the periodic boundary (L = 0.2 m), 0.195, 0.005 and 0.01 are ahead of 0.19
    # (by 0.005, 0.015, 0.02) and 0.18 behind: 3 of 4 again
    write_frames(tmp_path, [
        (0, {1: 0.05, 2: 0.06, 3: 0.07, 4: 0.04, 5: 0.03}, [(0, 1, 2, 10.0), (0, 2, 3, 8.0), (1, 1, 4, 5.0), (1, 4, 5, 4.0)]),
        (100, {1: 0.07, 2: 0.08, 3: 0.09, 4: 0.10, 5: 0.06}, [(0, 1, 2, 30.0), (0, 2, 3, 20.0), (0, 3, 4, 9.0), (1, 1, 5, 3.0)]),
        (200, {1: 0.19, 2: 0.195, 3: 0.005, 4: 0.01, 5: 0.18}, [(0, 1, 2, 50.0), (0, 2, 3, 40.0), (0, 3, 4, 30.0), (1, 1, 5, 1.0)]),
    ])
    t = figure5.frame_table(tmp_path / "atoms.dump", tmp_path / "chains.dump")
    assert t["front_share"].tolist() == pytest.approx([0.5, 0.75, 0.75])
    assert t["chains"].tolist() == [2, 2, 2]
    m = figure5.measures(t, delta=0.01, x_stop=0.5)
    assert m["front_share_rest"] == pytest.approx(0.5)
    assert m["front_share_moving"] == pytest.approx(0.75)
    assert m["max_chain_force_N"] == pytest.approx(50.0)
    assert m["moving_frames"] == 2
    # the rest frames of drag.in (atoms_rest.dump, chains_rest.dump) take the rest measure
    rest = tmp_path / "rest"
    rest.mkdir()
    write_frames(rest, [(0, {1: 0.05, 2: 0.06, 3: 0.07, 4: 0.08}, [(0, 1, 2, 60.0), (0, 2, 3, 5.0), (0, 3, 4, 5.0)])])
    for name in ("atoms", "chains"):
        (tmp_path / f"{name}_rest.dump").write_text((rest / f"{name}.dump").read_text())
    m = figure5.drag_measures(tmp_path, {"delta_m": 0.01, "x_stop_m": 0.5})
    assert m["front_share_rest"] == 1.0 and m["max_chain_force_N"] == 60.0
