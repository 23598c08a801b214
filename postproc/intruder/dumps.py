"""Reading LIGGGHTS/LAMMPS text dump files.

Both ``dump custom`` (``ITEM: ATOMS ...``) and ``dump local``
(``ITEM: ENTRIES ...``) files are sequences of frames::

    ITEM: TIMESTEP
    <step>
    ITEM: NUMBER OF ATOMS | NUMBER OF ENTRIES
    <n>
    ITEM: BOX BOUNDS <flags>
    <lo> <hi>   (three lines)
    ITEM: ATOMS <col> ... | ITEM: ENTRIES <col> ...
    <n rows>
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd


@dataclass
class Frame:
    """One frame of a dump.

    Attributes:
        step: the timestep.
        box: array of shape (3, 2), [lo, hi] per dimension.
        periodic: tuple of three bools (from the BOX BOUNDS flags 'pp').
        data: one row per atom / entry, columns named as in the dump.
        kind: "ATOMS" (dump custom) or "ENTRIES" (dump local).
    """

    step: int
    box: np.ndarray
    periodic: tuple
    data: pd.DataFrame
    kind: str = "ATOMS"  # ATOMS (dump custom) or ENTRIES (dump local)


def read_frames(path: str | Path) -> list[Frame]:
    """All frames of a text dump file, in file order. ValueError naming the file and the line
    where it is not a dump (not text, a frame cut short, a value that is not a number)."""
    try:
        lines = Path(path).read_text().splitlines()
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a text dump (byte {e.start} is not UTF-8 text)") from None
    if not lines:
        raise ValueError(f"{path}: empty, not a dump")
    frames = []
    i = 0
    while i < len(lines):
        try:
            frame, i = _frame(lines, i, path)
        except (IndexError, ValueError) as e:
            if str(e).startswith(str(path)):
                raise
            raise ValueError(
                f"{path}: the frame from line {i + 1} is cut short or malformed ({e})"
            ) from None
        frames.append(frame)
    return frames


def _frame(lines: list[str], i: int, path) -> tuple[Frame, int]:
    if not lines[i].startswith("ITEM: TIMESTEP"):
        raise ValueError(f"{path}: line {i + 1}: expected 'ITEM: TIMESTEP', got {lines[i]!r}")
    step = int(lines[i + 1])
    if not lines[i + 2].startswith("ITEM: NUMBER OF"):
        raise ValueError(f"{path}: line {i + 3}: expected 'ITEM: NUMBER OF ...'")
    n = int(lines[i + 3])
    bounds = lines[i + 4].split()
    flags = bounds[3:6] if len(bounds) >= 6 else ["ff"] * 3
    periodic = tuple(f == "pp" for f in flags)
    box = np.array([[float(v) for v in lines[i + 5 + d].split()[:2]] for d in range(3)])
    header = lines[i + 8].split()
    if header[:2] not in (["ITEM:", "ATOMS"], ["ITEM:", "ENTRIES"]):
        raise ValueError(f"{path}: line {i + 9}: expected 'ITEM: ATOMS' or 'ITEM: ENTRIES'")
    columns = header[2:]
    rows = [r.split() for r in lines[i + 9 : i + 9 + n]]
    if len(rows) < n or any(len(r) != len(columns) for r in rows):
        raise ValueError(
            f"{path}: the frame of step {step} (line {i + 1}) holds fewer rows or values "
            f"than its {n} x {len(columns)}: cut short"
        )
    data = pd.DataFrame(np.array(rows, dtype=float).reshape(n, len(columns)), columns=columns)
    return Frame(step, box, periodic, data, header[1]), i + 9 + n


def frame_at(frames: list[Frame], step: int) -> Frame:
    """The frame of a given step (ValueError if there is none)."""
    for f in frames:
        if f.step == step:
            return f
    raise ValueError(f"no frame at step {step}; steps are {[f.step for f in frames]}")
