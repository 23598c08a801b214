"""One self-describing NetCDF file per study, readable with xarray (or netCDF4, h5py) alone.

A study is thousands of files (per-run CSV and JSON, or the compact archive's gzip records).
:func:`write` puts what a reader of the study needs into one NetCDF-4 file: every drag's
measures, its downsampled series on a common time axis, its events and its provenance,
each variable with its units. Without this package::

    import xarray as xr
    ds = xr.open_dataset("study.nc")
    ds.mean_tension_N.sel(K=1000, V=0.25)                     # over the packings [N]
    ds.series_tension_N.sel(K=1000, V=0.25, packing=0).dropna("time").plot()

Dimensions and coordinates:

- ``packing`` (0, 1, ...; ``packing_name``: p00, p01, ...), ``K`` [N m-1], ``V`` [m s-1];
- ``time`` [s since the drag's start, as series.csv's time_s]: the multiples of the shortest
  step between two samples of any run (attribute ``sampling_interval_s``: the series'
  sampling interval when a drag kept all its rows). Each sample of a run sits at the
  nearest multiple, its exact time in ``series_time_s``; a run is NaN where it has no
  sample (after its end, and between the rows a downsampled run kept);
- ``stick``, ``peak``: the rows of a run's events tables (NaN-padded), where the records
  have them.

Variables (a run absent from the study is NaN, or "" for strings):

- ``<measure>(packing, K, V)``: every column of the measures table
  (``intruder.archive.study_measures``), under its own name;
- ``series_<column>(packing, K, V, time)``: the series (``series_time_s`` the exact times);
- ``stick_<column>``, ``peak_<column>`` ``(packing, K, V, stick | peak)``: the events;
- ``summary_<name>(packing, K, V)``: the drag's drag.txt;
- ``run_key``, ``run_host``, ``run_started``, ``run_package_version``,
  ``run_liggghts_version``, ``run_command`` ``(packing, K, V)``: where each drag comes from.

Units (attribute ``units``, UDUNITS spelling) follow the names' suffixes (``_N``, ``_J``,
``_m``, ``_s``, ``_m_s``, ``_rad_s``, ``_Pa``, ...; none: dimensionless). Global attributes:
``title``, ``Conventions``, ``source`` (the package and version), ``history`` (the command that
wrote the file), ``source_kind`` and ``source_path``, ``programme`` (the study's study.json,
as JSON), and what :func:`measures` needs to give back the measures table exactly.

The records come from :mod:`intruder.study.export` (a study folder or a compact archive);
this module knows nothing of either.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from .files import RunFileError
from .seeds import packing_seeds

#: units of a name by its suffix, the longest first
UNITS = (
    ("_N_per_m", "N m-1"),
    ("_m_per_s", "m s-1"),
    ("_rad_s", "rad s-1"),
    ("_m_s", "m s-1"),
    ("_kg", "kg"),
    ("_Pa", "Pa"),
    ("_N", "N"),
    ("_J", "J"),
    ("_m", "m"),
    ("_s", "s"),
    ("_h", "h"),
)
#: the measures-table columns that are coordinates or provenance, not measure variables
_COORD_COLUMNS = {"K": "K", "V": "V", "packing": "packing_name", "key": "run_key"}
_PROVENANCE = ("host", "started", "package_version", "liggghts_version")
_COMPRESSION = {"zlib": True, "complevel": 4, "shuffle": True}


def units(name: str) -> str:
    """The UDUNITS units of a quantity named with this package's suffixes (``1``: none)."""
    for suffix, unit in UNITS:
        if name.endswith(suffix):
            return unit
    return "1"


def _grid(records: list[dict]) -> tuple[float, int]:
    """The common time axis: its interval, the shortest step between two samples of any run
    (so no two samples of a run fall on one point), and its length."""
    steps = [
        np.diff(r["series"]["time_s"].to_numpy(float)) for r in records if len(r["series"]) > 1
    ]
    steps = [s[s > 0].min() for s in steps if (s > 0).any()]
    if not steps:
        return 1.0, 1
    interval = float(min(steps))
    last = max(float(r["series"]["time_s"].max()) for r in records)
    return interval, _slot(last, interval) + 1


