#!/usr/bin/env python3
"""Size of the one-file study (intruder-study export) against the study it is made from.

    .venv/bin/python benchmarks/studyfile_size.py [--study DIR ...] [--archive DIR ...]
        [--out results/studyfile_size.md]

Each source is exported to a temporary NetCDF file (intruder.study.export); the table gives the
drags, the source's files and bytes (a study folder: its run folders; an archive: its records),
the file's size, and checks that intruder.studyfile.measures gives back the source's table.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import pandas as pd

from intruder import archive, studyfile
from intruder.study import export, runner


def _size(paths) -> tuple[int, int]:
    files = [p for p in paths if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--study", type=Path, action="append", default=[], help="a study folder")
    p.add_argument("--archive", type=Path, action="append", default=[], help="a compact archive")
    p.add_argument("--out", type=Path, help="write the Markdown table here (default: stdout)")
    a = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind, source in [("study folder", s) for s in a.study] + [
            ("archive", s) for s in a.archive
        ]:
            nc = Path(tmp) / "study.nc"
            if kind == "study folder":
                study = runner.Study(source)
                export.export(nc, study=study, argv=["export", "--study", str(source)])
                n, size = _size(
                    f
                    for r in runner.expand(study.programme)
                    if study.is_done(r)
                    for f in (study.root / r.key).rglob("*")
                )
                rows_in = pd.DataFrame([r["row"] for r in export.study_records(study)])
                pd.testing.assert_frame_equal(studyfile.measures(nc), rows_in)
            else:
                export.export(nc, archive_dir=source, argv=["export", "--archive", str(source)])
                n, size = _size(archive.path_for(source, k) for k in archive.keys(source))
                pd.testing.assert_frame_equal(
                    studyfile.measures(nc), archive.study_measures(source)
                )
            drags = len(studyfile.measures(nc))
            rows.append(
                f"| {source} ({kind}) | {drags} | {n} files, {size / 1e6:.2f} MB | "
                f"{nc.stat().st_size / 1e6:.2f} MB | exactly |"
            )
    command = " ".join(
        ["benchmarks/studyfile_size.py"]
        + [f"--study {s}" for s in a.study]
        + [f"--archive {s}" for s in a.archive]
    )
    report = "\n".join(
        [
            "# The one-file study (intruder-study export): its size",
            "",
            f"`.venv/bin/python {command}`",
            "",
            "| source | drags | the source's files | NetCDF file | its measures table given back |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            "A study folder's series are stored as float64 (series.csv's digits), an archive's as float32",
            "(its 6 significant digits); the series are downsampled to 400 rows at most, as in an archive.",
            "",
        ]
    )
    if a.out:
        a.out.write_text(report)
    sys.stdout.write(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
