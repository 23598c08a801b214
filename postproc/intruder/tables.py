"""The one writer of the Markdown tables the package writes (claims tables, cost tables,
reports): the tabulate library behind pandas' ``DataFrame.to_markdown``, "pipe" format.

    from intruder.tables import markdown
    markdown(df)                         # every column, no index, numbers as `floatfmt`
    markdown(pivot, index="K \\\\ V")     # a pivot table: its index becomes the first column
    markdown(rows, columns=["a", "b"])   # rows as lists of cells under these headers

Text cells are written as they are (format numbers into strings first for per-column
formats: "4.10" stays "4.10"), numbers with `floatfmt`; a ``|`` inside a cell is escaped
so it cannot split the cell.
"""
from __future__ import annotations

import pandas as pd
from tabulate import tabulate


def markdown(
    table: pd.DataFrame | list[dict] | list[list],
    index: str | None = None,
    floatfmt: str = "g",
    columns: list[str] | None = None,
) -> str:
    """`table` as a Markdown pipe table ending in a newline. With `index`, the
    DataFrame's index is the first column, headed `index`; without, it is left out.
    `columns` heads a table given as rows of cells (lists). A table without rows gives
    the header and the separator line."""
    df = pd.DataFrame(table, columns=columns)
    if index is not None:
        df = df.rename_axis(index).reset_index()
    df.columns = [_escape(str(c)) for c in df.columns]
    text = [i for i, t in enumerate(df.dtypes) if t == object]
    df = df.apply(lambda col: col.map(_escape) if col.dtype == object else col)
    # what DataFrame.to_markdown does, row by row so that an integer column stays integer
    # in a row of floats; text cells stay as written ("4.10" is not re-read as 4.1)
    rows = [list(r) for r in df.itertuples(index=False, name=None)]
    # (tabulate's per-column disable_numparse fails on a table without rows: nothing to parse)
    return (
        tabulate(
            rows,
            headers=list(df.columns),
            tablefmt="pipe",
            floatfmt=floatfmt,
            disable_numparse=(text or False) if rows else True,
        )
        + "\n"
    )


def _escape(cell):
    return cell.replace("|", "\\|") if isinstance(cell, str) else cell
