"""A run's files: reading them (summaries, series, JSON) with errors that name the file, writing
JSON atomically, checksums, and the errors of a file that cannot be written.

A file the runner cannot write (a full disk, a folder made read-only) raises
:class:`WriteError` naming it; one it cannot read raises :class:`RunFileError` naming it and
saying what to do.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import threading
from pathlib import Path

from .schema import INTRUDER_VX, INTRUDER_X, TENSION, TENSION_TRACE, TIME


def read_summary(path: Path) -> dict:
    """NAME = VALUE lines (settle.txt, drag.txt) as a dict of floats where possible."""
    out = {}
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        if "=" not in line:
            continue
        key, value = (s.strip() for s in line.split("=", 1))
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def write_json_atomic(path: Path, data: dict) -> None:
    """Write `data` to `path` so that a reader sees the old file or the new one, never a part.
    The temporary file's name is the writer's own (process and thread), so two writers of one
    path (two diagnoses sharing a cache write its setup.json) do not rename each other's."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with open(tmp, "w") as f:
            json.dump(data, f, indent=2, sort_keys=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise write_error(e, str(path)) from None


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def changed_output(folder: Path, digests: dict) -> str | None:
    """None when every file of `digests` (name -> SHA-256, a study manifest's entry) in
    `folder` still has its checksum; else the first that is missing or changed, and how."""
    for name, digest in digests.items():
        try:
            if not isinstance(digest, str) or sha256(Path(folder) / name) != digest:
                return f"{name} changed after the run (its checksum is not the manifest's)"
        except OSError:
            return f"{name} is missing or unreadable"
    return None


class RunFileError(RuntimeError):
    """A run's or a study's file is unreadable; the message names it and says what to do."""


#: errors of a whole file system: every further write there fails too
DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)


class WriteError(RunFileError):
    """A file the runner writes cannot be written (`errno` of the OSError): the message
    names the file and says what to do; nothing half-written is kept."""

    def __init__(self, message: str, errno_: int | None = None):
        super().__init__(message)
        self.errno = errno_

    @property
    def disk_wide(self) -> bool:
        """A full or read-only file system, where every further write fails too."""
        return self.errno in DISK_ERRNOS


def write_error(e: OSError, what: str = "") -> WriteError:
    """A WriteError from the OSError `e` of writing a file: its name, why, what to do."""
    name = what or e.filename or "a file"
    hint = {
        errno.ENOSPC: "the file system is full: free space",
        errno.EDQUOT: "the disk quota is used up: free space",
        errno.EROFS: "the file system is read-only",
        errno.EACCES: "no permission to write there: make the folder writable",
    }.get(e.errno, "fix that")
    return WriteError(
        f"cannot write {name} ({e.strerror or e}): {hint}, then run again "
        "(what finished is kept, the rest resumes)",
        e.errno,
    )


def read_json(path: Path, what: str = "") -> dict:
    """A JSON object from `path`, or RunFileError naming the file (truncated, corrupt, not an object)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunFileError(f"{path} is unreadable ({e.__class__.__name__}: {e}){what}") from None
    if not isinstance(data, dict):
        raise RunFileError(f"{path} does not hold a JSON object{what}")
    return data


def _read_csv(path: Path, why: str = ""):
    """`path` read by pandas, or RunFileError naming it (missing: the run did not finish;
    unreadable: `why` follows the advice to run the study again)."""
    import pandas as pd

    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        raise RunFileError(
            f"{path} is missing: the run did not finish; run the study again to redo it"
        ) from None
    except Exception as e:  # pandas raises several kinds
        raise RunFileError(
            f"{path} is unreadable ({e.__class__.__name__}: {e}); run the study again to redo it"
            + why
        ) from None


def read_series(path: Path):
    """A run's series.csv as a DataFrame, or RunFileError naming the file."""
    import numpy as np

    path = Path(path)
    df = _read_csv(path, " (a changed output no longer counts as finished)")
    missing = [c for c in TENSION_TRACE if c not in df.columns]
    if missing:
        raise RunFileError(
            f"{path} has no column(s) {', '.join(missing)}: it is not a drag's series; "
            "run the study again to redo it (a changed output no longer counts as finished)"
        )
    if df.empty or df.isna().any().any():
        raise RunFileError(
            f"{path} is truncated or has empty values; run the study again to redo it "
            "(a changed output no longer counts as finished)"
        )
    numeric = df.select_dtypes("number")
    if len(numeric.columns) < len(df.columns):
        bad = [c for c in df.columns if c not in numeric.columns]
        raise RunFileError(
            f"{path}: column {bad[0]} is not numeric; run the study again to redo it"
        )
    infinite = numeric.columns[~np.isfinite(numeric.to_numpy()).all(axis=0)]
    if len(infinite):
        row = int(np.flatnonzero(~np.isfinite(df[infinite[0]].to_numpy()))[0])
        raise RunFileError(
            f"{path}: column {infinite[0]} holds {df[infinite[0]].iloc[row]} at row {row + 2}: "
            "a run that went unstable, or an edited file; run the study again to redo it"
        )
    return df


def read_fast(path: Path):
    """A run's fast.csv (the spring's channels at the events' rate) as a DataFrame, or
    RunFileError naming the file."""

    path = Path(path)
    df = _read_csv(path)
    need = (TIME, INTRUDER_X, INTRUDER_VX, TENSION)
    missing = [c for c in need if c not in df.columns]
    if missing or df.empty or df.isna().any().any():
        raise RunFileError(
            f"{path} is truncated or lacks column(s) {', '.join(missing) or '(none)'}; "
            "run the study again to redo it"
        )
    return df


def free_bytes(folder: Path) -> int | None:
    """The bytes free for this user on the file system of `folder` (None if unknown)."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def ends_whole(path: Path) -> bool:
    """The file ends with a newline (its last row was written whole)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return False
            f.seek(-1, os.SEEK_END)
            return f.read(1) == b"\n"
    except OSError:
        return False
