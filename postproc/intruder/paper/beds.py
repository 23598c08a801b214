"""Which statements of the paper each study reproduces: the claims tables of several reports
side by side (each report's claims.csv, written by intruder-report).

    python -m intruder.paper.beds --report "stated bed=results/study/paper/report" \\
        --report "paper's bed=results/study/paperbed/report" --out results/study/beds.md

One row per statement (in the claims table's order), one column per report: its verdict, and
the value ± sd (n) it rests on; then a tally per report and the statements whose verdict
differs between the reports.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import pandas as pd

from .. import add_version_option
from ..tables import markdown
from . import claims

SHORT = {
    claims.REPRODUCED: "yes",
    claims.PARTLY: "partly",
    claims.NOT_REPRODUCED: "no",
    claims.NOT_TESTED: "not tested",
    claims.CANNOT: "cannot",
}


class BedsError(ValueError):
    """A report that cannot be compared: the message names it."""


def read_report(folder: Path) -> pd.DataFrame:
    """The claims.csv of report `folder`, checked: every column of claims.CSV_COLUMNS, one row
    per statement key."""
    path = Path(folder) / "claims.csv"
    if not path.is_file():
        raise BedsError(f"{folder}: no claims.csv (make the report with intruder-report)")
    try:
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise BedsError(f"{path}: not a claims table ({e})") from None
    missing = [c for c in claims.CSV_COLUMNS if c not in table.columns]
    if missing:
        raise BedsError(f"{path}: lacks the column(s) {', '.join(missing)}")
    if table["key"].duplicated().any():
        raise BedsError(
            f"{path}: statement {table['key'][table['key'].duplicated()].iloc[0]} twice"
        )
    unknown = set(table["verdict"]) - set(SHORT)
    if unknown:
        raise BedsError(f"{path}: unknown verdict(s) {', '.join(sorted(map(str, unknown)))}")
    return table


def _cell(row) -> str:
    verdict = SHORT[row["verdict"]]
    if verdict in ("not tested", "cannot") or not math.isfinite(row["value"]):
        return verdict
    sd = f" ± {row['sd']:.2g}" if math.isfinite(row["sd"]) and row["n"] > 1 else ""
    return f"{verdict} ({row['value']:.3g}{sd}, n = {int(row['n'])})"


def compare(reports: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per statement of the first report (the claims table's order), a column per
    report (its verdict and value), and whether the verdicts differ."""
    names = list(reports)
    first = reports[names[0]]
    out = first[["key", "section", "statement"]].copy()
    for name in names:
        t = reports[name].set_index("key")
        absent = set(first["key"]) - set(t.index)
        if absent:
            raise BedsError(
                f"report {name!r} lacks statement(s) {', '.join(sorted(absent))}: "
                "reports of different versions of the claims table"
            )
        out[name] = [_cell(t.loc[k]) for k in first["key"]]
        out[f"_{name}"] = [t.loc[k, "verdict"] for k in first["key"]]
    out["differs"] = out[[f"_{n}" for n in names]].nunique(axis=1) > 1
    return out


def to_markdown(table: pd.DataFrame, reports: dict[str, pd.DataFrame], sources: dict) -> str:
    names = list(reports)
    tallies = pd.DataFrame(
        [{"report": n, "source": str(sources[n]), **claims.tally(reports[n])} for n in names]
    )
    diff = table[table["differs"]]
    lines = [
        "# The paper's statements, study against study",
        "",
        "Made by `python -m intruder.paper.beds "
        + " ".join(f'--report "{n}={sources[n]}"' for n in names)
        + " --out ...`",
        "from each report's claims.csv (intruder-report). Verdicts: yes (reproduced), partly, no "
        "(not reproduced), not tested, cannot (be checked); the value ± its sd over packings "
        "(n packings) the rule was applied to (docs/claims.md).",
        "",
        "## Tally",
        "",
        markdown(tallies),
        "",
        f"## Statements whose verdict differs ({len(diff)} of {len(table)})",
        "",
        markdown(diff[["section", "statement", *names]]) if len(diff) else "none",
        "",
        "## Every statement",
        "",
        markdown(table[["section", "statement", *names]]),
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m intruder.paper.beds", description=__doc__.splitlines()[0]
    )
    add_version_option(p)
    p.add_argument(
        "--report",
        action="append",
        required=True,
        metavar="NAME=FOLDER",
        help="a report folder (intruder-report --out) and its column's name; give two or more",
    )
    p.add_argument("--out", type=Path, required=True, help="the Markdown file to write")
    a = p.parse_args(argv)
    try:
        sources = {}
        for item in a.report:
            name, sep, folder = item.partition("=")
            if not sep or not name.strip() or not folder.strip():
                raise BedsError(f"--report {item!r}: expected NAME=FOLDER")
            if name in sources:
                raise BedsError(f"--report {name}: given twice")
            sources[name.strip()] = Path(folder.strip())
        if len(sources) < 2:
            raise BedsError("--report: give two or more reports to compare")
        if a.out.is_dir():
            raise BedsError(f"--out {a.out}: is a folder; give a file name")
        reports = {n: read_report(f) for n, f in sources.items()}
        table = compare(reports)
        text = to_markdown(table, reports, sources)
        try:
            a.out.write_text(text)
        except OSError as e:
            raise BedsError(f"--out {a.out}: cannot be written ({e.strerror or e})") from None
    except BedsError as e:
        print(f"intruder.paper.beds: {e}", file=sys.stderr)
        return 2
    print(
        f"wrote {a.out}: {len(table)} statements, {int(table['differs'].sum())} with verdicts that differ"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
