"""Fig. 5's measures from a drag's dumps (drag.in -var dump_every N): where the strong force
chains lie relative to the intruder, and how strong they are.

For every frame of ``chains.dump`` (compute force/chains' local array) and ``atoms.dump``
(the grains): the *front share*, the share of the strong chains' grains (the intruder left
out) whose centre lies ahead of the intruder's along the drag (x, minimum image in a periodic
box), and the largest contact force of the chains. The paper's Fig. 5: at rest (t = 0) chains
"both in front of and behind" the intruder; once it moves "mostly in front".

:func:`frame_table` gives one row per frame; :func:`measures` reduces it to the drag's
``front_share_rest`` (the bed before the drag, atoms_rest.dump and chains_rest.dump; without
them the first frame with chains, before the intruder has moved 0.05 δ),
``front_share_moving`` (the mean over the frames in
which the intruder has moved at least one grain diameter and not yet reached x_stop) and
``max_chain_force_N``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import dumps

#: the intruder is at rest while it has moved less than this many grain diameters
REST_DELTA = 0.05


def frame_table(atoms_dump: Path, chains_dump: Path, intruder_id: int = 1) -> pd.DataFrame:
    """Columns: step, intruder_x_m, chains, chain_grains, front_share, max_chain_force_N."""
    atoms = {f.step: f for f in dumps.read_frames(atoms_dump)}
    rows = []
    for frame in dumps.read_frames(chains_dump):
        if frame.step not in atoms:
            continue
        a = atoms[frame.step]
        pos = a.data.set_index(a.data["id"].round().astype(int))
        if intruder_id not in pos.index:
            raise ValueError(f"{atoms_dump}: no atom {intruder_id} (the intruder) at step {frame.step}")
        x_i = float(pos.loc[intruder_id, "x"])
        local = frame.data.to_numpy(dtype=float)
        if local.size == 0:
            rows.append({"step": frame.step, "intruder_x_m": x_i, "chains": 0, "chain_grains": 0,
                         "front_share": np.nan, "max_chain_force_N": 0.0})
            continue
        # columns: chain index, id nearer the intruder, next id, |F|, F along the drag
        ids = set(local[:, 1].round().astype(int)) | set(local[:, 2].round().astype(int))
        ids.discard(intruder_id)
        ids = sorted(i for i in ids if i in pos.index)
        dx = pos.loc[ids, "x"].to_numpy(dtype=float) - x_i
        if a.periodic[0]:
            length = a.box[0, 1] - a.box[0, 0]
            dx -= length * np.round(dx / length)
        rows.append({"step": frame.step, "intruder_x_m": x_i, "chains": len(set(local[:, 0].round())),
                     "chain_grains": len(ids), "front_share": float(np.mean(dx > 0)) if len(ids) else np.nan,
                     "max_chain_force_N": float(local[:, 3].max())})
    return pd.DataFrame(rows)


def measures(table: pd.DataFrame, delta: float, x_stop: float) -> dict:
    """The drag's Fig. 5 measures from :func:`frame_table`."""
    nan = float("nan")
    if table.empty:
        return {"front_share_rest": nan, "front_share_moving": nan, "max_chain_force_N": nan, "frames": 0}
    t = table.sort_values("step")
    x0 = float(t["intruder_x_m"].iloc[0])
    moved = t["intruder_x_m"] - x0
    # the dump's first frame (the drag's start) comes before the compute's first evaluation:
    # at rest is the first evaluated frame, while the intruder has moved less than REST_DELTA
    rest = t[(t["chain_grains"] > 0) & (moved < REST_DELTA * delta)]
    moving = t[(moved >= delta) & (t["intruder_x_m"] < x_stop)]
    return {"front_share_rest": float(rest["front_share"].iloc[0]) if len(rest) else nan,
            "front_share_moving": float(moving["front_share"].mean()) if len(moving) else nan,
            "moving_frames": int(len(moving)), "frames": int(len(t)),
            "max_chain_force_N": float(t["max_chain_force_N"].max())}


def drag_measures(folder: Path, summary: dict) -> dict:
    """Fig. 5's measures of a drag folder holding atoms.dump and chains.dump ({} otherwise);
    at rest from atoms_rest.dump and chains_rest.dump (the bed before the drag) where drag.in
    wrote them."""
    folder = Path(folder)
    if not ((folder / "atoms.dump").is_file() and (folder / "chains.dump").is_file()):
        return {}
    out = measures(frame_table(folder / "atoms.dump", folder / "chains.dump"),
                   summary["delta_m"], summary["x_stop_m"])
    if (folder / "atoms_rest.dump").is_file() and (folder / "chains_rest.dump").is_file():
        rest = frame_table(folder / "atoms_rest.dump", folder / "chains_rest.dump")
        out["front_share_rest"] = float(rest["front_share"].iloc[0]) if len(rest) else float("nan")
        out["max_chain_force_N"] = max(out["max_chain_force_N"], float(rest["max_chain_force_N"].max()))
    return out
