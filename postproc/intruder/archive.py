"""Compact results of finished runs, small enough to commit (results/study/<study>/).

A study's run folders (restart files, full series, logs) are large and stay out of git.
When a run finishes, :func:`save` writes ``<archive>/<run key>.json.gz``: its ``meta.json``
(parameters, seeds, wall time, ranks, grain count), its summary (``drag.txt`` or
``settle.txt``), for a drag the measures of :func:`intruder.measures.run_measures`
computed from the *full* series plus a few point readings (the spring extension at given
times, Fig. 5), and the series downsampled to at most ``MAX_ROWS`` rows at 6 significant
digits. A drag's archive is 10-40 kB.

The runners resume from the archives: a run whose archive exists is not rerun (it need not
exist on disk at all), and a packing is settled again only while a drag that reads it is
missing. :func:`study_measures` rebuilds the measures table of a study from the archives
alone, so the report can be re-made without any run folder. Measures are those stored at
archive time; re-deriving them from the downsampled series is approximate (stick
intervals shorter than the stride are lost) and is not done.
"""
from __future__ import annotations

import gzip
import io
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import events as ev
from .files import RunFileError, read_fast, read_summary
from .measures import READING_KEYS, arrival_time, dump_measures, run_measures

MAX_ROWS = 400
#: the columns of the downsampled series kept in an archive: what the figures, Fig. 5's
#: extension and the hypotheses read (the full series stays in the run folder)
SERIES_COLUMNS = (
    "time_s",
    "tether_x_m",
    "intruder_x_m",
    "intruder_z_m",
    "intruder_vx_m_s",
    "tension_N",
    "f_intr_x_N",
    "contacts",
    "w_spring_J",
    "w_bulk_J",
    "w_bulk_fraction",
    "chains",
    "chains_short",
    "chains_long",
    "f_sf_N",
    "solid_fraction",
    "froude",
    "depth_m",
    "f_damp_x_N",
    "f_neigh_x_N",
    "intruder_wy_rad_s",
)
SUFFIX = ".json.gz"
#: 1: measures from series.csv alone; 2: events (sticks, peaks) from fast.csv, kept as tables
FORMAT = 2
FORMATS = (1, 2)
# Fig. 5: snapshots of the 8 m/s, 1 kN/m drag at the paper's times and at a tenth of them [s]
EXTENSION_TIMES = (0.022, 0.026, 0.22, 0.26)


def path_for(archive_dir: Path, key: str) -> Path:
    return Path(archive_dir) / (key + SUFFIX)


def keys(archive_dir: Path, verified: bool = False) -> set[str]:
    """Run keys (e.g. ``k1000_v0.25/p00``) with an archive under `archive_dir`; with
    `verified`, only those whose archive reads whole (a file cut short, by a full disk or a
    copy, is not a finished run)."""
    root = Path(archive_dir)
    if not root.is_dir():
        return set()
    found = {str(p.relative_to(root))[: -len(SUFFIX)] for p in root.rglob("*" + SUFFIX)}
    return {k for k in found if not verified or _readable(path_for(root, k))}


def _read(path: Path) -> dict:
    """The JSON record of an archive file, or RunFileError naming it."""
    try:
        with gzip.open(path, "rt") as f:
            record = json.load(f)
    except FileNotFoundError:
        raise RunFileError(f"{path}: no such archive file") from None
    except (OSError, EOFError, UnicodeDecodeError, ValueError) as e:
        raise RunFileError(
            f"{path} is not a whole archive ({e.__class__.__name__}: {e}): remove "
            "it, and run the study with --archive again to redo that run"
        ) from None
    if not isinstance(record, dict) or "meta" not in record:
        raise RunFileError(
            f"{path} is not an archive record (no 'meta'): remove it, and run "
            "the study with --archive again to redo that run"
        )
    return record


def _readable(path: Path) -> bool:
    try:
        _read(path)
    except RunFileError:
        return False
    return True


def has(archive_dir: Path, key: str) -> bool:
    return path_for(archive_dir, key).exists()


def downsample(series: pd.DataFrame, max_rows: int = MAX_ROWS) -> pd.DataFrame:
    """Every n-th row (first and last kept) so that at most `max_rows` remain."""
    n = len(series)
    if n <= max_rows:
        return series
    idx = np.unique(np.concatenate([np.linspace(0, n - 1, max_rows).round().astype(int), [n - 1]]))
    return series.iloc[idx]


def extension_at(series: pd.DataFrame, t: float) -> float:
    """Spring extension T/K... as tether - intruder position at time t (nan if the drag ended earlier)."""
    time = series["time_s"].to_numpy()
    if len(time) == 0 or t > time[-1]:
        return float("nan")
    e = (series["tether_x_m"] - series["intruder_x_m"]).to_numpy()
    return float(np.interp(t, time, e))


def position_at(series: pd.DataFrame, t: float) -> float:
    """The intruder's x at time t (nan if the drag ended earlier)."""
    time = series["time_s"].to_numpy()
    if len(time) == 0 or t > time[-1]:
        return float("nan")
    return float(np.interp(t, time, series["intruder_x_m"].to_numpy()))


def drag_extras(series: pd.DataFrame) -> dict:
    out = {f"extension_at_{t:g}_s_m": extension_at(series, t) for t in EXTENSION_TIMES}
    out.update({f"intruder_x_at_{t:g}_s_m": position_at(series, t) for t in EXTENSION_TIMES})
    e = (series["tether_x_m"] - series["intruder_x_m"]).to_numpy()
    out["max_extension_m"] = float(e.max()) if len(e) else float("nan")
    out["drag_end_s"] = float(series["time_s"].iloc[-1]) if len(series) else float("nan")
    # the F_intr readings of compute intruder/work (docs/reconciliation.md), where the run has them
    for col in ("f_damp_x_N", "f_neigh_x_N"):
        if col in series and series[col].abs().max() > 0:
            out[f"mean_{col}"] = float(series[col].mean())
            out[f"max_abs_{col}"] = float(series[col].abs().max())
    for col in ("d_visc_J", "d_fric_J"):
        if col in series:
            out[f"{col}"] = float(series[col].iloc[-1])
    return out