def _slot(t, interval: float):
    """The point of the common axis nearest time `t` (half up: consecutive samples at least one
    interval apart get distinct points)."""
    return np.floor(np.asarray(t, float) / interval + 0.5).astype(int)


def _attrs(name: str, long_name: str | None = None) -> dict:
    return {"units": units(name), "long_name": long_name or name.replace("_", " ")}


def to_dataset(
    records: list[dict], packings: list[int], ks: list[float], vs: list[float], attrs: dict
):
    """The study as an xarray Dataset (see the module's docstring). `records`: one per drag,
    each ``{"packing": int, "K": float, "V": float, "row": measures-table row (dict),
    "series": DataFrame, "sticks", "peaks": DataFrame or None, "summary": dict, "meta": dict}``;
    `packings`, `ks`, `vs` the coordinates (every case of the programme, run or not)."""
    import xarray as xr

    shape = (len(packings), len(ks), len(vs))
    index = {}
    for r in records:
        try:
            index[id(r)] = (
                packings.index(int(r["packing"])),
                ks.index(float(r["K"])),
                vs.index(float(r["V"])),
            )
        except ValueError:
            raise ValueError(
                f"{r['row'].get('key')}: (packing {r['packing']}, K {r['K']:g}, "
                f"V {r['V']:g}) is not in the study's programme"
            ) from None
    columns = list(dict.fromkeys(c for r in records for c in r["row"]))
    frame = pd.DataFrame([r["row"] for r in records], columns=columns)
    dtypes = {c: str(frame[c].dtype) for c in columns}
    run_dims = ("packing", "K", "V")
    data = {}

    def put(name, values_of, dtype, fill, long_name=None, unit_name=None):
        arr = np.full(shape, fill, dtype=dtype)
        for r in records:
            arr[index[id(r)]] = values_of(r)
        data[name] = xr.Variable(run_dims, arr, _attrs(unit_name or name, long_name))

    for c in columns:
        if c in ("K", "V"):
            continue
        name = _COORD_COLUMNS.get(c, c)
        if c in _COORD_COLUMNS or not (
            pd.api.types.is_numeric_dtype(frame[c]) or pd.api.types.is_bool_dtype(frame[c])
        ):
            put(
                name,
                lambda r, c=c: "" if pd.isna(r["row"].get(c, np.nan)) else str(r["row"][c]),
                object,
                "",
            )
            data[name].attrs = {"long_name": name.replace("_", " ")}
        else:
            put(name, lambda r, c=c: r["row"].get(c, np.nan), float, np.nan)
    summary_keys = sorted(
        {k for r in records for k, v in r["summary"].items() if isinstance(v, (int, float))}
    )
    for k in summary_keys:
        put(
            f"summary_{k}",
            lambda r, k=k: r["summary"].get(k, np.nan),
            float,
            np.nan,
            f"{k.replace('_', ' ')} (drag.txt)",
            k,
        )
    for k in _PROVENANCE:
        put(f"run_{k}", lambda r, k=k: str(r["meta"].get(k) or ""), object, "")
        data[f"run_{k}"].attrs = {"long_name": f"the run's {k.replace('_', ' ')} (meta.json)"}
    put("run_command", lambda r: " ".join(map(str, r["meta"].get("command", []))), object, "")
    data["run_command"].attrs = {"long_name": "the LIGGGHTS command line of the run (meta.json)"}
    if "packing_name" not in data:
        data["packing_name"] = xr.Variable(run_dims, np.full(shape, "", object))

    interval, n_time = _grid(records)
    series_cols = list(dict.fromkeys(c for r in records for c in r["series"].columns))
    series = {c: np.full(shape + (n_time,), np.nan) for c in series_cols}
    for r in records:
        s = r["series"]
        slot = _slot(s["time_s"], interval)
        for c in s.columns:
            series[c][index[id(r)] + (slot,)] = s[c].to_numpy(float)
    for c, arr in series.items():
        name = "series_time_s" if c == "time_s" else f"series_{c}"
        long_name = (
            "exact time of the sample since the drag's start"
            if c == "time_s"
            else f"{c.replace('_', ' ')} (series.csv, downsampled)"
        )
        data[name] = xr.Variable(run_dims + ("time",), arr, _attrs(c, long_name))

    for table, dim in (("sticks", "stick"), ("peaks", "peak")):
        tables = [r.get(table) for r in records if r.get(table) is not None]
        if not tables:
            continue
        n = max(1, max(len(t) for t in tables))
        for c in dict.fromkeys(c for t in tables for c in t.columns):
            arr = np.full(shape + (n,), np.nan)
            for r in records:
                t = r.get(table)
                if t is not None and c in t:
                    arr[index[id(r)] + (slice(0, len(t)),)] = t[c].to_numpy(float)
            data[f"{dim}_{c}"] = xr.Variable(
                run_dims + (dim,), arr, _attrs(c, f"{c.replace('_', ' ')} of each {dim} (events)")
            )

    for k in ("seed", "seed_sizes"):
        data[f"packing_{k}"] = xr.Variable(
            ("packing",),
            np.array([packing_seeds(p)[k] for p in packings]),
            {"long_name": f"LIGGGHTS {k} of the packing's settle (settle.in)"},
        )
    coords = {
        "packing": ("packing", np.asarray(packings, int), {"long_name": "packing number"}),
        "K": ("K", np.asarray(ks, float), {"units": "N m-1", "long_name": "spring stiffness"}),
        "V": ("V", np.asarray(vs, float), {"units": "m s-1", "long_name": "drag rate"}),
        "time": (
            "time",
            np.arange(n_time) * interval,
            {"units": "s", "long_name": "time since the drag's start (common axis)"},
        ),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        {
            "title": "liggghts-intruder study: drags of a grain intruder on a virtual spring",
            "Conventions": "CF-1.8",
            "source": f"liggghts-intruder {__version__} (intruder.studyfile)",
            "sampling_interval_s": interval,
            "drags": len(records),
            "measures_columns": json.dumps(columns),
            "measures_dtypes": json.dumps(dtypes),
            **attrs,
        }
    )
    return ds


