"""A study's measures table from its run folders (one row per finished drag, the measures of
:func:`intruder.measures.run_measures`), and its aggregation over packings.
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..files import RunFileError, changed_output, read_fast, read_json, read_series, read_summary
from ..measures import SUMMARY_KEYS, run_measures


def verified_drags(root: Path, log=None) -> list[Path]:
    """The folders of the finished drags of a study: with a manifest (intruder-study's), those
    it lists as finished whose outputs still have its checksums (a changed file is left out,
    and `log` told why); without one, every drag folder whose meta.json says ok."""
    root = Path(root)
    manifest_path = root / "manifest.json"
    folders = []
    if manifest_path.exists():
        manifest = read_json(manifest_path, "; run the study again to rebuild it")
        for key, entry in sorted(manifest.items()):
            if (
                key.startswith("packings/")
                or not isinstance(entry, dict)
                or entry.get("status") != "ok"
            ):
                continue
            digests = entry.get("sha256") if isinstance(entry.get("sha256"), dict) else {}
            why = changed_output(root / key, digests) if digests else "no checksums in the manifest"
            if why is None:
                folders.append(root / key)
            elif log:
                log(f"left out {key}: {why}; run the study again to redo it")
        return folders
    for meta_path in sorted(root.glob("k*_v*/p*/meta.json")):
        meta = read_json(meta_path, "; run the study again to redo that run")
        if meta.get("status") == "ok":
            folders.append(meta_path.parent)
    return folders


def study_measures(root: Path, log=None) -> pd.DataFrame:
    """One row per finished drag of a study folder (see intruder.study and verified_drags)."""
    rows = []
    for folder in verified_drags(root, log):
        meta = read_json(folder / "meta.json", "; run the study again to redo that run")
        series = read_series(folder / "series.csv")
        summary = read_summary(folder / "drag.txt")
        missing = [k for k in SUMMARY_KEYS if not isinstance(summary.get(k), float)]
        if missing:
            raise RunFileError(
                f"{folder / 'drag.txt'} is missing or lacks {', '.join(missing)}; run "
                "the study again to redo that run"
            )
        fast = read_fast(folder / "fast.csv") if (folder / "fast.csv").exists() else None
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
    return (
        g.mean(numeric_only=True)
        .join(g.std(ddof=1, numeric_only=True).add_suffix("_sd"))
        .join(g.count().add_suffix("_n"))
        .join(g.size().rename("n"))
        .reset_index()
    )