def _csv(df: pd.DataFrame) -> str:
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.6g")
    return buf.getvalue()


def _clean(obj):
    """JSON without NaN/inf (strict parsers reject them): those become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return _clean(obj.item())
    return obj


def record(folder: Path, key: str, extra: dict | None = None) -> dict:
    """The compact record of the finished run in `folder` under `key`, as :func:`save` stores
    it, with its tables (``series`` downsampled to ``MAX_ROWS``, ``sticks``, ``peaks``) as
    DataFrames at full precision."""
    folder = Path(folder)
    meta = json.loads((folder / "meta.json").read_text())
    if meta.get("status") != "ok":
        raise ValueError(
            f"{folder}: only finished runs are archived (status {meta.get('status')!r})"
        )
    out = {"format": FORMAT, "key": key, "meta": meta, "extra": extra or {}}
    if meta.get("stage") == "drag":
        series = pd.read_csv(folder / "series.csv")
        summary = read_summary(folder / "drag.txt")
        fast_path = folder / "fast.csv"
        fast = read_fast(fast_path) if fast_path.exists() else ev.fast_from_series(series)
        events = ev.drag_events(fast, summary)
        measures = run_measures(series, summary, events=events)
        measures.update(drag_extras(series))
        measures.update(dump_measures(folder, summary))  # where the drag dumped frames
        cols = [c for c in SERIES_COLUMNS if c in series]
        out.update(
            summary=summary,
            measures=measures,
            series_rows=len(series),
            fast_rows=len(fast),
            series=downsample(series[cols]),
            sticks=events["sticks"],
            peaks=events["peaks"],
        )
    else:
        out["summary"] = read_summary(folder / "settle.txt")
    return out


def save(archive_dir: Path, key: str, folder: Path, extra: dict | None = None) -> Path:
    """Archive the finished run in `folder` under `key`; returns the file written."""
    rec = record(folder, key, extra)
    for table in ("series", "sticks", "peaks"):
        if table in rec:
            rec[table] = _csv(rec[table])
    out = path_for(archive_dir, key)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    try:
        with gzip.open(tmp, "wt", compresslevel=9) as f:
            json.dump(_clean(rec), f, sort_keys=True)
        tmp.replace(out)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    return out


def load(archive_dir: Path, key: str) -> dict:
    """The archived record; ``record["series"]`` as a DataFrame for drags. RunFileError
    naming the file when it is not a whole archive."""
    path = path_for(archive_dir, key)
    record = _read(path)
    if record.get("format") not in FORMATS:
        raise RunFileError(
            f"{path}: archive format {record.get('format')} (this package reads "
            f"{', '.join(map(str, FORMATS))})"
        )
    for table in ("series", "sticks", "peaks"):
        if table in record:
            record[table] = pd.read_csv(io.StringIO(record[table]))
    return record


def core_hours(record: dict) -> float:
    """CPU time (user + system, all ranks) where the run recorded it, else wall x ranks."""
    cpu = record.get("extra", {}).get("cpu_time_s") or record["meta"].get("cpu_time_s")
    if cpu:
        return float(cpu) / 3600.0
    meta = record["meta"]
    return float(meta.get("wall_time_s", float("nan"))) * int(meta.get("ranks", 1)) / 3600.0


def measures_row(record: dict) -> dict:
    """The measures-table row of one drag's record (as :func:`load` or :func:`record` give it,
    or its raw JSON): the stored measures, its packing name and key, wall time, ranks, core-h
    and the extras as ``x_<name>``."""
    row = {k: (np.nan if v is None else v) for k, v in record["measures"].items()}
    if not np.isfinite(row.get("traverse_time_s", 0.0)) and "series" in record:
        # archived before the arrival between two samples was interpolated: the archived
        # series keeps the last row, which is all arrival_time reads besides drag.txt
        s = record["series"]
        if isinstance(s, str):
            s = pd.read_csv(io.StringIO(s), usecols=["time_s", "intruder_x_m"])
        row["traverse_time_s"] = arrival_time(
            s["time_s"].to_numpy(), s["intruder_x_m"].to_numpy(), record["summary"]
        )
    if record.get("summary", {}).get("readings", 1) == 0:  # archived before analysis knew it
        for k in READING_KEYS:
            row[k] = np.nan
    key = record["key"]
    row["packing"] = key.rsplit("/", 1)[-1]
    row["key"] = key
    row["wall_time_s"] = record["meta"].get("wall_time_s")
    row["ranks"] = record["meta"].get("ranks", 1)
    row["core_h"] = core_hours(record)
    row.update({f"x_{k}": v for k, v in record.get("extra", {}).items()})
    return row


def study_measures(archive_dir: Path, prefix: str = "") -> pd.DataFrame:
    """One row per archived drag whose key starts with `prefix` (the same columns as
    intruder.paper.analysis.study_measures from run folders, plus the extras, wall time and
    core-h)."""
    rows = []
    for key in sorted(keys(archive_dir)):
        if not key.startswith(prefix):
            continue
        rec = _read(path_for(archive_dir, key))
        if rec["meta"].get("stage") != "drag":
            continue
        rows.append(measures_row({**rec, "key": key}))
    return pd.DataFrame(rows)
