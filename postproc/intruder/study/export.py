"""``intruder-study export``: a study folder or a compact archive as one NetCDF file.

    intruder-study export --study runs/ci [--out runs/ci/study.nc]
    intruder-study export --archive results/study/laptop4 --out laptop4.nc

The finished drags (those the manifest lists with their checksums, or every drag record of
the archive) with their measures (as the archive computes them: ``archive.record``,
``archive.measures_row``), downsampled series and events go into one file written by
:mod:`intruder.studyfile` (its docstring describes the file); ``intruder.studyfile.measures``
reads the measures table back.
"""
from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

from .. import archive, studyfile

_KEY = re.compile(r"^k([^_/]+)_v([^_/]+)/p(\d+)$")


class ExportError(ValueError):
    """The source cannot be exported; the message names it and says what to do."""


def _case(key: str, where: str) -> tuple[int, float, float]:
    m = _KEY.match(key)
    if not m:
        raise ExportError(
            f"{where}: run {key!r} is not k<K>_v<V>/pNN: give the folder that holds "
            "the case folders (e.g. --archive results/study/reconcile/d25)"
        )
    return int(m.group(3)), float(m.group(1)), float(m.group(2))


def _record(rec: dict, key: str, where: str) -> dict:
    p, k, v = _case(key, where)
    return {
        "packing": p,
        "K": k,
        "V": v,
        "row": archive.measures_row({**rec, "key": key}),
        "series": rec["series"],
        "sticks": rec.get("sticks"),
        "peaks": rec.get("peaks"),
        "summary": rec.get("summary", {}),
        "meta": rec["meta"],
    }


def archive_records(folder: Path) -> list[dict]:
    """The drags of a compact archive (intruder.archive), in key order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ExportError(f"--archive {folder}: no such folder")
    out = []
    for key in sorted(archive.keys(folder)):
        rec = archive.load(folder, key)
        if rec["meta"].get("stage") == "drag":
            out.append(_record(rec, key, f"--archive {folder}"))
    if not out:
        raise ExportError(f"--archive {folder}: no archived drag there (*/pNN.json.gz)")
    return out


def study_records(study) -> list[dict]:
    """The finished drags of a study folder (intruder.study.runner.Study), in key order."""
    from .runner import expand

    manifest = study.manifest()
    done = sorted(
        (r.key, r)
        for r in expand(study.programme)
        if not r.is_settle and study.is_done(r, manifest)
    )
    return [
        _record(
            archive.record(study.root / key, key, {"packing": r.packing}),
            key,
            f"--study {study.root}",
        )
        for key, r in done
    ]


def export(
    out: Path, study=None, archive_dir: Path | None = None, argv: list[str] | None = None
) -> Path:
    """Write the study file of `study` (a Study) or of the archive `archive_dir` to `out`."""
    if study is not None:
        records = study_records(study)
        if not records:
            raise ExportError(f"--study {study.root}: no finished drag yet (intruder-study status)")
        prog = study.programme
        coords = (
            list(range(prog["packings"])),
            sorted(map(float, prog["stiffnesses"])),
            sorted(map(float, prog["rates"])),
        )
        source = {
            "source_kind": "study folder",
            "source_path": str(study.root),
            "programme": json.dumps(prog, sort_keys=True),
        }
    else:
        records = archive_records(archive_dir)
        coords = tuple(sorted({r[c] for r in records}) for c in ("packing", "K", "V"))
        source = {
            "source_kind": "compact archive (intruder.archive)",
            "source_path": str(Path(archive_dir).resolve()),
        }
    command = " ".join(["intruder-study"] + list(argv if argv is not None else sys.argv[1:]))
    source["history"] = f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}: {command}"
    # an archive's series hold 6 significant digits (archive._csv): float32 keeps them exactly
    return studyfile.write(
        records, out, *coords, source, series_dtype="float64" if study is not None else "float32"
    )
