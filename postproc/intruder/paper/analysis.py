"""Per-run measures of a drag (from series.csv, fast.csv and drag.txt), and aggregation over packings.

Definitions (docs/study.md):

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
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .. import events as ev
from .. import runs
from ..runs import read_summary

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


def run_measures(series: pd.DataFrame, summary: dict, fast: pd.DataFrame | None = None,
                 events: dict | None = None) -> dict:
    """The measures of one drag. `summary` is drag.txt (delta, x_start, x_stop, K, V); `fast`
    its fast series (None: the events come from `series`); `events` the result of
    :func:`intruder.events.drag_events` when the caller has it already."""
    x0, x_stop = summary["x_start_m"], summary["x_stop_m"]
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
        "K": summary["K_N_per_m"], "V": v_drag,
        "traverse_time_s": arrival_time(t, x, summary),
        "window_samples": int(in_window.sum()),
        "mean_tension_N": float(w["tension_N"].mean()),
        "max_intruder_force_N": float(series["f_intr_x_N"].abs().max()),
        "mean_froude": float(w["froude"].mean()),
        "mean_solid_fraction": float(w["solid_fraction"].mean()),
        "initial_solid_fraction": float(series["solid_fraction"].iloc[0]) if len(series) else float("nan"),
        # how far the intruder rose, and the least cover over it (< 0: its centre above the surface)
        "max_rise_m": float(series["intruder_z_m"].max() - series["intruder_z_m"].iloc[0])
        if "intruder_z_m" in series and len(series) else float("nan"),
        "min_depth_m": float(series["depth_m"].min()) if "depth_m" in series and len(series) else float("nan"),
        "mean_intruder_speed_m_s": float(w["intruder_vx_m_s"].mean()),
        "w_bulk_J": float(series["w_bulk_J"].iloc[-1]),
        "w_spring_J": float(series["w_spring_J"].iloc[-1]),
        "w_bulk_fraction": float(series["w_bulk_fraction"].iloc[-1]),
        "w_bulk_fraction_literal": float(1 - series["w_intruder_literal_J"].iloc[-1]
                                         / series["w_spring_J"].iloc[-1]),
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
            out["dynamic_share"] = float(np.abs(f + w["tension_N"].to_numpy()).mean() / np.abs(f).mean())
    return out


# the measures of reading_measures that exist only with compute intruder/work readings yes
READING_KEYS = ("share_damping", "w_bulk_fraction_damping", "share_neighbours",
                "w_bulk_fraction_neighbours", "dissipation_intruder_J", "w_bulk_fraction_dissipation")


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
        out["short_chains_initial"] = out["short_chains_early_peak"] = out["short_chains_window_mean"] = nan
        out["short_chains_window_max"] = nan
    return out


#: what run_measures reads of drag.txt
SUMMARY_KEYS = ("K_N_per_m", "V_m_per_s", "delta_m", "x_start_m", "x_stop_m")


def verified_drags(root: Path, log=None) -> list[Path]:
    """The folders of the finished drags of a study: with a manifest (intruder-study's), those
    it lists as finished whose outputs still have its checksums (a changed file is left out,
    and `log` told why); without one, every drag folder whose meta.json says ok."""
    root = Path(root)
    manifest_path = root / "manifest.json"
    folders = []
    if manifest_path.exists():
        manifest = runs.read_json(manifest_path, "; run the study again to rebuild it")
        for key, entry in sorted(manifest.items()):
            if key.startswith("packings/") or not isinstance(entry, dict) or entry.get("status") != "ok":
                continue
            digests = entry.get("sha256") if isinstance(entry.get("sha256"), dict) else {}
            why = runs.changed_output(root / key, digests) if digests else "no checksums in the manifest"
            if why is None:
                folders.append(root / key)
            elif log:
                log(f"left out {key}: {why}; run the study again to redo it")
        return folders
    for meta_path in sorted(root.glob("k*_v*/p*/meta.json")):
        meta = runs.read_json(meta_path, "; run the study again to redo that run")
        if meta.get("status") == "ok":
            folders.append(meta_path.parent)
    return folders


def study_measures(root: Path, log=None) -> pd.DataFrame:
    """One row per finished drag of a study folder (see intruder.study and verified_drags)."""
    rows = []
    for folder in verified_drags(root, log):
        meta = runs.read_json(folder / "meta.json", "; run the study again to redo that run")
        series = runs.read_series(folder / "series.csv")
        summary = read_summary(folder / "drag.txt")
        missing = [k for k in SUMMARY_KEYS if not isinstance(summary.get(k), float)]
        if missing:
            raise runs.RunFileError(f"{folder / 'drag.txt'} is missing or lacks {', '.join(missing)}; run "
                                    "the study again to redo that run")
        fast = runs.read_fast(folder / "fast.csv") if (folder / "fast.csv").exists() else None
        row = run_measures(series, summary, fast)
        row["packing"] = folder.name
        row["wall_time_s"] = meta.get("wall_time_s")
        rows.append(row)
    return pd.DataFrame(rows)


def aggregate(measures: pd.DataFrame) -> pd.DataFrame:
    """Mean, standard deviation and count over packings of every measure, per (K, V): `n` the
    drags of the case, `<measure>_n` those in which the measure is defined (a drag that never
    arrived has no traverse time)."""
    numeric = measures.drop(columns=["packing"]).astype({"stick_slip": float})
    g = numeric.groupby(["K", "V"])
    return (g.mean().join(g.std(ddof=1).add_suffix("_sd")).join(g.count().add_suffix("_n"))
            .join(g.size().rename("n")).reset_index())
