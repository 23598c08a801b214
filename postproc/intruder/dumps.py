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
    """

    step: int
    box: np.ndarray
    periodic: tuple
    data: pd.DataFrame


def read_frames(path: str | Path) -> list[Frame]:
    """All frames of a text dump file, in file order."""
    lines = Path(path).read_text().splitlines()
    frames = []
    i = 0
    while i < len(lines):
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
        rows = [r.split() for r in lines[i + 9:i + 9 + n]]
        data = pd.DataFrame(np.array(rows, dtype=float).reshape(n, len(columns)), columns=columns)
        frames.append(Frame(step, box, periodic, data))
        i += 9 + n
    return frames


def frame_at(frames: list[Frame], step: int) -> Frame:
    """The frame of a given step (ValueError if there is none)."""
    for f in frames:
        if f.step == step:
            return f
    raise ValueError(f"no frame at step {step}; steps are {[f.step for f in frames]}")
