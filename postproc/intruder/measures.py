"""The measures of one drag, as the archive stores them and the paper's claims read them:
from its series (series.csv, fast.csv and drag.txt: :func:`run_measures`) and from its frames
(atoms.dump and chains.dump, drag.in -var dump_every N: :func:`dump_measures`, Fig. 5).

Series measures (docs/study.md):

- averaging window: x_start + 2 delta <= x_intruder <= x_stop (the paper averages Fr over
  4 delta .. 18 delta with the intruder starting at 2 delta, to leave out the initial
  loading of the spring);
- sticks, stick-slip, tension peaks and the load-up: from the drag's fast series, sampled at
  a rate tied to the spring's period (:mod:`intruder.events`); a drag without one (archived
  before fast.csv existed) has its events from series.csv, and ``events_resolved`` says
  whether that sampling resolves them;
- short and long chains in slips and sticks: the series' samples (chains every sample)
  classed by the resolved sticks;
- maximum force on the intruder: max |F_intr,x| (Eq. 4) over the whole drag;
- work on the assembly: the final W_bulk and W_bulk / W_spring, in the energy reading
  (default of compute intruder/work) and the literal one (1 - W_intruder,literal / W_spring).

Frame measures (Fig. 5): where the strong force chains lie relative to the intruder, and how
strong they are. For every frame of ``chains.dump`` (compute force/chains' local array) and
``atoms.dump`` (the grains): the *front share*, the share of the strong chains' grains (the
intruder left out) whose centre lies ahead of the intruder's along the drag (x, minimum image
in a periodic box), and the largest contact force of the chains. The paper's Fig. 5: at rest
(t = 0) chains "both in front of and behind" the intruder; once it moves "mostly in front".
:func:`frame_table` gives one row per frame; :func:`frame_measures` reduces it to the drag's
``front_share_rest`` (the bed before the drag, atoms_rest.dump and chains_rest.dump; without
them the first frame with chains, before the intruder has moved 0.05 δ),
``front_share_moving`` (the mean over the frames in which the intruder has moved at least one
grain diameter and not yet reached x_stop) and ``max_chain_force_N``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import dumps
from . import events as ev


def arrival_time(t: np.ndarray, x: np.ndarray, summary: dict) -> float:
    """When the intruder reached x_stop: the first sample at or past it; else, when the drag
    ended there between two samples (drag.txt: x_final >= x_stop after drag_time; at 8 m/s and
    more the last sample often falls before the arrival), interpolated linearly between the
    last sample and that end. NaN when the drag did not arrive."""
    x_stop = summary["x_stop_m"]
    arrived = np.flatnonzero(x >= x_stop)
    if len(arrived):
        return float(t[arrived[0]])
    t_end, x_end = summary.get("drag_time_s"), summary.get("x_final_m")
    if t_end is None or x_end is None or not len(t) or x_end < x_stop or t_end <= t[-1]:
        return float("nan")
    if x_end <= x[-1]:
        return float(t_end)
    return float(t[-1] + (x_stop - x[-1]) / (x_end - x[-1]) * (t_end - t[-1]))


def run_measures(
    series: pd.DataFrame,
    summary: dict,
    fast: pd.DataFrame | None = None,
    events: dict | None = None,
) -> dict:
    """The measures of one drag. `summary` is drag.txt (delta, x_start, x_stop, K, V); `fast`
    its fast series (None: the events come from `series`); `events` the result of
    :func:`intruder.events.drag_events` when the caller has it already."""
    v_drag = summary["V_m_per_s"]
    t = series["time_s"].to_numpy()
    x = series["intruder_x_m"].to_numpy()
    in_window = ev.window_mask(x, summary)
    w = series[in_window]
    if events is None:
        events = ev.drag_events(fast if fast is not None else ev.fast_from_series(series), summary)
    stuck = ev.stuck_at(w["time_s"].to_numpy(), events["sticks"], ev.spring_period(summary))
    slip = ~stuck
    short = w["chains_short"].to_numpy()
    out = {
        "K": summary["K_N_per_m"],
        "V": v_drag,
        "traverse_time_s": arrival_time(t, x, summary),
        "window_samples": int(in_window.sum()),
        "mean_tension_N": float(w["tension_N"].mean()),
        "max_intruder_force_N": float(series["f_intr_x_N"].abs().max()),
        "mean_froude": float(w["froude"].mean()),
        "mean_solid_fraction": float(w["solid_fraction"].mean()),
        "initial_solid_fraction": float(series["solid_fraction"].iloc[0])
        if len(series)
        else float("nan"),
        # how far the intruder rose, and the least cover over it (< 0: its centre above the surface)
        "max_rise_m": float(series["intruder_z_m"].max() - series["intruder_z_m"].iloc[0])
        if "intruder_z_m" in series and len(series)
        else float("nan"),
        "min_depth_m": float(series["depth_m"].min())
        if "depth_m" in series and len(series)
        else float("nan"),
        "mean_intruder_speed_m_s": float(w["intruder_vx_m_s"].mean()),
        "w_bulk_J": float(series["w_bulk_J"].iloc[-1]),
        "w_spring_J": float(series["w_spring_J"].iloc[-1]),
        "w_bulk_fraction": float(series["w_bulk_fraction"].iloc[-1]),
        "w_bulk_fraction_literal": float(
            1 - series["w_intruder_literal_J"].iloc[-1] / series["w_spring_J"].iloc[-1]
        ),
        "short_chains_slip": float(short[slip].mean()) if slip.any() else float("nan"),
        "short_chains_stick": float(short[stuck].mean()) if stuck.any() else float("nan"),
    }
    out.update(events["measures"])
    out.update(force_measures(w))
    out.update(reading_measures(series, w, stuck))
    if summary.get("readings", 1) == 0:  # drag.in switched the readings off (other contact models)
        for key in READING_KEYS:
            out[key] = float("nan")
    return out


def force_measures(w: pd.DataFrame) -> dict:
    """Over the averaging window `w`: how F_SF (Eq. 5) follows T (Pearson r of T and |F_SF|),
    and the share of the contact force on the intruder that does not balance the spring
    (mean |F_intr,x + T| / mean |F_intr,x|: m a, the intruder's own inertia; ~0 in a
    quasi-static drag where F_intr = -T)."""
    nan = float("nan")
    out = {"corr_tension_fsf": nan, "dynamic_share": nan}
    if len(w) > 2 and "f_sf_N" in w:
        a, b = w["tension_N"].to_numpy(), w["f_sf_N"].abs().to_numpy()
        if a.std() > 0 and b.std() > 0:
            out["corr_tension_fsf"] = float(np.corrcoef(a, b)[0, 1])
    if len(w) and "f_intr_x_N" in w:
        f = w["f_intr_x_N"].to_numpy()
        if np.abs(f).mean() > 0:
            out["dynamic_share"] = float(
                np.abs(f + w["tension_N"].to_numpy()).mean() / np.abs(f).mean()
            )
    return out


# the measures of reading_measures that exist only with compute intruder/work readings yes
READING_KEYS = (
    "share_damping",
    "w_bulk_fraction_damping",
    "share_neighbours",
    "w_bulk_fraction_neighbours",
    "dissipation_intruder_J",
    "w_bulk_fraction_dissipation",
)


def reading_measures(series: pd.DataFrame, w: pd.DataFrame, stuck: np.ndarray) -> dict:
    """The F_intr readings (docs/reconciliation.md) and the chain measures of Fig. 6c.

    Shares of T are means over the averaging window: <|F|> / <T> (Fig. 6b compares the
    magnitudes of the force on the intruder and the tension). The normalised work under
    a reading R is 1 - <R> / <T> for the force readings (the paper's W_bulk / W_spring with
    W_intruder = int F_R dx, F_R and T averaged over the same path) and 1 - D / W_spring
    for the dissipation at the intruder's own contacts. Missing columns give NaN.
    """
    nan = float("nan")
    out: dict = {}
    mean_t = float(w["tension_N"].mean()) if len(w) else nan
    readings = {"eq4": "f_intr_x_N", "damping": "f_damp_x_N", "neighbours": "f_neigh_x_N"}
    for name, col in readings.items():
        if col in w and len(w) and mean_t:
            share = float(w[col].abs().mean()) / mean_t
        else:
            share = nan
        out[f"share_{name}"] = share
        out[f"w_bulk_fraction_{name}"] = 1.0 - share if np.isfinite(share) else nan
    if "d_visc_J" in series and len(series) and series["w_spring_J"].iloc[-1] != 0:
        d = float(series["d_visc_J"].iloc[-1] + series["d_fric_J"].iloc[-1])
        out["dissipation_intruder_J"] = d
        out["w_bulk_fraction_dissipation"] = 1.0 - d / float(series["w_spring_J"].iloc[-1])
    else:
        out["dissipation_intruder_J"] = nan
        out["w_bulk_fraction_dissipation"] = nan
    long_ = w["chains_long"].to_numpy() if "chains_long" in w else np.array([])
    out["mean_long_chains"] = float(long_.mean()) if len(long_) else nan
    out["long_chains_slip"] = float(long_[~stuck].mean()) if len(long_) and (~stuck).any() else nan
    out["long_chains_stick"] = float(long_[stuck].mean()) if len(long_) and stuck.any() else nan
    short_all = series["chains_short"].to_numpy() if "chains_short" in series else np.array([])
    if len(short_all) > 10:
        n0 = max(1, len(short_all) // 20)  # the first 5 % of the drag
        first = float(short_all[0]) if short_all[0] > 0 else float(np.mean(short_all[:3]))
        out["short_chains_initial"] = first
        out["short_chains_early_peak"] = float(short_all[: max(n0, 3) * 4].max())
        out["short_chains_window_mean"] = float(w["chains_short"].mean()) if len(w) else nan
        out["short_chains_window_max"] = float(w["chains_short"].max()) if len(w) else nan
    else:
        out["short_chains_initial"] = out["short_chains_early_peak"] = out[
            "short_chains_window_mean"
        ] = nan
        out["short_chains_window_max"] = nan
    return out


#: what run_measures reads of drag.txt
SUMMARY_KEYS = ("K_N_per_m", "V_m_per_s", "delta_m", "x_start_m", "x_stop_m")


#: what run_measures reads of drag.txt
SUMMARY_KEYS = ("K_N_per_m", "V_m_per_s", "delta_m", "x_start_m", "x_stop_m")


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
            raise ValueError(
                f"{atoms_dump}: no atom {intruder_id} (the intruder) at step {frame.step}"
            )
        x_i = float(pos.loc[intruder_id, "x"])
        local = frame.data.to_numpy(dtype=float)
        if local.size == 0:
            rows.append(
                {
                    "step": frame.step,
                    "intruder_x_m": x_i,
                    "chains": 0,
                    "chain_grains": 0,
                    "front_share": np.nan,
                    "max_chain_force_N": 0.0,
                }
            )
            continue
        # columns: chain index, id nearer the intruder, next id, |F|, F along the drag
        ids = set(local[:, 1].round().astype(int)) | set(local[:, 2].round().astype(int))
        ids.discard(intruder_id)
        ids = sorted(i for i in ids if i in pos.index)
        dx = pos.loc[ids, "x"].to_numpy(dtype=float) - x_i
        if a.periodic[0]:
            length = a.box[0, 1] - a.box[0, 0]
            dx -= length * np.round(dx / length)
        rows.append(
            {
                "step": frame.step,
                "intruder_x_m": x_i,
                "chains": len(set(local[:, 0].round())),
                "chain_grains": len(ids),
                "front_share": float(np.mean(dx > 0)) if len(ids) else np.nan,
                "max_chain_force_N": float(local[:, 3].max()),
            }
        )
    return pd.DataFrame(rows)


def frame_measures(table: pd.DataFrame, delta: float, x_stop: float) -> dict:
    """The drag's Fig. 5 measures from :func:`frame_table`."""
    nan = float("nan")
    if table.empty:
        return {
            "front_share_rest": nan,
            "front_share_moving": nan,
            "max_chain_force_N": nan,
            "frames": 0,
        }
    t = table.sort_values("step")
    x0 = float(t["intruder_x_m"].iloc[0])
    moved = t["intruder_x_m"] - x0
    # the dump's first frame (the drag's start) comes before the compute's first evaluation:
    # at rest is the first evaluated frame, while the intruder has moved less than REST_DELTA
    rest = t[(t["chain_grains"] > 0) & (moved < REST_DELTA * delta)]
    moving = t[(moved >= delta) & (t["intruder_x_m"] < x_stop)]
    return {
        "front_share_rest": float(rest["front_share"].iloc[0]) if len(rest) else nan,
        "front_share_moving": float(moving["front_share"].mean()) if len(moving) else nan,
        "moving_frames": int(len(moving)),
        "frames": int(len(t)),
        "max_chain_force_N": float(t["max_chain_force_N"].max()),
    }


def dump_measures(folder: Path, summary: dict) -> dict:
    """Fig. 5's measures of a drag folder holding atoms.dump and chains.dump ({} otherwise);
    at rest from atoms_rest.dump and chains_rest.dump (the bed before the drag) where drag.in
    wrote them."""
    folder = Path(folder)
    if not ((folder / "atoms.dump").is_file() and (folder / "chains.dump").is_file()):
        return {}
    out = frame_measures(
        frame_table(folder / "atoms.dump", folder / "chains.dump"),
        summary["delta_m"],
        summary["x_stop_m"],
    )
    if (folder / "atoms_rest.dump").is_file() and (folder / "chains_rest.dump").is_file():
        rest = frame_table(folder / "atoms_rest.dump", folder / "chains_rest.dump")
        out["front_share_rest"] = float(rest["front_share"].iloc[0]) if len(rest) else float("nan")
        out["max_chain_force_N"] = max(
            out["max_chain_force_N"], float(rest["max_chain_force_N"].max())
        )
    return out
