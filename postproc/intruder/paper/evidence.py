"""What a study gives the claims and figures (:class:`intruder.paper.claims.Evidence`), read
from a study folder (run folders) or from its compact archive (intruder.archive).

    drags, packings = load(Path("results/study/paper"))            # an archive
    drags, packings = load(Path("runs/ci"))                         # a study folder
    ev = evidence(Path("results/study/paper"), calibration=Path("results/study/calibration"))
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from . import analysis
from .claims import Evidence
from .. import archive as compact
from ..files import RunFileError, read_json, read_summary

#: archive columns that describe a run, not measure it
_NOT_MEASURES = ("key", "ranks", "core_h", "wall_time_s")


def is_study(folder: Path) -> bool:
    return (Path(folder) / "study.json").is_file()


def _packings_of_study(folder: Path) -> pd.DataFrame:
    rows = []
    for meta_path in sorted(Path(folder).glob("packings/p*/meta.json")):
        meta = read_json(meta_path, "; run the study again to redo that settle")
        if meta.get("status") == "ok":
            rows.append(
                {**read_summary(meta_path.parent / "settle.txt"), "packing": meta_path.parent.name}
            )
    return pd.DataFrame(rows)


def _packings_of_archive(folder: Path, prefix: str = "") -> pd.DataFrame:
    rows = []
    for key in sorted(compact.keys(folder)):
        if key.startswith(prefix + "packings/") or (not prefix and key.startswith("packings/")):
            rec = compact.load(folder, key)
            rows.append({**rec.get("summary", {}), "packing": key.rsplit("/", 1)[-1]})
    return pd.DataFrame(rows)


def load(
    source: Path, prefix: str = "", kind: str | None = None, log=None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(one row per finished drag, one row per settled packing) of a study folder (`kind`
    "study"), an archive ("archive") or a study file ("studyfile", intruder-study export:
    no packings); None: a .nc file is a study file, a folder with study.json a study;
    RunFileError when `source` holds no finished drag. A study folder gives only the drags
    its manifest verifies (analysis.verified_drags; `log` is told which it left out)."""
    source = Path(source)
    if kind == "studyfile" or (kind is None and source.suffix == ".nc" and source.is_file()):
        from .. import studyfile

        try:
            drags = studyfile.measures(source)
        except (OSError, ValueError, KeyError) as e:
            raise RunFileError(
                f"{source}: not a study file ({e.__class__.__name__}: {e})"
            ) from None
        drags = drags.drop(
            columns=[c for c in drags.columns if c.startswith("x_") or c in _NOT_MEASURES],
            errors="ignore",
        )
        return drags, pd.DataFrame()
    if not source.is_dir():
        raise RunFileError(f"{source}: no such study folder or archive")
    if kind == "study" or (kind is None and is_study(source)):
        drags, packings = analysis.study_measures(source, log), _packings_of_study(source)
    else:
        drags = compact.study_measures(source, prefix)
        packings = _packings_of_archive(source, prefix)
        drags = drags.drop(
            columns=[c for c in drags.columns if c.startswith("x_") or c in _NOT_MEASURES],
            errors="ignore",
        )
    if drags.empty:
        raise RunFileError(
            f"{source}: no finished drag (a study folder holds study.json; "
            "an archive holds <case>/pNN.json.gz)"
        )
    return drags, packings


def evidence(
    source: Path,
    calibration: Path | None = None,
    figure5: Path | None = None,
    prefix: str = "",
    kind: str | None = None,
    also=(),
    log=None,
) -> tuple[Evidence, pd.DataFrame]:
    """The Evidence of a study (and its calibration drags and Fig. 5 drags when given), and
    its drags' measures; `kind` as for :func:`load`. `also`: more studies or archives whose
    drags (on the same packings, other cases) join the study's."""
    drags, packings = load(source, prefix, kind, log)
    for extra in also:
        more, _ = load(extra)
        known = set(zip(drags["K"], drags["V"]))
        clash = sorted({kv for kv in zip(more["K"], more["V"]) if kv in known})
        if clash:
            raise RunFileError(
                f"{extra}: its cases {clash[:3]} are the study's own: --also adds other cases"
            )
        drags = pd.concat([drags, more], ignore_index=True)
    cal = cal_packings = fig5 = None
    if calibration is not None:
        cal, cal_packings = load(calibration)
    if figure5 is not None:
        fig5, _ = load(figure5)
    return (
        Evidence(
            drags=drags,
            calibration=cal,
            figure5=fig5,
            packings=packings,
            calibration_packings=cal_packings,
        ),
        drags,
    )
