"""The one writer of the Markdown tables the package writes (claims tables, cost tables,
reports): pandas' ``DataFrame.to_markdown`` (tabulate's GitHub "pipe" format).

    from intruder.tables import markdown
    markdown(df)                         # every column, no index, numbers as `floatfmt`
    markdown(pivot, index="K \\\\ V")     # a pivot table: its index becomes the first column

Cells are written as they are (format numbers into strings first for per-column
formats); a ``|`` inside a cell is escaped so it cannot split the cell.
"""
from __future__ import annotations

import pandas as pd


def markdown(table: pd.DataFrame | list[dict], index: str | None = None, floatfmt: str = "g") -> str:
    """`table` as a Markdown pipe table ending in a newline. With `index`, the
    DataFrame's index is the first column, headed `index`; without, it is left out."""
    df = pd.DataFrame(table)
    if index is not None:
        df = df.rename_axis(index).reset_index()
    df.columns = [_escape(str(c)) for c in df.columns]
    df = df.apply(lambda col: col.map(_escape) if col.dtype == object else col)
    return df.to_markdown(index=False, tablefmt="pipe", floatfmt=floatfmt) + "\n"


def _escape(cell):
    return cell.replace("|", "\\|") if isinstance(cell, str) else cell