def write(
    records: list[dict],
    path: str | Path,
    packings: list[int],
    ks: list[float],
    vs: list[float],
    attrs: dict,
    series_dtype: str = "float64",
) -> Path:
    """Write the study as NetCDF-4 to `path` atomically (a temporary file, then a rename);
    returns the path. The series, stick and peak variables are compressed (zlib, shuffle), one
    chunk per run, and stored as `series_dtype` ("float32" holds the 6 significant digits of
    an archive's series exactly); the per-run variables are small and stored plain."""
    import netCDF4  # noqa: F401 -- the engine xarray writes with (python3-netcdf4)

    ds = to_dataset(records, packings, ks, vs, attrs)
    encoding = {}
    for name, var in ds.data_vars.items():
        if var.dtype.kind != "f":
            continue
        if var.ndim == 4:
            encoding[name] = {
                **_COMPRESSION,
                "chunksizes": (1, 1, 1, var.shape[-1]),
                "dtype": series_dtype,
            }
        else:
            encoding[name] = {"contiguous": True}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def open_dataset(path: str | Path):
    """The study file as an xarray Dataset (its data read on access)."""
    import xarray as xr

    try:
        return xr.open_dataset(path, engine="netcdf4")
    except (OSError, ValueError) as e:
        raise RunFileError(f"{path}: not a readable study file ({e})") from None


def measures(path: str | Path) -> pd.DataFrame:
    """The measures table of the study file at `path`: one row per drag, in the order and
    with the columns and dtypes of ``intruder.archive.study_measures`` of the records
    it was written from (the report's and the claims' input)."""
    with open_dataset(path) as ds:
        if "measures_columns" not in ds.attrs:
            raise RunFileError(
                f"{path}: no measures_columns attribute: not written by intruder.studyfile"
            )
        columns = json.loads(ds.attrs["measures_columns"])
        dtypes = json.loads(ds.attrs["measures_dtypes"])
        names = {c: _COORD_COLUMNS.get(c, c) for c in columns if c not in ("K", "V")}
        flat = ds[list(names.values())].to_dataframe().reset_index()
    flat = flat[flat["run_key"] != ""].sort_values("run_key", kind="stable").reset_index(drop=True)
    out = pd.DataFrame({c: flat[c if c in ("K", "V") else names[c]] for c in columns})
    for c, dtype in dtypes.items():
        if dtype != "object" and str(out[c].dtype) != dtype:
            out[c] = out[c].astype(dtype)
    return out
