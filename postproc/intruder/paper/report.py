"""Figures and the claims table of a study.

    intruder-report --study runs/ci --out runs/ci/report
    intruder-report --archive results/study/paper --out results/study/paper/report \
        [--calibration results/study/calibration] [--figure5 results/study/figure5]

A source is a study folder (run folders), its compact archive (no run folder needed) or
its study file (intruder-study export);
--calibration and --figure5 take either too. Writes fig6_cases, fig7_froude_solid_fraction,
fig8_maxima, fig9_work (PNG and PDF), fig3_calibration (with --calibration), measures.csv
(one row per drag), aggregate.csv (mean, sd and n over packings per case), claims.md (every
statement of the paper, its rule and verdict, with the tally), claims.csv (the same table
for programs: key, section, statement, rule, value, sd, n, verdict, spread) and sensitivity.md
(the same statements under the readings of F_intr and Eq. 7 that are not the chosen ones).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from . import analysis, claims, evidence, figures
from .. import add_version_option, plotstyle
from ..files import RunFileError, WriteError, read_series, write_error
from ..paths import case_folder, packing_folder
from .. import archive as compact

REPRESENTATIVE = [(1000, 0.25), (100000, 0.25), (1000, 32)]  # the paper's Fig. 6 cases


def main(argv=None) -> int:
    try:
        return _main(argv)
    except WriteError as e:  # a figure or table that cannot be written (a full disk)
        print(f"intruder.paper.report: {e}", file=sys.stderr)
        return 1
    except RunFileError as e:
        print(f"intruder.paper.report: {e}", file=sys.stderr)
        return 2


def per_case(n) -> str:
    """'4 packings' or '3-4 packings' from the per-case packing counts."""
    lo, hi = int(n.min()), int(n.max())
    return f"{lo} packing{'s' if lo != 1 else ''}" if lo == hi else f"{lo}-{hi} packings"


def _studyfile_series(path: Path, k: float, v: float, packing: int = 0) -> pd.DataFrame:
    """A drag's series from a study file (its series_* variables, the rows it has)."""
    from .. import studyfile

    ds = studyfile.open_dataset(path)
    run = ds.sel(packing=packing, K=k, V=v)
    cols = {
        name[len("series_") :]: run[name].to_numpy()
        for name in ds.data_vars
        if name.startswith("series_")
    }
    df = pd.DataFrame(cols)
    return df.dropna(subset=["time_s"]).reset_index(drop=True)


def _first_series(source: Path) -> pd.DataFrame:
    """The series of the first drag (packing 0's) of a study folder or archive."""
    if evidence.is_study(source):
        found = sorted(Path(source).glob("k*_v*/p*/series.csv"))
        if not found:
            raise RunFileError(f"{source}: no finished drag with a series.csv")
        return read_series(found[0])
    keys = sorted(k for k in compact.keys(source) if not k.startswith("packings/"))
    if not keys:
        raise RunFileError(f"{source}: no archived drag")
    return compact.load(source, keys[0])["series"]


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="intruder-report", description=__doc__.splitlines()[0], epilog="docs/study.md"
    )
    add_version_option(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--study", type=Path, help="a study folder (run folders with series.csv)")
    src.add_argument("--archive", type=Path, help="a study's compact results (intruder.archive)")
    src.add_argument(
        "--studyfile",
        type=Path,
        help="a study file (intruder-study export, NetCDF): its drags' measures",
    )
    p.add_argument("--prefix", default="", help="with --archive: only runs whose key starts so")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="folder for the figures (PNG at 300 dpi and PDF), claims.md and measures.csv",
    )
    p.add_argument(
        "--calibration",
        type=Path,
        help="the calibration drags: a study folder or archive (e.g. of the calibration profile)",
    )
    p.add_argument(
        "--also",
        type=Path,
        action="append",
        default=[],
        help="more drags of the same packings (a study folder or archive, e.g. the stiff "
        "profile's k = 1000 kN/m), added to the statements' cases (repeatable)",
    )
    p.add_argument(
        "--figure5",
        type=Path,
        help="the Fig. 5 drags (8 m/s, 1 kN/m with chain dumps): a study folder or archive",
    )
    a = p.parse_args(argv)
    try:
        return _report(a)
    except OSError as e:
        raise write_error(e, e.filename or f"{a.out}/ (a figure or table)") from None


def _report(a) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plotstyle.use_style()

    try:
        a.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunFileError(f"--out {a.out}: cannot be made a folder ({e.strerror})") from None
    if not os.access(a.out, os.W_OK):
        raise RunFileError(f"--out {a.out}: not writable")
    if a.study and not a.study.is_dir():
        raise RunFileError(f"--study {a.study}: no such study folder")
    if a.archive and not a.archive.is_dir():
        raise RunFileError(f"--archive {a.archive}: no such folder of compact results")
    for name in ("calibration", "figure5"):
        path = getattr(a, name)
        if path is not None and not path.is_dir():
            raise RunFileError(f"--{name} {path}: no such study folder or archive")
    if a.studyfile and not a.studyfile.is_file():
        raise RunFileError(f"--studyfile {a.studyfile}: no such file")
    source = a.study or a.archive or a.studyfile
    for path in a.also:
        if not path.exists():
            raise RunFileError(f"--also {path}: no such study folder or archive")
    note = lambda text: print(f"intruder.paper.report: {text}", file=sys.stderr)  # noqa: E731
    ev, measures = evidence.evidence(
        source,
        a.calibration,
        a.figure5,
        a.prefix,
        kind="study" if a.study else "archive" if a.archive else "studyfile",
        also=a.also,
        log=note,
    )
    agg = analysis.aggregate(measures)
    measures.to_csv(a.out / "measures.csv", index=False)
    agg.to_csv(a.out / "aggregate.csv", index=False)

    for name, draw in (
        ("fig7_froude_solid_fraction", figures.fig7),
        ("fig8_maxima", figures.fig8),
        ("fig9_work", figures.fig9),
    ):
        fig, axes = plt.subplots(1, 2, figsize=plotstyle.size("double", 0.4), layout="constrained")
        draw(axes, agg)
        plotstyle.panel_letters(axes)
        plotstyle.save(fig, a.out / name)
        plt.close(fig)

    # Fig. 6: representative cases of packing 0 (of the drags the study verified)
    first = measures[measures["packing"] == packing_folder(0)]
    present = [(k, v) for k, v in REPRESENTATIVE if ((first["K"] == k) & (first["V"] == v)).any()]
    if not present and not first.empty:  # a reduced study: its extreme cases instead
        ks, vs = sorted(first["K"].unique()), sorted(first["V"].unique())
        present = [
            (k, v)
            for k, v in dict.fromkeys([(ks[0], vs[0]), (ks[-1], vs[0]), (ks[0], vs[-1])])
            if ((first["K"] == k) & (first["V"] == v)).any()
        ]
    if present:
        fig = plt.figure(figsize=(plotstyle.DOUBLE, 6.8), layout="constrained")
        panels, strip = fig.subfigures(2, 1, height_ratios=[1, 0.07])
        columns = panels.subfigures(1, len(present), squeeze=False)[0]
        axes = np.array([col.subplots(3, 1) for col in columns]).T  # axes[row, case]
        for col, (k, v) in enumerate(present):
            key = f"{a.prefix}{case_folder(k, v)}/{packing_folder(0)}"
            series = (
                read_series(a.study / key / "series.csv")
                if a.study
                else compact.load(a.archive, key)["series"]
                if a.archive
                else _studyfile_series(a.studyfile, k, v)
            )
            figures.fig6_case(axes[:, col], series)
            columns[col].suptitle(
                f"{v:g} m/s, {k / 1000:g} kN/m (packing 0)", fontsize=plotstyle.FONT_PT
            )
        figures.fig6_legend(strip, axes)
        plotstyle.panel_letters(axes.T)  # down each case's column: (a)-(c) the first case
        plotstyle.save(fig, a.out / "fig6_cases")
        plt.close(fig)
    else:
        note("no drag of packing p00 finished: fig6_cases (packing 0) is not drawn")

    if a.calibration is not None:
        cal_series = _first_series(a.calibration)
        fig, axes = plt.subplots(
            2, 1, figsize=plotstyle.size("single", 1.05), sharex=True, layout="constrained"
        )
        figures.fig3_trace(axes, cal_series)
        plotstyle.panel_letters(axes)
        plotstyle.save(fig, a.out / "fig3_calibration")
        plt.close(fig)

    table = claims.evaluate(ev)
    sens = claims.evaluate(ev, claims.SENSITIVITY)
    what = f"`{source.name}{'/' + a.prefix if a.prefix else ''}`"
    (a.out / "claims.md").write_text(
        f"# The paper's statements against the study {what}\n\n"
        f"{len(measures)} drags, {per_case(agg['n'])} per case"
        + (f"; {len(ev.calibration)} calibration drags" if ev.calibration is not None else "")
        + (f"; {len(ev.figure5)} Fig. 5 drags" if ev.figure5 is not None else "")
        + ". Values: the measure on the means over packings ± its sd over packings (n packings).\n"
        "Each statement once; one reading per quantity (F_intr: Eq. 4; Eq. 7: the energy reading); "
        "rules and what would make each fail: docs/claims.md.\n\n"
        + claims.summary(table)
        + "\n\n"
        + claims.to_markdown(table)
    )
    # the same table for other programs (intruder.paper.beds compares studies by it)
    table[claims.CSV_COLUMNS].to_csv(a.out / "claims.csv", index=False)
    (a.out / "sensitivity.md").write_text(
        f"# The statements on F_intr and the work under the other readings, study {what}\n\n"
        "Not part of the tally (claims.md): the readings of F_intr and of Eq. 7 that were not "
        "chosen (docs/claims.md), with the same rules.\n\n"
        + claims.to_markdown(sens, sensitivity=True)
    )
    print(
        f"wrote {a.out}: {len(measures)} drags, {len(table)} statements ({claims.summary(table)})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
