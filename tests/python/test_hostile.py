"""Hostile input, as a careless user or a batch system would give it, at the four front doors:
style arguments, the decks, recordings and the study runner (with the diagnosis's arguments).

Every row is one separate process run as a batch job runs it: stdin closed, stdout and stderr
redirected to a file (a terminal would hide a message lost in a buffer). A row passes when the
exit status is the expected one and the file holds the fragment. Rows that must not fail
(status 0) check that the silent acceptance of the audit now says what it does.

Then the runner's concurrency and signals: two runners at once on one study, SIGTERM to a
running study, kill -9 during a drag; each ends with no process left and a study that resumes
with nothing lost and nothing partial accepted.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from intruder.decks import drag_limits
from intruder.files import sha256, write_json_atomic
from intruder.paths import find_driver
from intruder.process import check_run_folder, process_start_time
from intruder.seeds import packing_seeds
from intruder.stage import run_stage
from intruder.study import runner as study

REPO = Path(__file__).resolve().parents[2]
POSTPROC = REPO / "postproc"
DRIVER = find_driver()
INPUTS = REPO / "inputs"
PY = sys.executable

needs_driver = pytest.mark.skipif(not DRIVER.exists(), reason="build/liggghts-intruder not built")

# the smallest useful programme (as test_study): one packing of the CI bed, one K, two rates,
# settled quickly (a looser rest criterion: these tests stop and resume runs, they measure none)
TINY = {
    "setup": "parametric",
    "rates": [1.0, 2.0],
    "stiffnesses": [1000],
    "packings": 1,
    "variables": {**study.SMALL_BED, "x_stop_d": 3, "v_settle": 0.02, "quiet_checks": 2},
}
SMALL_BED = {"setup": "parametric", **study.SMALL_BED}


def batch(cmd: list[str], cwd: Path, log: Path, timeout: float = 120, env: dict | None = None):
    """Run `cmd` as a batch job: no stdin, stdout+stderr into `log`. (exit status, log text)."""
    full_env = dict(
        os.environ,
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        PYTHONPATH=str(POSTPROC),
        **(env or {}),
    )
    with open(log, "wb") as f:
        p = subprocess.Popen(
            cmd,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            stdout=f,
            stderr=subprocess.STDOUT,
            env=full_env,
            start_new_session=True,
        )
        try:
            code = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            code = "timeout"
    return code, log.read_text(errors="replace")


# ------------------------------------------------------------------ the rows


@dataclass
class Row:
    id: str
    door: str  # style | deck | recording | diagnose | study
    input: object  # what the door gets (deck lines, -var dict, CSV text, argv, ...)
    status: int
    fragment: str
    extra: dict = field(default_factory=dict)

    def __str__(self):
        return self.id


def grain_deck(
    lines: list[str],
    boundary: str = "p p f",
    box: float = 0.1,
    run: int = 10,
    gravity: bool = False,
) -> list[str]:
    """One resting 10 mm grain (the intruder, group intr) in a `box` m cube, then `lines`, run."""
    d = [
        "atom_style granular",
        "atom_modify map array",
        f"boundary {boundary}",
        "newton off",
        "communicate single vel yes",
        "units si",
        f"region box block 0 {box} 0 {box} 0 {box} units box",
        "create_box 1 box",
        "neighbor 0.002 bin",
        "neigh_modify delay 0",
        "fix m1 all property/global youngsModulus peratomtype 1e8",
        "fix m2 all property/global poissonsRatio peratomtype 0.3",
        "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
        "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
        "pair_style gran model hertz tangential history",
        "pair_coeff * *",
        "timestep 1e-5",
        f"create_atoms 1 single {box / 2} {box / 2} {box / 2}",
        "set atom 1 diameter 0.01 density 2650",
        "group intr id 1",
        "fix integr all nve/sphere",
    ]
    if gravity:
        d.append("fix grav all gravity 9.81 vector 0 0 -1")
    return d + lines + ([f"run {run}"] if run else [])


SPRING = "fix pull intr virtual/spring "
VS = "ERROR: Fix virtual/spring: "
STYLE_ROWS = [
    Row(f"spring_{i}", "style", grain_deck([SPRING + a]), 1, VS + f)
    for i, (a, f) in enumerate(
        [
            ("k 0 velocity 1", "k must be > 0 (N/m), got '0'"),
            ("k -5 velocity 1", "k must be > 0 (N/m), got '-5'"),
            ("k stiff velocity 1", "k must be a number, got 'stiff'"),
            ("k 1e3x velocity 1", "k must be a number, got '1e3x'"),
            ("k 1e400 velocity 1", "k must be a number, got '1e400'"),
            ("velocity 1", "missing keyword 'k'"),
            ("k 100", "missing keyword 'velocity'"),
            ("k 100 velocity fast", "velocity must be a number (m/s), got 'fast'"),
            ("k 100 velocity nan", "velocity must be a number (m/s), got 'nan'"),
            ("k 100 velocity inf", "velocity must be a number (m/s), got 'inf'"),
            ("k 100 velocity", "keyword 'velocity' needs a value"),
            ("k 100 velocity 1 axis w", "axis must be x, y or z, got 'w'"),
            ("k 100 velocity 1 speed 3", "unknown keyword 'speed'"),
            ("K 100 velocity 1", "unknown keyword 'K'"),
            ("k 100 velocity 1 tether here", "tether must be 'auto' or a position (m), got 'here'"),
            ("k 100 velocity 1 cable maybe", "cable must be yes or no, got 'maybe'"),
            ("k 100 velocity 1 tmax -3", "tmax must be a positive number (N), got '-3'"),
            ("k 100 velocity 1 tmax 0", "tmax must be a positive number (N), got '0'"),
            ("k 100 velocity 1 ramp -0.1", "ramp must be a time >= 0 (s), got '-0.1'"),
            (
                "k 100 velocity 1 guide 0.09 0.05",
                "keyword 'guide' needs three coordinates GX GY GZ (m)",
            ),
            ("k 100 velocity 1 guide 0.09 wall 0.05", "guide y must be a number (m), got 'wall'"),
            ("k 100 velocity 1 guide 0.05 0.05 0.05", "the intruder reached the guide point"),
            ("k 1000 velocity 1 k 5", "keyword 'k' is given twice (k 1000 ... k 5)"),
            ("k 100 velocity 1 velocity 2", "keyword 'velocity' is given twice"),
            ("k 100 velocity 1 cable yes cable no", "keyword 'cable' is given twice"),
            ("k 100 velocity 1 tmax 1e-4", "|T| = "),
        ]
    )
] + [
    Row(
        "spring_empty_group",
        "style",
        grain_deck(["group none id 2", "fix pull none virtual/spring k 1 velocity 1"]),
        1,
        VS + "group 'none' has no atoms",
    ),
]

WORK = "compute w intr intruder/work "
CW = "ERROR: Compute intruder/work: "
STYLE_ROWS += [
    Row(f"work_{i}", "style", grain_deck([SPRING + "k 100 velocity 1", WORK + a]), 1, CW + f)
    for i, (a, f) in enumerate(
        [
            ("", "missing keyword 'spring'"),
            ("spring nope", "no fix with ID 'nope'"),
            ("spring integr", "fix 'integr' is of style 'nve/sphere', not virtual/spring"),
            ("spring pull work total", "work must be energy or literal, got 'total'"),
            ("spring pull audit maybe", "audit must be yes or no, got 'maybe'"),
            ("spring pull every 10", "unknown keyword 'every'"),
            ("spring pull audit yes audit no", "keyword 'audit' is given twice"),
            ("spring pull spring pull", "keyword 'spring' is given twice"),
            ("spring", "keyword 'spring' needs a value"),
        ]
    )
]

CHAINS = "compute c all force/chains "
CC = "ERROR: Compute force/chains: "
STYLE_ROWS += [
    Row(f"chains_{i}", "style", grain_deck([CHAINS + a]), 1, CC + f)
    for i, (a, f) in enumerate(
        [
            ("strong 2", "missing keyword 'intruder'"),
            ("intruder nogroup", "no group 'nogroup'"),
            ("intruder intr strong -1", "strong must be >= 0, got '-1'"),
            ("intruder intr angle 0", "angle must be in (0, 180] degrees, got '0'"),
            ("intruder intr angle 190", "angle must be in (0, 180] degrees, got '190'"),
            ("intruder intr loops 0.5", "loops must be >= 1, got '0.5'"),
            ("intruder intr seed 0", "seed must be > 0, got '0'"),
            ("intruder intr seed 1.5", "seed must be an integer, got '1.5'"),
            ("intruder intr every 0", "every must be >= 1, got '0'"),
            ("intruder intr max_loops -1", "max_loops must be >= 0, got '-1'"),
            ("intruder intr axis q", "axis must be x, y or z, got 'q'"),
            (
                "intruder intr every 10 every 20",
                "keyword 'every' is given twice (every 10 ... every 20)",
            ),
            (
                "intruder intr contacts sometimes",
                "contacts must be recompute or store, got 'sometimes'",
            ),
        ]
    )
] + [
    # contacts recompute needs the pair style's one compute pair/gran/local slot
    Row(
        "chains_pair_local_taken",
        "style",
        grain_deck(["compute pgl all pair/gran/local id force", CHAINS + "intruder intr"]),
        1,
        "ERROR: Compute force/chains (contacts recompute): the granular pair style serves one "
        "compute pair/gran/local and another one holds it; remove that compute",
    ),
    Row(
        "chains_two_recompute",
        "style",
        grain_deck([CHAINS + "intruder intr", "compute c2 all force/chains intruder intr"]),
        1,
        "ERROR: Compute force/chains (contacts recompute): another compute force/chains with contacts "
        "recompute holds the granular pair style's one compute pair/gran/local slot; give this one "
        "contacts store",
    ),
]

WIN = "compute win all intruder/window "
CI = "ERROR: Compute intruder/window: "
STYLE_ROWS += [
    Row(f"window_{i}", "style", grain_deck([WIN + a], gravity=True), 1, CI + f)
    for i, (a, f) in enumerate(
        [
            ("delta 0.01", "missing keyword 'intruder'"),
            ("intruder nope", "no group 'nope'"),
            ("intruder intr delta 0", "delta must be a positive number, got '0'"),
            ("intruder intr width -1", "width must be a positive number, got '-1'"),
            ("intruder intr above abc", "above must be a positive number, got 'abc'"),
            ("intruder intr stress maybe", "stress must be yes or no, got 'maybe'"),
            ("intruder intr axis 3", "axis must be x, y or z, got '3'"),
            ("intruder intr width 6 width 8", "keyword 'width' is given twice"),
        ]
    )
] + [
    # a window wider than the walled box (12 x 10 mm in a 100 mm box) would count empty space
    Row(
        "window_wider_than_walls",
        "style",
        grain_deck(
            [
                "fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
                WIN + "intruder intr delta 0.01 width 12",
                "thermo_style custom step c_win[1]",
            ],
            boundary="f f f",
            gravity=True,
        ),
        1,
        CI
        + "the window (width 12 delta = 0.12 m, centred on the intruder at x = 0.05 m) reaches outside "
        "the walled box (0 .. 0.1 m) in x",
    ),
    Row(
        "window_no_gravity",
        "style",
        grain_deck([WIN + "intruder intr", "thermo_style custom step c_win[1]"]),
        1,
        "needs exactly one fix gravity",
    ),
    # the error command and its path checks
    Row(
        "error_message",
        "style",
        grain_deck(['error "stop here: the deck says so"']),
        1,
        "ERROR: stop here: the deck says so",
    ),
    Row(
        "error_unless_file",
        "style",
        grain_deck(['error unless_file /nonexistent/x.in "no file /nonexistent/x.in"']),
        1,
        "ERROR: no file /nonexistent/x.in",
    ),
    Row(
        "error_unless_dir",
        "style",
        grain_deck(['error unless_dir /nonexistent "no folder /nonexistent"']),
        1,
        "ERROR: no folder /nonexistent",
    ),
    Row(
        "error_unless_file_usage",
        "style",
        grain_deck(["error unless_file"]),
        1,
        "error: usage: error unless_file",
    ),
    Row(
        "error_unless_file_passes",
        "style",
        grain_deck(
            [f'error unless_file {INPUTS}/drag.in "missing"', 'print "checked: drag.in is there"']
        ),
        0,
        "checked: drag.in is there",
    ),
    Row(
        "error_unless_in",
        "style",
        grain_deck(['error unless_in epsd9 "cdt epsd2" "law must be cdt or epsd2"']),
        1,
        "ERROR: law must be cdt or epsd2",
    ),
    Row(
        "error_unless_in_passes",
        "style",
        grain_deck(
            ['error unless_in epsd2 "cdt epsd2" "never said"', 'print "checked: epsd2 is a law"']
        ),
        0,
        "checked: epsd2 is a law",
    ),
    Row(
        "error_unless_in_usage",
        "style",
        grain_deck(['error unless_in epsd2 "cdt epsd2"']),
        1,
        "error: usage: error unless_in VALUE",
    ),
    # LIGGGHTS' own Error::one (one rank, then MPI_Abort): the message reaches the file
    Row(
        "read_restart_missing",
        "style",
        ["atom_style granular", "read_restart /nonexistent.restart"],
        1,
        "ERROR on proc 0: Cannot open restart file /nonexistent.restart",
    ),
    Row(
        "include_missing",
        "style",
        ["print 'before the include'", "include /nonexistent/setup.in"],
        1,
        "Cannot open input script /nonexistent/setup.in",
    ),
    Row(
        "read_restart_missing_2_ranks",
        "style",
        ["atom_style granular", "read_restart /nonexistent.restart"],
        1,
        "Cannot open restart file /nonexistent.restart",
        {"ranks": 2},
    ),
]

# restart: what the command says wins, what it leaves out continues, and the log says which
RESTART_FIRST = grain_deck([SPRING + "k 100 velocity 1 tmax 0.2"], run=10) + [
    "write_restart spring.restart"
]


def restart_deck(fix_args: str, run: int = 10) -> list[str]:
    return [
        "atom_style granular",
        "atom_modify map array",
        "newton off",
        "communicate single vel yes",
        "read_restart spring.restart",
        "fix m1 all property/global youngsModulus peratomtype 1e8",
        "fix m2 all property/global poissonsRatio peratomtype 0.3",
        "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
        "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
        "pair_style gran model hertz tangential history",
        "pair_coeff * *",
        "timestep 1e-5",
        "fix integr all nve/sphere",
        SPRING + fix_args,
        f"run {run}",
    ]


def _version_7(path: Path) -> None:
    """Make the spring's restart record claim version 7 (its first double; then axis 0, k 100, V 1)."""
    import struct

    data = path.read_bytes()
    record = struct.pack("4d", 4.0, 0.0, 100.0, 1.0)
    assert data.count(record) == 1
    path.write_bytes(data.replace(record, struct.pack("4d", 7.0, 0.0, 100.0, 1.0)))


def _older_record(version: float, doubles: int):
    """A patch making the spring's restart record an older one: `version` and only its first
    `doubles` fields (version 3: up to tmax, without the tether3d fields; version 2: without
    tmax), with the record's byte count before it changed to match."""

    def patch(path: Path) -> None:
        import struct

        data = path.read_bytes()
        head = struct.pack("4d", 4.0, 0.0, 100.0, 1.0)
        at = data.index(head)
        (size,) = struct.unpack("i", data[at - 4 : at])
        assert size == 19 * 8, size  # version 4: 19 fields
        record = struct.pack("d", version) + data[at + 8 : at + doubles * 8]
        path.write_bytes(
            data[: at - 4] + struct.pack("i", doubles * 8) + record + data[at + size :]
        )

    return patch


STYLE_ROWS += [
    Row(
        "restart_version3_read",
        "style",
        restart_deck("k 100 velocity 1"),
        0,
        "continues from the restart file: tether 0.0501 m, 0.0001 s elapsed, W_spring",
        {"first": RESTART_FIRST, "patch": _older_record(3.0, 15)},
    ),
    Row(
        "restart_version3_keeps_tmax",
        "style",
        restart_deck("k 100 velocity 1"),
        0,
        ", tmax 0.2 N",
        {"first": RESTART_FIRST, "patch": _older_record(3.0, 15)},
    ),
    Row(
        "restart_version2_has_no_tmax",
        "style",
        restart_deck("k 100 velocity 1"),
        0,
        ", tmax none",
        {"first": RESTART_FIRST, "patch": _older_record(2.0, 14)},
    ),
    Row(
        "restart_tether3d_differs",
        "style",
        restart_deck("k 100 velocity 1 tether3d yes"),
        1,
        "ERROR: Fix virtual/spring: tether3d differs from the restart file",
        {"first": RESTART_FIRST},
    ),
    Row(
        "restart_unknown_version",
        "style",
        restart_deck("k 100 velocity 1"),
        1,
        "ERROR: Fix virtual/spring: restart data of an unknown version 7 (this package reads versions 2, 3 and 4)",
        {"first": RESTART_FIRST, "patch": _version_7},
    ),
    Row(
        "restart_explicit_tether_wins",
        "style",
        restart_deck("k 100 velocity 1 tether 0.07 tmax 10"),
        0,
        "WARNING: Fix virtual/spring: tether 0.07 m given explicitly replaces the restart file's tether",
        {"first": RESTART_FIRST},
    ),
    Row(
        "restart_keeps_tmax",
        "style",
        restart_deck("k 100 velocity 1"),
        0,
        "continues from the restart file: tether 0.0501 m, 0.0001 s elapsed",
        {"first": RESTART_FIRST},
    ),
    Row(
        "restart_says_tmax",
        "style",
        restart_deck("k 100 velocity 1"),
        0,
        ", tmax 0.2 N",
        {"first": RESTART_FIRST},
    ),
    Row(
        "restart_tmax_still_applies",
        "style",
        restart_deck("k 100 velocity 1", run=6000),
        1,
        "exceeds tmax = 0.2 N",
        {"first": RESTART_FIRST},
    ),
]

# the decks, with -var settings (a packing of the small bed is made once for the drag rows)
DECK_ROWS = [
    Row(f"deck_{name}", "deck", (stage, v), 1, f if f.startswith("ERROR") else "ERROR: " + f)
    for name, stage, v, f in [
        (
            "settle_setup",
            "settle",
            {"setup": "wrong"},
            "settle.in: no file {inputs}/setup_wrong.in: setup must be parametric or calibration (got wrong)",
        ),
        (
            "settle_inputs",
            "settle",
            {"inputs": "/nonexistent"},
            "settle.in: no file /nonexistent/setup_parametric.in: setup must be "
            "parametric or calibration (got parametric), "
            "inputs the folder of the decks (got /nonexistent)",
        ),
        (
            "settle_out",
            "settle",
            {"out": "/nonexistent/out"},
            "settle.in: the output folder out = /nonexistent/out does not exist or is not writable",
        ),
        (
            "settle_seed_not_prime",
            "settle",
            {"seed": "10000", **SMALL_BED},
            "settle.in: seed = '10000' must be a whole number and > 10000",
        ),
        (
            "drag_setup",
            "drag",
            {"setup": "calibrated", "packing": "{packing}"},
            "drag.in: no file {inputs}/setup_calibrated.in",
        ),
        (
            "drag_packing",
            "drag",
            {"packing": "/nonexistent/packing.restart"},
            "drag.in: no packing file /nonexistent/packing.restart",
        ),
        ("drag_packing_folder", "drag", {"packing": "{tmp}"}, "drag.in: no packing file"),
        (
            "drag_out",
            "drag",
            {"packing": "{packing}", "out": "/nonexistent/out"},
            "drag.in: the output folder out = /nonexistent/out does not exist",
        ),
        (
            "drag_v_zero",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "V": "0"},
            "drag.in: V = '0' must be > 0",
        ),
        (
            "drag_v_negative",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "V": "-1"},
            "drag.in: V = '-1' must be > 0",
        ),
        (
            "drag_k_zero",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "K": "0"},
            "drag.in: K = '0' must be > 0",
        ),
        (
            "drag_x_stop_behind",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "x_stop_d": "1"},
            "drag.in: x_stop = 0.01 m is not ahead of the intruder",
        ),
        (
            "drag_x_stop_at_start",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "x_stop_d": "0"},
            "drag.in: x_stop = 0 m is not ahead of the intruder",
        ),
        (
            "drag_tmax",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "tmax": "-1"},
            "Fix virtual/spring: tmax must be a positive number (N), got '-1'",
        ),
        (
            "drag_cable",
            "drag",
            {**SMALL_BED, "packing": "{packing}", "cable": "maybe"},
            "Fix virtual/spring: cable must be yes or no, got 'maybe'",
        ),
        (
            "example_deck_k",
            "example",
            {"K": "0"},
            "Fix virtual/spring: k must be > 0 (N/m), got '0'",
        ),
    ]
]

# recordings (intruder-diagnose reads and checks the file before any simulation: status 2)
T = np.arange(0, 1.0, 0.001)
F = np.where(T < 0.2, 0.0, 50.0 * (T - 0.2)) + 0.01 * np.sin(37 * T)


def csv_text(header: str, rows) -> str:
    return header + "\n" + "\n".join(",".join(f"{x:.6g}" for x in r) for r in rows) + "\n"


GOOD = csv_text("time_s,tension_N", zip(T, F))
gap = T.copy()
gap[500:] += 10.0
REC = [
    ("missing", None, "no such file"),
    ("empty", "", "not a readable CSV file"),
    ("folder", "<folder>", "is a folder, not a CSV file"),
    ("binary", b"\x00\x01\x02\xff\xfe" * 200, "not a readable CSV file"),
    ("no_tension", csv_text("time_s,force", zip(T, F)), "missing column(s) tension_N"),
    ("no_time", csv_text("t,tension_N", zip(T, F)), "missing column(s) time_s"),
    ("semicolons", GOOD.replace(",", ";"), "missing column(s) time_s, tension_N"),
    ("header_only", "time_s,tension_N\n", "no samples (a header only); at least 100 are needed"),
    ("text_value", GOOD.replace("\n0.5,", "\n0.5x,", 1), "column time_s is not numeric"),
    (
        "nan",
        csv_text("time_s,tension_N", zip(T, np.where(T == T[300], np.nan, F))),
        "column tension_N has 1 missing or non-finite value(s), first at row 302",
    ),
    ("inf", csv_text("time_s,tension_N", zip(T, np.where(T == T[300], np.inf, F))), "non-finite"),
    ("blank_cell", GOOD.replace("\n0.3,", "\n,", 1), "missing or non-finite"),
    (
        "few",
        csv_text("time_s,tension_N", zip(T[:50], F[:50])),
        "50 samples; at least 100 are needed",
    ),
    (
        "backwards",
        csv_text("time_s,tension_N", zip(T[::-1], F)),
        "time_s does not increase (row 3)",
    ),
    (
        "repeated_time",
        csv_text("time_s,tension_N", zip(np.repeat(T[::2], 2), F)),
        "time_s does not increase",
    ),
    (
        "slow",
        csv_text("time_s,tension_N", zip(np.arange(0, 10, 0.01), np.linspace(0, 5, 1000))),
        "sampled at 100 Hz; at least 200 Hz are needed",
    ),
    (
        "two_tension_columns",
        csv_text("time_s,tension_N,tension_N", zip(T, F, 2 * F)),
        "column(s) tension_N appear more than once",
    ),
    (
        "two_time_columns",
        csv_text("time_s,time_s,tension_N", zip(T, T, F)),
        "column(s) time_s appear more than once",
    ),
    (
        "ten_second_gap",
        csv_text("time_s,tension_N", zip(gap, F)),
        "a gap of 10 s in time_s at row 502",
    ),
]
RECORDING_ROWS = [Row(f"recording_{n}", "recording", text, 2, f) for n, text, f in REC]

# intruder-diagnose's own arguments: exit status 2 before any LIGGGHTS run, naming the argument
DIAGNOSE_ROWS = [
    Row(f"diagnose_{n}", "diagnose", argv, 2, f)
    for n, argv, f in [
        ("jobs_zero", ["--jobs", "0"], "--jobs"),
        ("out_is_a_file", ["--out", "{file}"], "--out"),
        ("out_not_writable", ["--out", "{file}/sub"], "--out"),
        ("set_unknown_name", ["--set", "bogus_name=1"], "bogus_name"),
        ("set_not_a_number", ["--set", "K=stiff"], "K"),
        ("set_without_value", ["--set", "K"], "--set"),
        ("unknown_effect", ["--effects", "magic"], "--effects"),
        ("too_few_seeds", ["--seeds", "1"], "--seeds"),
    ]
]

# the study runner and the report
ST = "intruder.study: "
STUDY_ROWS = [
    Row(f"study_{n}", "study", (setup, argv), status, f)
    for n, setup, argv, status, f in [
        (
            "jobs_zero",
            "ci",
            ["run", "--study", "{s}", "--jobs", "0"],
            2,
            ST + "--jobs must be >= 1, got 0",
        ),
        (
            "jobs_negative",
            "ci",
            ["run", "--study", "{s}", "--jobs", "-2"],
            2,
            ST + "--jobs must be >= 1, got -2",
        ),
        (
            "jobs_text",
            "ci",
            ["run", "--study", "{s}", "--jobs", "many"],
            2,
            "argument --jobs: invalid int value",
        ),
        (
            "ranks_negative",
            "ci",
            ["run", "--study", "{s}", "--ranks", "-3"],
            2,
            ST + "--ranks must be >= 1, got -3",
        ),
        (
            "ranks_zero",
            "ci",
            ["run", "--study", "{s}", "--ranks", "0"],
            2,
            ST + "--ranks must be >= 1, got 0",
        ),
        (
            "slurm_ranks_zero",
            "ci",
            ["slurm", "--study", "{s}", "--ranks", "0"],
            2,
            ST + "--ranks must be >= 1",
        ),
        (
            "packing_out_of_range",
            "ci",
            ["run", "--study", "{s}", "--packing", "5"],
            2,
            ST + "--packing 5: the study has packings 0 .. 0",
        ),
        (
            "unknown_profile",
            None,
            ["run", "--study", "{s}", "--profile", "huge"],
            2,
            "invalid choice: 'huge'",
        ),
        (
            "study_is_a_file",
            "file",
            ["run", "--study", "{s}", "--profile", "ci"],
            2,
            "is a file, not a study folder",
        ),
        (
            "study_under_a_file",
            "file",
            ["run", "--study", "{s}/sub", "--profile", "ci"],
            2,
            "cannot write there",
        ),
        ("status_missing", None, ["status", "--study", "{s}"], 2, "no study there (no study.json)"),
        (
            "run_missing_without_profile",
            None,
            ["run", "--study", "{s}"],
            2,
            "is not a study; give --profile",
        ),
        ("status_of_a_file", "file", ["status", "--study", "{s}"], 2, "no study there"),
        (
            "another_profile",
            "ci",
            ["run", "--study", "{s}", "--profile", "laptop"],
            2,
            "holds a different programme ({s}/study.json, profile ci); leave out --profile",
        ),
        (
            "study_json_corrupt",
            "study.json={oops",
            ["status", "--study", "{s}"],
            2,
            "study.json is unreadable (JSONDecodeError",
        ),
        (
            "study_json_truncated",
            "study.json:truncate",
            ["run", "--study", "{s}"],
            2,
            "study.json is unreadable",
        ),
        (
            "study_json_list",
            "study.json=[1, 2]",
            ["status", "--study", "{s}"],
            2,
            "study.json does not hold a JSON object",
        ),
        (
            "study_json_empty_object",
            "study.json={}",
            ["status", "--study", "{s}"],
            2,
            "no 'setup' in the programme",
        ),
        (
            "manifest_corrupt",
            'manifest.json={"packings/p00": {',
            ["status", "--study", "{s}"],
            2,
            "manifest.json is unreadable",
        ),
        (
            "manifest_truncated_run",
            'manifest.json={"packings/p00": {"status": "ok"',
            ["run", "--study", "{s}"],
            2,
            "manifest.json is unreadable",
        ),
        (
            "manifest_binary",
            "manifest.json=\u0000\u0001",
            ["status", "--study", "{s}"],
            2,
            "manifest.json is unreadable",
        ),
        ("status_ok", "ci", ["status", "--study", "{s}"], 0, "0/5 runs finished"),
        ("report_meta_corrupt", "report:meta", ["report"], 2, "meta.json is unreadable"),
        (
            "report_series_truncated",
            "report:series_truncated",
            ["report"],
            2,
            "series.csv is truncated",
        ),
        ("report_series_missing", "report:series_missing", ["report"], 2, "series.csv is missing"),
        ("report_series_binary", "report:series_binary", ["report"], 2, "series.csv is"),
        (
            "report_out_is_a_file",
            "report:out_file",
            ["report"],
            2,
            "--out {tmp}/a_file: cannot be made a folder",
        ),
        (
            "report_study_missing",
            "report:no_study",
            ["report"],
            2,
            "--study {tmp}/s: no such study folder",
        ),
    ]
]


# ------------------------------------------------------------------ more rows: absurd values

# numbers the package's parser refuses or bounds (common/parse.h), the resolution the timestep
# sets (fix virtual/spring: 10 steps per spring period, 0.1 diameter of tether travel per step)
SUB = "is below the smallest normal double (2.2e-308)"
STYLE_ROWS += [
    Row(f"spring_absurd_{n}", "style", grain_deck([SPRING + a]), 1, VS + f)
    for n, a, f in [
        ("k_hex", "k 0x10 velocity 1", "k must be a number, got '0x10'"),
        ("k_subnormal", "k 1e-320 velocity 1", "k = 1e-320 " + SUB),
        ("k_rounds_to_zero", "k 1e-400 velocity 1", "k must be > 0 (N/m), got '1e-400'"),
        ("k_infinity_word", "k infinity velocity 1", "k must be a number, got 'infinity'"),
        ("k_double_sign", "k +-1 velocity 1", "k must be a number, got '+-1'"),
        ("velocity_hex", "k 100 velocity 0x1", "velocity must be a number (m/s), got '0x1'"),
        ("velocity_subnormal", "k 100 velocity 1e-320", "velocity = 1e-320 " + SUB),
        ("tmax_subnormal", "k 100 velocity 1 tmax 1e-320", "tmax = 1e-320 " + SUB),
        ("ramp_subnormal", "k 100 velocity 1 ramp 1e-320", "ramp = 1e-320 " + SUB),
        (
            "tether_hex",
            "k 100 velocity 1 tether 0x5",
            "tether must be 'auto' or a position (m), got '0x5'",
        ),
        (
            "guide_nan",
            "k 100 velocity 1 guide 0.09 0.05 nan",
            "guide z must be a number (m), got 'nan'",
        ),
        # 1.39 g intruder, dt 1e-5 s: 2 pi sqrt(m/k) = 7.4e-6 s is under one step
        (
            "k_beyond_the_timestep",
            "k 1e9 velocity 1",
            "k = 1e+09 N/m gives the intruder (0.00138754 kg) a period",
        ),
        (
            "velocity_beyond_the_timestep",
            "k 100 velocity 500",
            "velocity 500 m/s moves the tether 0.005 m per timestep of 1e-05 s, 0.5 of the intruder's diameter 0.01 m",
        ),
        (
            "velocity_beyond_backwards",
            "k 100 velocity -500",
            "velocity -500 m/s moves the tether 0.005 m per timestep",
        ),
    ]
]


def _spring_field(index: int, value: float):
    """A patch setting field `index` of the spring's restart record (version 4: 0 version,
    1 axis, 2 k, 3 velocity, 4 cable, 5 tether, 6 elapsed, 7 W_spring, 8 W_puller) to `value`."""

    def patch(path: Path) -> None:
        import struct

        data = bytearray(path.read_bytes())
        head = struct.pack("4d", 4.0, 0.0, 100.0, 1.0)
        at = data.index(head)
        data[at + 8 * index : at + 8 * index + 8] = struct.pack("d", value)
        path.write_bytes(bytes(data))

    return patch


STYLE_ROWS += [
    Row(
        f"restart_{name}_non_finite",
        "style",
        restart_deck("k 100 velocity 1"),
        1,
        f"ERROR: Fix virtual/spring: the restart file's spring state holds {name} = {text}: a run cannot "
        "continue from a non-finite state",
        {"first": RESTART_FIRST, "patch": _spring_field(i, v)},
    )
    for name, i, v, text in [
        ("tether", 5, float("nan"), "nan"),
        ("elapsed", 6, float("inf"), "inf"),
        ("W_puller", 8, float("-inf"), "-inf"),
        ("k", 2, float("nan"), "nan"),
    ]
]

STYLE_ROWS += [
    Row(
        f"window_absurd_{n}",
        "style",
        grain_deck([WIN + a, "thermo_style custom step c_win[1]"], gravity=True),
        1,
        CI + f,
    )
    for n, a, f in [
        ("width_tiny", "intruder intr width 1e-300", "width must be at least 1 (in units of delta"),
        ("width_half", "intruder intr width 0.5", "width must be at least 1"),
        ("width_hex", "intruder intr width 0x6", "width must be a positive number, got '0x6'"),
        (
            "delta_tiny",
            "intruder intr delta 1e-300",
            "the window (width 6 x delta 1e-300 m = 6e-300 m) is narrower than the intruder it is centred on",
        ),
        ("delta_subnormal", "intruder intr delta 1e-320", "delta = 1e-320 " + SUB),
        ("above_subnormal", "intruder intr above 1e-320", "above = 1e-320 " + SUB),
    ]
]
STYLE_ROWS += [
    Row(f"chains_absurd_{n}", "style", grain_deck([CHAINS + a]), 1, CC + f)
    for n, a, f in [
        ("strong_hex", "intruder intr strong 0x1", "strong must be a number, got '0x1'"),
        ("angle_nan", "intruder intr angle nan", "angle must be"),
        ("every_exponent", "intruder intr every 1e3", "every must be an integer, got '1e3'"),
        ("seed_hex", "intruder intr seed 0x10", "seed must be an integer, got '0x10'"),
    ]
] + [
    Row(
        "work_audit_capital",
        "style",
        grain_deck([SPRING + "k 100 velocity 1", WORK + "spring pull audit YES"]),
        1,
        CW + "audit must be yes or no, got 'YES'",
    ),
]

# the error command's own checks
STYLE_ROWS += [
    Row(f"error_{n}", "style", grain_deck(lines, run=0), status, f)
    for n, lines, status, f in [
        (
            "numbers_usage",
            ["error unless_numbers here:"],
            1,
            "error: usage: error unless_numbers WHERE RULE",
        ),
        (
            "numbers_undefined",
            ["error unless_numbers here: nosuch>0"],
            1,
            "ERROR: here: the variable nosuch of the rule 'nosuch>0' is not defined",
        ),
        (
            "numbers_bad_bound",
            ["variable K index 5", "error unless_numbers here: K>big"],
            1,
            "the bound 'big' of the rule 'K>big' is not a number",
        ),
        (
            "numbers_nan",
            ["variable K index nan", "error unless_numbers here: K>0"],
            1,
            "ERROR: here: K = 'nan' is not a number: a finite decimal number is expected",
        ),
        (
            "numbers_range",
            ["variable f index 0.3", "error unless_numbers here: 0<f<=0.2"],
            1,
            "ERROR: here: f = '0.3' must be > 0 and <= 0.2",
        ),
        (
            "numbers_choice",
            ["variable a index 2", "error unless_numbers here: a=0|1"],
            1,
            "ERROR: here: a = '2' must be 0 or 1",
        ),
        (
            "numbers_whole",
            ["variable n index 2.5", "error unless_numbers here: n:int>=1"],
            1,
            "ERROR: here: n = '2.5' must be a whole number and >= 1",
        ),
        (
            "numbers_pass",
            [
                "variable K index 1e3",
                "variable f index 0.2",
                "error unless_numbers here: K>0 0<f<=0.2",
                'print "checked: K and f"',
            ],
            0,
            "checked: K and f",
        ),
        (
            "word_blank",
            ['variable p string "/tmp/a b"', 'error unless_word "${p}" "p = ${p} holds a blank"'],
            1,
            "ERROR: p = /tmp/a b holds a blank",
        ),
        (
            "word_pass",
            [
                "variable p string /tmp/ab",
                'error unless_word "${p}" "never"',
                'print "checked: one word"',
            ],
            0,
            "checked: one word",
        ),
        ("word_usage", ['error unless_word "x"'], 1, "error: usage: error unless_word"),
    ]
]

# read_restart / write_restart, guarded (driver/restart_guard.h): a damaged restart file on 1 or
# 2 ranks is an error naming it, never an endless loop; a write that cannot complete leaves no file
RR = "ERROR: read_restart spring.restart: rank 0 could not read the file back: "
STYLE_ROWS += [
    Row(
        f"restart_{kind}_{ranks}_ranks",
        "style",
        restart_deck("k 100 velocity 1"),
        1,
        fragment,
        {"first": RESTART_FIRST, "patch": patch, "ranks": ranks},
    )
    for kind, patch, fragment in [
        (
            "cut",
            lambda p: p.write_bytes(p.read_bytes()[:-40]),
            "bytes end before the last of the 1 atom(s) its header declares: it is cut short",
        ),
        (
            "not_a_restart",
            lambda p: p.write_bytes(b"not a restart file\n" * 50),
            "read_restart spring.restart",
        ),
    ]
    for ranks in (1, 2)
] + [
    Row(
        "write_restart_no_folder",
        "style",
        grain_deck(["write_restart /nonexistent/x.restart"], run=0),
        1,
        "ERROR: write_restart /nonexistent/x.restart: the folder /nonexistent does not exist or is not writable",
    ),
    Row(
        "write_restart_whole",
        "style",
        grain_deck(["write_restart w.restart", "print 'checked: w.restart written whole'"], run=10),
        0,
        "checked: w.restart written whole",
        {
            "after": lambda tmp: not (tmp / "w.restart.part").exists()
            and (tmp / "w.restart").stat().st_size > 0
        },
    ),
]

# the decks: every number checked before a formula or an `if` reads it, naming the variable
SP = "settle.in: "
DECK_ROWS += [
    Row(f"deck_settle_{n}", "deck", ("settle", {**SMALL_BED, **v}), 1, "ERROR: " + f)
    for n, v, f in [
        ("seed_nan", {"seed": "nan"}, SP + "seed = 'nan' is not a number"),
        (
            "seed_sizes_fraction",
            {"seed_sizes": "10007.5"},
            SP + "seed_sizes = '10007.5' must be a whole number and > 10000",
        ),
        ("v_settle_zero", {"v_settle": "0"}, SP + "v_settle = '0' must be > 0"),
        (
            "quiet_checks_zero",
            {"quiet_checks": "0"},
            SP + "quiet_checks = '0' must be a whole number and >= 1",
        ),
        ("settle_chunk_zero", {"settle_chunk": "0"}, SP + "settle_chunk = '0' must be > 0"),
        (
            "settle_chunk_under_a_step",
            {"settle_chunk": "1e-9"},
            SP + "settle_chunk = 1e-9 s is under half a timestep (dt = 1.90183465152136e-05 s)",
        ),
        ("settle_max_negative", {"settle_max": "-1"}, SP + "settle_max = '-1' must be > 0"),
        ("damp_rate_negative", {"damp_rate": "-1"}, SP + "damp_rate = '-1' must be >= 0"),
        ("dense_two", {"dense": "2"}, SP + "dense = '2' must be 0 or 1"),
        ("mu_dense_negative", {"mu_dense": "-0.1"}, SP + "mu_dense = '-0.1' must be >= 0"),
        (
            "taps_fraction",
            {"taps": "2.5"},
            SP + "taps = '2.5' must be a whole number and >= 0 and <= 10000",
        ),
        ("taps_negative", {"taps": "-1"}, SP + "taps = '-1' must be a whole number and >= 0"),
        ("tap_gamma_zero", {"taps": "1", "tap_gamma": "0"}, SP + "tap_gamma = '0' must be > 0"),
        (
            "tap_gamma_huge",
            {"taps": "1", "tap_gamma": "1e3"},
            SP + "tap_gamma = '1e3' must be > 0 and <= 20",
        ),
        ("tap_rest_negative", {"tap_rest": "-0.1"}, SP + "tap_rest = '-0.1' must be >= 0"),
        (
            "tap_period_under_20_steps",
            {"taps": "1", "tap_period": "1e-4"},
            SP + "tap_period = 1e-4 s is under 20 timesteps (dt = 1.90183465152136e-05 s)",
        ),
        ("out_with_a_blank", {"out": "{tmp}/a b"}, SP + "out = {tmp}/a b holds a blank"),
        (
            "inputs_with_a_blank",
            {"inputs": "/tmp/in puts"},
            SP + "inputs = /tmp/in puts holds a blank",
        ),
        ("delta_zero", {"delta": "0"}, "setup_parametric.in: delta = '0' must be > 0"),
        ("spread_one", {"spread": "1"}, "setup_parametric.in: spread = '1' must be >= 0 and < 1"),
        (
            "phi_fill_above_kepler",
            {"phi_fill": "0.8"},
            "setup_parametric.in: phi_fill = '0.8' must be > 0 and <= 0.74",
        ),
        ("n_cells_zero", {"n_cells_x": "0"}, "setup_parametric.in: n_cells_x = '0' must be > 0"),
        ("cover_negative", {"cover": "-1"}, "setup_parametric.in: cover = '-1' must be > 0"),
        ("x_start_nan", {"x_start": "nan"}, "setup_parametric.in: x_start = 'nan' is not a number"),
        (
            "wire_guide_yes",
            {"wire_guide": "yes"},
            "setup_parametric.in: wire_guide = 'yes' is not a number",
        ),
        ("dt_frac_zero", {"dt_frac": "0"}, "material.in: dt_frac = '0' must be > 0 and <= 0.2"),
        (
            "dt_frac_negative",
            {"dt_frac": "-1"},
            "material.in: dt_frac = '-1' must be > 0 and <= 0.2",
        ),
        (
            "dt_frac_above",
            {"dt_frac": "0.3"},
            "material.in: dt_frac = '0.3' must be > 0 and <= 0.2",
        ),
        ("nu_half", {"nu": "0.5"}, "material.in: nu = '0.5' must be > -1 and < 0.5"),
        ("e_rest_zero", {"e_rest": "0"}, "material.in: e_rest = '0' must be > 0 and <= 1"),
        ("E_nan", {"E": "nan"}, "material.in: E = 'nan' is not a number"),
        ("rho_hex", {"rho": "0x10"}, "material.in: rho = '0x10' is not a number"),
        ("hooke_two", {"hooke": "2"}, "material.in: hooke = '2' must be 0 or 1"),
        ("phi_gg_ninety", {"phi_gg": "90"}, "material.in: phi_gg = '90' must be >= 0 and < 90"),
        ("mu_roll_negative", {"mu_roll": "-1"}, "material.in: mu_roll = '-1' must be >= 0"),
        ("cohesion_negative", {"cohesion": "-1"}, "material.in: cohesion = '-1' must be >= 0"),
        (
            "roll_model_unknown",
            {"roll_model": "glue"},
            "material.in: roll_model must be cdt or epsd2, got glue",
        ),
    ]
] + [
    Row(
        "deck_settle_seed_not_prime_above",
        "deck",
        ("settle", {"seed": "10001", **SMALL_BED}),
        1,
        "ERROR on proc 0: Random number generation: It is required that the random seed value is > 10000 "
        "and a prime number",
    ),
    Row(
        "deck_settle_calibration_box_zero",
        "deck",
        ("settle", {"setup": "calibration", "box_x": "0"}),
        1,
        "ERROR: setup_calibration.in: box_x = '0' must be > 0",
    ),
    Row(
        "deck_settle_calibration_K_nan",
        "deck",
        ("settle", {"setup": "calibration", "K": "nan"}),
        1,
        "ERROR: setup_calibration.in: K = 'nan' is not a number",
    ),
]

DP = "drag.in: "
DRAG = {**SMALL_BED, "packing": "{packing}"}
DECK_ROWS += [
    Row(f"deck_drag_{n}", "deck", ("drag", {**DRAG, **v}), 1, "ERROR: " + f)
    for n, v, f in [
        ("K_nan", {"K": "nan"}, DP + "K = 'nan' is not a number"),
        ("V_inf", {"V": "inf"}, DP + "V = 'inf' is not a number"),
        ("K_hex", {"K": "0x10"}, DP + "K = '0x10' is not a number"),
        ("V_yes", {"V": "yes"}, DP + "V = 'yes' is not a number"),
        ("V_600", {"V": "600"}, DP + "V = 600 m/s moves the tether 0.01141100790912816"),
        ("V_527", {"V": "527"}, DP + "V = 527 m/s moves the tether"),
        (
            "V_just_above_the_bound",
            {"V": "48"},
            DP + "V = 48 m/s moves the tether 0.00091288063273025276886 m per "
            "timestep (dt = 1.90183465152136e-05 s), more than 0.1 of the smallest "
            "grain diameter 0.00899999999999999932 m: "
            "V must be <= 47.3227259415",
        ),
        (
            "K_beyond_the_timestep",
            {"K": "2e6"},
            "Fix virtual/spring: k = 2e+06 N/m gives the intruder (0.00138754 kg) "
            "a period of 0.000165496 s on the spring, 8.7 timesteps of 1.90183e-05 s: at least 10 are needed "
            "(k <= 1.51446e+06 N/m at this timestep)",
        ),
        ("sample_dt_zero", {"sample_dt": "0"}, DP + "sample_dt = '0' must be > 0"),
        (
            "sample_dt_under_a_step",
            {"sample_dt": "1e-7"},
            DP + "sample_dt = 1e-7 s is under half a timestep",
        ),
        (
            "fast_per_period_zero",
            {"fast_per_period": "0"},
            DP + "fast_per_period = '0' must be > 0",
        ),
        (
            "chains_every_zero",
            {"chains_every": "0"},
            DP + "chains_every = '0' must be a whole number and >= 1",
        ),
        (
            "chunk_dt_under_a_step",
            {"chunk_dt": "1e-9"},
            DP + "chunk_dt = 1e-9 s is under half a timestep",
        ),
        ("chunk_dt_zero", {"chunk_dt": "0"}, DP + "chunk_dt = '0' must be > 0"),
        ("audit_two", {"audit": "2"}, DP + "audit = '2' must be 0 or 1"),
        ("tether3d_half", {"tether3d": "0.5"}, DP + "tether3d = '0.5' must be 0 or 1"),
        ("readings_yes", {"readings": "yes"}, DP + "readings = 'yes' is not a number"),
        ("out_of_bed_nan", {"out_of_bed": "nan"}, DP + "out_of_bed = 'nan' is not a number"),
        (
            "dump_every_negative",
            {"dump_every": "-1"},
            DP + "dump_every = '-1' must be a whole number and >= 0",
        ),
        ("out_with_a_blank", {"out": "{tmp}/a b"}, DP + "out = {tmp}/a b holds a blank"),
        (
            "packing_with_a_blank",
            {"packing": "{tmp}/a b.restart"},
            DP + "packing = {tmp}/a b.restart holds a blank",
        ),
        (
            "tmax_nan",
            {"tmax": "nan"},
            "Fix virtual/spring: tmax must be a positive number (N), got 'nan'",
        ),
        (
            "ramp_negative",
            {"ramp": "-1"},
            "Fix virtual/spring: ramp must be a time >= 0 (s), got '-1'",
        ),
        ("dt_frac_zero", {"dt_frac": "0"}, "material.in: dt_frac = '0' must be > 0 and <= 0.2"),
        ("E_zero", {"E": "0"}, "material.in: E = '0' must be > 0"),
        ("delta_zero", {"delta": "0"}, "setup_parametric.in: delta = '0' must be > 0"),
    ]
]

# bad packings, on 1 and 2 ranks: each an error that names the packing, none a hang
BAD_PACKINGS = [
    (
        "cut",
        "ERROR: read_restart {bad}: rank 0 could not read the file back: Did not assign all atoms correctly",
    ),
    ("zero_tail", "ERROR: read_restart {bad}: "),
    ("not_a_restart", "ERROR: read_restart {bad}: rank 0 could not read the file back"),
    ("no_in", DP + "no {bad}.in beside the packing"),
    ("in_cut", DP + "{bad}.in is incomplete: settle the packing again"),
    ("in_fewer_atoms", DP + "read_restart gave 723 atoms of the 724 the packing was written with"),
]
DECK_ROWS += [
    Row(
        f"deck_drag_packing_{kind}_{ranks}_ranks",
        "deck",
        ("drag", {**DRAG, "packing": "{bad}"}),
        1,
        f,
        {"bad": kind, "ranks": ranks},
    )
    for kind, f in BAD_PACKINGS
    for ranks in (1, 2)
]
DECK_ROWS += [
    Row(f"deck_drag_{n}_{ranks}_ranks", "deck", ("drag", {**DRAG, **v}), 1, f, {"ranks": ranks})
    for n, v, f in [
        (
            "other_setup",
            {"setup": "calibration"},
            DP + "the packing {packing} was settled for setup parametric, "
            "this drag is setup calibration: use a packing of the same set-up",
        ),
        (
            "other_geometry",
            {"n_cells_x": "10"},
            DP + "the packing {packing} has delta 0.01 m, spread 0.1, box 0.08 x 0.08 m, "
            "intruder at (0.02, 0.04, 0.04) m, bed height 0.1 m; this drag has delta "
            "0.010 m, spread 0.10, box 0.1 x 0.08 m",
        ),
    ]
    for ranks in (1, 2)
]

# the runner's read-back of a packing (inputs/check_packing.in)
DECK_ROWS += [
    Row(f"deck_check_packing_{n}", "deck", ("check_packing", {"packing": p}), status, f, extra)
    for n, p, status, f, extra in [
        ("whole", "{packing}", 0, "check_packing.in: ok: {packing} holds 723 atoms", {}),
        (
            "cut",
            "{bad}",
            1,
            "ERROR: read_restart {bad}: rank 0 could not read the file back",
            {"bad": "cut"},
        ),
        (
            "no_in",
            "{bad}",
            1,
            "ERROR: check_packing.in: no {bad}.in beside the packing",
            {"bad": "no_in"},
        ),
        (
            "in_cut",
            "{bad}",
            1,
            "ERROR: check_packing.in: {bad}.in is incomplete",
            {"bad": "in_cut"},
        ),
        (
            "fewer_atoms",
            "{bad}",
            1,
            "ERROR: check_packing.in: {bad} holds 723 atoms, packing.restart.in says 724",
            {"bad": "in_fewer_atoms"},
        ),
        (
            "missing",
            "/nonexistent/p.restart",
            1,
            "ERROR: check_packing.in: no packing file /nonexistent/p.restart",
            {},
        ),
    ]
]

# recordings
with_pos = lambda cols: csv_text(
    "time_s,tension_N," + cols, zip(T, F, np.maximum(T - 0.2, 0))
)  # noqa: E731
RECORDING_ROWS += [
    Row(f"recording_{n}", "recording", text, 2, f)
    for n, text, f in [
        (
            "no_drag",
            csv_text("time_s,tension_N", zip(T, 0.01 * np.sin(37 * T) + 1e-4 * np.cos(91 * T))),
            "no drag found: the tension never rises above the noise of the first samples",
        ),
        (
            "tether_without_intruder",
            with_pos("tether_x_m"),
            "it has tether_x_m but no intruder_x_m; the positions are read as a pair",
        ),
        (
            "intruder_without_tether",
            with_pos("intruder_x_m"),
            "it has intruder_x_m but no tether_x_m; the positions are read as a pair",
        ),
        # a recording that never ends: a device, a pipe nobody writes to (open() alone would wait)
        (
            "a_device",
            "<dev/zero>",
            "/dev/zero: is not a regular file (a device or a pipe, which may never end)",
        ),
        (
            "a_pipe",
            "<fifo>",
            "rec.csv: is not a regular file (a device or a pipe, which may never end)",
        ),
        (
            "latin1_header",
            "tempo_s,tensão_N\n".encode("latin-1") + GOOD.split("\n", 1)[1].encode(),
            "not a readable CSV file",
        ),
    ]
]

# intruder-diagnose's arguments, within the bounds of the decks and the machine
DIAGNOSE_ROWS += [
    Row(f"diagnose_{n}", "diagnose", argv, 2, f)
    for n, argv, f in [
        (
            "seeds_ten_million",
            ["--seeds", "10000000"],
            "--seeds 10000000, --max-seeds 20: at most 1000 packings",
        ),
        (
            "max_seeds_huge",
            ["--max-seeds", "5000"],
            "--seeds 12, --max-seeds 5000: at most 1000 packings",
        ),
        ("set_K_negative", ["--set", "K=-5"], "--set K=-5: K must be > 0"),
        ("set_K_yes", ["--set", "K=yes"], "--set K=yes: K is not a number"),
        ("set_K_hex", ["--set", "K=0x10"], "--set K=0x10: K is not a number"),
        (
            "set_K_subnormal",
            ["--set", "K=1e-320"],
            "--set K=1e-320: K is below the smallest normal double",
        ),
        (
            "set_V_600",
            ["--set", "V=600"],
            "--set V=600: moves the tether more than 0.1 of the smallest grain diameter",
        ),
        (
            "set_K_beyond_the_timestep",
            ["--set", "K=1e9"],
            "--set K=1000000000: gives the intruder a period on the spring",
        ),
        (
            "set_dt_frac_zero",
            ["--set", "dt_frac=0"],
            "--set dt_frac=0: dt_frac must be > 0 and <= 0.2 (material.in)",
        ),
        ("set_nu_half", ["--set", "nu=0.5"], "--set nu=0.5: nu must be > -1 and < 0.5"),
        (
            "set_e_rest_above_one",
            ["--set", "e_rest=1.5"],
            "--set e_rest=1.5: e_rest must be > 0 and <= 1",
        ),
        (
            "set_chains_every_fraction",
            ["--set", "chains_every=1.5"],
            "chains_every must be a whole number and >= 1",
        ),
        ("set_cable_maybe", ["--set", "cable=maybe"], "--set cable=maybe: cable must be yes or no"),
        (
            "set_roll_model_unknown",
            ["--set", "roll_model=glue"],
            "--set roll_model=glue: roll_model must be cdt or epsd2",
        ),
        (
            "effects_empty",
            ["--effects", ""],
            "--effects '': names no effect; leave --effects out for all of them",
        ),
        ("effects_commas", ["--effects", ",,"], "--effects ',,': names no effect"),
        ("cache_is_a_file", ["--cache", "{file}"], "--cache {file}: exists and is not a folder"),
        ("jobs_negative", ["--jobs", "-1"], "--jobs -1: must be at least 1"),
    ]
]

# the study runner: study.json's values, the manifest, --driver, --archive
STUDY_ROWS += [
    Row(
        f"study_{n}",
        "study",
        ("study.json=" + json.dumps({**TINY, **change}), ["status", "--study", "{s}"]),
        2,
        f,
    )
    for n, change, f in [
        (
            "rates_a_word",
            {"rates": "fast"},
            "'rates' must be a non-empty list of numbers, got 'fast'",
        ),
        ("rates_empty", {"rates": []}, "'rates' must be a non-empty list of numbers, got []"),
        ("rates_zero", {"rates": [0]}, "'rates' holds 0: every value must be a number > 0"),
        (
            "rates_negative",
            {"rates": [1, -1]},
            "'rates' holds -1: every value must be a number > 0",
        ),
        ("rates_true", {"rates": [True]}, "'rates' holds True: every value must be a number > 0"),
        (
            "rates_beyond_the_timestep",
            {"rates": [600]},
            "'rates' holds 600 m/s, which moves the tether more than 0.1 of the smallest grain diameter per timestep",
        ),
        (
            "stiffnesses_word",
            {"stiffnesses": ["a"]},
            "'stiffnesses' holds 'a': every value must be a number > 0",
        ),
        (
            "stiffnesses_beyond_the_timestep",
            {"stiffnesses": [1e9]},
            "'stiffnesses' holds 1000000000.0 N/m, which gives the intruder a period on the spring under 10 timesteps",
        ),
        (
            "packings_a_word",
            {"packings": "two"},
            "'packings' must be a whole number from 1 to 1000, got 'two'",
        ),
        (
            "packings_zero",
            {"packings": 0},
            "'packings' must be a whole number from 1 to 1000, got 0",
        ),
        (
            "packings_negative",
            {"packings": -1},
            "'packings' must be a whole number from 1 to 1000, got -1",
        ),
        ("packings_fraction", {"packings": 1.5}, "got 1.5"),
        ("packings_true", {"packings": True}, "got True"),
        ("packings_huge", {"packings": 100000}, "got 100000"),
        (
            "setup_unknown",
            {"setup": "lab"},
            "setup 'lab' is not a set-up of the decks; one of calibration, parametric",
        ),
        ("setup_a_number", {"setup": 5}, "setup 5 is not a set-up of the decks"),
        (
            "variables_a_list",
            {"variables": [1]},
            "'variables' must be an object of NAME: VALUE, got [1]",
        ),
        (
            "variables_sets_K",
            {"variables": {"K": 5}},
            "'variables' sets K, which the runner sets for every run",
        ),
        (
            "variables_unknown",
            {"variables": {"bogus": 1}},
            "'variables' sets bogus, not a variable of the decks",
        ),
        (
            "variables_delta_zero",
            {"variables": {"delta": 0}},
            "'variables' delta = 0 must be > 0 (setup_parametric.in)",
        ),
        (
            "variables_dt_frac_nan",
            {"variables": {"dt_frac": "nan"}},
            "'variables' dt_frac = 'nan' is not a number",
        ),
        (
            "variables_a_list_value",
            {"variables": {"cover": [1]}},
            "'variables' cover = [1]: a number or a word is expected",
        ),
    ]
] + [
    Row(f"study_{n}", "study", (setup, argv), status, f)
    for n, setup, argv, status, f in [
        (
            "manifest_sha256_a_word",
            'manifest.json={"packings/p00": {"status": "ok", "sha256": "xyz"}}',
            ["status", "--study", "{s}"],
            0,
            "0/5 runs finished",
        ),
        (
            "manifest_entry_a_list",
            'manifest.json={"packings/p00": [1, 2]}',
            ["status", "--study", "{s}"],
            0,
            "0/5 runs finished",
        ),
        (
            "manifest_sha256_wrong",
            'manifest.json={"packings/p00": {"status": "ok", "sha256": {"packing.restart": '
            '"00", "packing.restart.in": "00", "settle.txt": "00", "meta.json": "00"}}}',
            ["status", "--study", "{s}"],
            0,
            "0/5 runs finished",
        ),
        (
            "driver_missing",
            "ci",
            ["run", "--study", "{s}", "--driver", "/nonexistent/liggghts"],
            2,
            ST + "--driver = /nonexistent/liggghts: not an executable file",
        ),
        (
            "driver_not_executable",
            "ci",
            ["run", "--study", "{s}", "--driver", "{s}/study.json"],
            2,
            "not an executable file",
        ),
        (
            "archive_is_a_file",
            "ci",
            ["run", "--study", "{s}", "--archive", "{s}/study.json"],
            2,
            ST + "--archive {s}/study.json: is a file, not a folder of compact results",
        ),
        (
            "packing_negative",
            "ci",
            ["run", "--study", "{s}", "--packing", "-1"],
            2,
            ST + "--packing -1: the study has packings 0 .. 0",
        ),
        (
            "stall_time_a_word",
            "ci:INTRUDER_STALL_S=soon",
            ["run", "--study", "{s}"],
            2,
            ST + "INTRUDER_STALL_S = 'soon': seconds without output after which a run is ended",
        ),
        (
            "report_drag_txt_missing",
            "report:no_drag_txt",
            ["report"],
            2,
            "drag.txt is missing or lacks K_N_per_m",
        ),
        (
            "report_drag_txt_incomplete",
            "report:drag_txt_cut",
            ["report"],
            2,
            "drag.txt is missing or lacks",
        ),
        (
            "report_series_inf",
            "report:series_inf",
            ["report"],
            2,
            "series.csv: column tension_N holds inf at row 4",
        ),
        (
            "report_series_text",
            "report:series_text",
            ["report"],
            2,
            "series.csv: column tension_N is not numeric",
        ),
        (
            "report_series_edited",
            "report:series_edited",
            ["report"],
            2,
            "left out k1000_v1/p00: series.csv changed after the run (its checksum is not the manifest's)",
        ),
        (
            "report_calibration_missing",
            "report:calibration",
            ["report"],
            2,
            "--calibration {tmp}/nocal: no such study folder or archive",
        ),
        (
            "report_archive_corrupt",
            "report:archive_corrupt",
            ["report"],
            2,
            "is not a whole archive",
        ),
        (
            "report_archive_is_a_file",
            "report:archive_file",
            ["report"],
            2,
            "no such folder of compact results",
        ),
        ("report_archive_empty", "report:archive_empty", ["report"], 2, "no finished drag"),
        (
            "report_manifest_corrupt",
            "report:manifest_corrupt",
            ["report"],
            2,
            "manifest.json is unreadable",
        ),
    ]
]

# intruder-figure-chains: dumps, steps, output paths
FIGURE_ROWS = [
    Row(f"figure_{n}", "figure", argv, status, f)
    for n, argv, status, f in [
        (
            "atoms_missing",
            ["--atoms", "{tmp}/none.dump"],
            2,
            "--atoms {tmp}/none.dump: no such file",
        ),
        ("atoms_a_folder", ["--atoms", "{tmp}"], 2, "--atoms {tmp}: is a folder, not a dump file"),
        (
            "chains_missing",
            ["--chains", "{tmp}/none.dump"],
            2,
            "--chains {tmp}/none.dump: no such file",
        ),
        (
            "swapped",
            ["--atoms", "{chains}", "--chains", "{atoms}"],
            2,
            "--atoms {chains}: the frame of step 0 is not a dump custom (ITEM: ATOMS id x y z radius ...)",
        ),
        (
            "chains_given_atoms",
            ["--chains", "{atoms}"],
            2,
            "--chains {atoms}: the frame of step 0 is not a dump local",
        ),
        (
            "steps_a_word",
            ["--steps", "first"],
            2,
            "--steps first: comma-separated whole step numbers are expected",
        ),
        (
            "steps_not_a_frame",
            ["--steps", "999"],
            2,
            "--steps: step 999 is not a frame of both dumps; their common steps: 0, 100",
        ),
        ("steps_empty", ["--steps", ","], 2, "--steps ,: comma-separated whole step numbers"),
        (
            "out_folder_missing",
            ["--out", "{tmp}/no/fig"],
            2,
            "--out {tmp}/no/fig: the folder {tmp}/no does not exist",
        ),
        ("out_a_folder", ["--out", "{tmp}"], 2, "--out {tmp}: is a folder; give a file name"),
        ("atoms_not_utf8", ["--atoms", "{latin1}"], 2, "--atoms {latin1}: not a text dump (byte"),
        (
            "atoms_cut",
            ["--atoms", "{cut}"],
            2,
            "--atoms {cut}: the frame of step 100 (line 13) holds fewer rows or values than its 3 x 15: cut short",
        ),
        ("atoms_empty", ["--atoms", "{empty}"], 2, "--atoms {empty}: empty, not a dump"),
        (
            "atoms_text",
            ["--atoms", "{text}"],
            2,
            "--atoms {text}: line 1: expected 'ITEM: TIMESTEP'",
        ),
        (
            "vtk_dir_a_file",
            ["--vtk-dir", "{atoms}"],
            2,
            "--vtk-dir {atoms}: is a file, not a folder",
        ),
        ("pvd_a_file", ["--pvd", "{atoms}"], 2, "--pvd {atoms}: is a file, not a folder"),
        ("dt_zero", ["--dt", "0"], 2, "--dt 0: a finite number > 0 is expected"),
        ("dt_nan", ["--dt", "nan"], 2, "--dt nan: a finite number > 0 is expected"),
        ("force_max_negative", ["--force-max", "-1"], 2, "--force-max -1: a finite number > 0"),
        ("slab_zero", ["--slab", "0"], 2, "--slab 0: a finite number > 0"),
        ("intruder_id_missing", ["--intruder-id", "999"], 2, "--intruder-id 999: no such atom"),
        (
            "dumps_of_two_runs",
            ["--chains", "{other_chains}"],
            2,
            "step 0: atoms [7] of the chains are not in the atom dump (--atoms and --chains of different runs?)",
        ),
        ("steps_a_float", ["--steps", "1.5"], 2, "--steps 1.5: comma-separated whole step numbers"),
        (
            "dt_unknown",
            ["--atoms", "{nodt}"],
            2,
            "--atoms {nodt}: no timestep in {tmp}/nodt/drag.txt (timestep_s)",
        ),
        ("draws", [], 0, "wrote {tmp}/fig.png"),
    ]
]

ROWS = STYLE_ROWS + DECK_ROWS + RECORDING_ROWS + DIAGNOSE_ROWS + STUDY_ROWS + FIGURE_ROWS


def test_the_suite_has_at_least_250_rows_over_every_door():
    doors = {r.door for r in ROWS}
    assert (
        len(ROWS) >= 250 and {"style", "deck", "recording", "diagnose", "study", "figure"} <= doors
    )
    assert len({r.id for r in ROWS}) == len(ROWS)


# ------------------------------------------------------------------ running them

#: rows run this many at a time (each a separate process; most wait on start-up, not the CPU)
WORKERS = 3
#: the packing's settle made quick: the rows read it, none measures it
QUICK_SETTLE = {"v_settle": 0.02, "quiet_checks": 2}


@pytest.fixture(scope="module")
def packing(tmp_path_factory):
    if not DRIVER.exists():
        pytest.skip("build/liggghts-intruder not built")
    root = tmp_path_factory.mktemp("packing")
    meta = run_stage("settle", root, {**SMALL_BED, **QUICK_SETTLE, **packing_seeds(0)})
    assert meta["status"] == "ok", meta.get("error")
    return root / "packing.restart"


def _damaged(kind: str, packing_path: Path, tmp: Path) -> Path:
    """A copy of the packing (and its packing.restart.in) in `tmp`, damaged as `kind` says."""
    bad = tmp / "bad.restart"
    data = packing_path.read_bytes()
    made = Path(str(packing_path) + ".in").read_text()
    text = {
        "cut": data[: len(data) * 5 // 6],
        "zero_tail": data[:-4000] + bytes(4000),
        "not_a_restart": b"this is not a restart file\n" * 200,
    }.get(kind, data)
    bad.write_bytes(text)
    if kind == "in_cut":
        made = made[: len(made) // 2]
    elif kind == "in_fewer_atoms":
        made = made.replace("packing_atoms    equal 723", "packing_atoms    equal 724")
    if kind != "no_in":
        Path(str(bad) + ".in").write_text(made)
    return bad


def _mpi(cmd: list[str], ranks: int) -> list[str]:
    return ["mpirun", "--oversubscribe", "-np", str(ranks)] + cmd if ranks > 1 else cmd


def _run_style(row: Row, tmp: Path):
    if "first" in row.extra:
        (tmp / "in.first").write_text("\n".join(row.extra["first"]) + "\n")
        code, text = batch(
            [str(DRIVER), "-in", "in.first", "-log", "log.first"], tmp, tmp / "first.txt"
        )
        assert code == 0, text[-2000:]
        if "patch" in row.extra:
            row.extra["patch"](tmp / "spring.restart")
    (tmp / "in.row").write_text("\n".join(row.input) + "\n")
    cmd = _mpi([str(DRIVER), "-in", "in.row", "-log", "log.row"], row.extra.get("ranks", 1))
    return batch(cmd, tmp, tmp / "out.txt")


def _run_deck(row: Row, tmp: Path, packing_path):
    stage, v = row.input
    fmt = {"inputs": str(INPUTS), "tmp": str(tmp), "packing": str(packing_path)}
    if "bad" in row.extra:
        fmt["bad"] = str(_damaged(row.extra["bad"], packing_path, tmp))
    variables = {
        "inputs": str(INPUTS),
        "out": str(tmp),
        **{k: str(x).format(**fmt) for k, x in v.items()},
    }
    row.fragment = row.fragment.format(**fmt)
    deck = (
        REPO / "fix_virtual_spring" / "in.virtual_spring"
        if stage == "example"
        else INPUTS / f"{stage}.in"
    )
    cmd = [str(DRIVER), "-in", str(deck), "-log", "log.row"]
    for k, x in variables.items() if stage != "example" else v.items():
        cmd += ["-var", k, x]
    return batch(_mpi(cmd, row.extra.get("ranks", 1)), tmp, tmp / "out.txt")


def _valid_recording(tmp: Path) -> Path:
    path = tmp / "good.csv"
    path.write_text(GOOD)
    return path


def _run_recording(row: Row, tmp: Path):
    path = tmp / "rec.csv"
    if row.input == "<folder>":
        path.mkdir()
    elif row.input == "<dev/zero>":
        path = Path("/dev/zero")
    elif row.input == "<fifo>":
        os.mkfifo(path)
    elif isinstance(row.input, bytes):
        path.write_bytes(row.input)
    elif row.input is not None:
        path.write_text(row.input)
    row.fragment = row.fragment.replace("{path}", str(path))
    return batch(
        [
            PY,
            "-m",
            "intruder.diagnosis",
            str(path),
            "--out",
            str(tmp / "out"),
            "--cache",
            str(tmp / "cache"),
        ],
        POSTPROC,
        tmp / "log.txt",
        timeout=60,
    )


def _run_diagnose(row: Row, tmp: Path):
    afile = tmp / "a_file"
    afile.write_text("not a folder\n")
    argv = [a.format(file=afile) for a in row.input]
    row.fragment = row.fragment.format(file=afile)
    if "--out" not in argv:
        argv += ["--out", str(tmp / "out")]
    if "--cache" not in argv:
        argv += ["--cache", str(tmp / "cache")]
    # a missing check would start LIGGGHTS: the timeout then fails the row instead of waiting
    return batch(
        [PY, "-m", "intruder.diagnosis", str(_valid_recording(tmp))] + argv,
        POSTPROC,
        tmp / "log.txt",
        timeout=60,
    )


# one drag's files as a study folder holds them, for the report's rows
SERIES = "time_s,tension_N,intruder_x_m\n0,0,0\n0.001,1,0.0001\n0.002,"
DRAG_TXT = "K_N_per_m = 1000\nV_m_per_s = 1\n"


def _report_study(kind: str, tmp: Path) -> list[str]:
    """A study (or archive) folder damaged as `kind` says; the report's arguments."""
    s = tmp / "s"
    case = s / "k1000_v1" / "p00"
    case.mkdir(parents=True)
    (case / "meta.json").write_text(
        '{"status": "ok", "wall' if kind == "meta" else '{"status": "ok"}'
    )
    (case / "drag.txt").write_text(DRAG_TXT)
    if kind == "series_truncated":
        (case / "series.csv").write_text(SERIES)
    elif kind == "series_binary":
        (case / "series.csv").write_bytes(b"\x00\xff\xfe" * 100)
    elif kind in (
        "no_drag_txt",
        "drag_txt_cut",
        "series_inf",
        "series_text",
        "series_edited",
        "manifest_corrupt",
        "calibration",
    ):
        rows = "time_s,tension_N,intruder_x_m\n0,0,0\n0.001,1,0.0001\n0.002,2,0.0002\n"
        (case / "series.csv").write_text(
            rows.replace("0.002,2,", "0.002,inf,")
            if kind == "series_inf"
            else rows.replace("0.002,2,", "0.002,two,")
            if kind == "series_text"
            else rows
        )
        if kind == "no_drag_txt":
            (case / "drag.txt").unlink()
        if kind == "drag_txt_cut":
            (case / "drag.txt").write_text("K_N_per_m = 1000\nV_m_per_s = ")
        if (
            kind == "series_edited"
        ):  # the manifest's checksums are those of the series before the edit
            digests = {n: sha256(case / n) for n in ("series.csv", "drag.txt", "meta.json")}
            (s / "manifest.json").write_text(
                json.dumps({"k1000_v1/p00": {"status": "ok", "sha256": digests}})
            )
            (case / "series.csv").write_text(rows.replace("0.002,2,", "0.002,20,"))
        if kind == "manifest_corrupt":
            (s / "manifest.json").write_text('{"k1000_v1/p00": {"status"')
    out = tmp / "report"
    if kind == "out_file":
        out = tmp / "a_file"
        out.write_text("a file\n")
    if kind == "no_study":
        import shutil

        shutil.rmtree(s)
    source = ["--study", str(s)]
    if kind.startswith("archive"):
        archive = tmp / "archive"
        archive.mkdir()
        if kind == "archive_corrupt":
            (archive / "k1000_v1").mkdir()
            (archive / "k1000_v1" / "p00.json.gz").write_bytes(b"\x1f\x8b\x08\x00 cut short")
        if kind == "archive_file":
            archive = tmp / "a_file"
            archive.write_text("a file\n")
        source = ["--archive", str(archive)]
    extra = ["--calibration", str(tmp / "nocal")] if kind == "calibration" else []
    return [PY, "-m", "intruder.paper.report", *source, "--out", str(out), *extra]


def _run_study(row: Row, tmp: Path):
    setup, argv = row.input
    s = tmp / "s"
    env = {}
    row.fragment = row.fragment.replace("{tmp}", str(tmp))
    if setup == "file":
        s.write_text("a file\n")
    elif setup and setup.startswith("report:"):
        return batch(_report_study(setup.split(":")[1], tmp), POSTPROC, tmp / "log.txt", timeout=60)
    elif setup:
        study.Study(s, study.PROFILES["ci"])
        if setup.startswith("ci:"):
            name, value = setup[3:].split("=", 1)
            env[name] = value
        elif "=" in setup:
            name, text = setup.split("=", 1)
            (s / name).write_text(text)
        elif setup.endswith(":truncate"):
            name = setup.split(":")[0]
            (s / name).write_text((s / name).read_text()[:40])
    row.fragment = row.fragment.replace("{s}", str(s.resolve()) if s.exists() else str(s))
    return batch(
        [PY, "-m", "intruder.study"] + [a.replace("{s}", str(s)) for a in argv],
        POSTPROC,
        tmp / "log.txt",
        timeout=60,
        env=env,
    )


def _dump_text(kind: str, steps=(0, 100), ids=(1, 2, 3), cut: bool = False) -> str:
    """A small dump custom (atoms) or dump local of compute force/chains (chains) file."""
    out = []
    for step in steps:
        if kind == "atoms":
            rows = [f"{i} 1 {0.01 * i} 0.05 0.02 0 0 0 0 0 0 0 0 0 0.005" for i in ids]
            head = "ITEM: ATOMS id type x y z vx vy vz fx fy fz omegax omegay omegaz radius"
        else:
            rows = [f"1 {ids[0]} {ids[1]} 12.5 10.0", f"1 {ids[1]} {ids[2]} 11.0 9.0"]
            head = "ITEM: ENTRIES c_chains[1] c_chains[2] c_chains[3] c_chains[4] c_chains[5]"
        if cut and step == steps[-1]:
            rows = rows[:1]
        out += [
            "ITEM: TIMESTEP",
            str(step),
            f"ITEM: NUMBER OF {'ATOMS' if kind == 'atoms' else 'ENTRIES'}",
            str(len(ids) if kind == "atoms" else 2),
            "ITEM: BOX BOUNDS pp pp ff",
            "0 0.08",
            "0 0.08",
            "0 0.1",
            head,
        ] + rows
    return "\n".join(out) + "\n"


def _run_figure(row: Row, tmp: Path):
    files = {
        "atoms": _dump_text("atoms"),
        "chains": _dump_text("chains"),
        "other_chains": _dump_text("chains", ids=(1, 2, 7)),
        "cut": _dump_text("atoms", cut=True),
        "empty": "",
        "text": "this is not a dump\n",
    }
    paths = {"tmp": str(tmp)}
    for name, text in files.items():
        (tmp / f"{name}.dump").write_text(text)
        paths[name] = str(tmp / f"{name}.dump")
    (tmp / "latin1.dump").write_bytes(
        _dump_text("atoms").replace("ATOMS id", "ATOMS id\xe9").encode("latin-1")
    )
    paths["latin1"] = str(tmp / "latin1.dump")
    # the dumps' timestep, where a drag folder has it (drag.in's drag.txt); none beside "nodt"
    (tmp / "drag.txt").write_text("timestep_s = 1e-05\n")
    (tmp / "nodt").mkdir()
    (tmp / "nodt" / "atoms.dump").write_text(_dump_text("atoms"))
    paths["nodt"] = str(tmp / "nodt" / "atoms.dump")
    argv = {"--atoms": paths["atoms"], "--chains": paths["chains"], "--out": str(tmp / "fig")}
    given = [a.format(**paths) for a in row.input]
    for i in range(0, len(given), 2):
        argv[given[i]] = given[i + 1]
    row.fragment = row.fragment.format(**paths)
    cmd = [PY, "-m", "intruder.paper.figure_chains"] + [x for kv in argv.items() for x in kv]
    return batch(cmd, POSTPROC, tmp / "log.txt", timeout=60)


RUNNERS = {
    "style": _run_style,
    "recording": _run_recording,
    "diagnose": _run_diagnose,
    "study": _run_study,
    "figure": _run_figure,
}


def _run_row(row: Row, tmp: Path, packing_path):
    if row.door == "deck":
        return _run_deck(row, tmp, packing_path)
    return RUNNERS[row.door](row, tmp)


def _needs_packing(row: Row) -> bool:
    return row.door == "deck" and (
        "bad" in row.extra or any("{packing}" in str(x) for x in row.input[1].values())
    )


@pytest.fixture(scope="module")
def row_results(request, tmp_path_factory):
    """Every selected row started in a pool of WORKERS, each a process of its own: row id ->
    future of (exit status, output, its folder)."""
    selected = [
        item.callspec.params["row"]
        for item in request.session.items
        if item.module is request.module
        and hasattr(item, "callspec")
        and "row" in item.callspec.params
    ]
    if not DRIVER.exists() and any(r.door in ("style", "deck") for r in selected):
        selected = [r for r in selected if r.door not in ("style", "deck")]
    packing_path = (
        request.getfixturevalue("packing") if any(_needs_packing(r) for r in selected) else None
    )
    from concurrent.futures import ThreadPoolExecutor

    def job(row):
        tmp = tmp_path_factory.mktemp(row.id[:40])
        code, text = _run_row(row, tmp, packing_path)
        return code, text, tmp

    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        yield {row.id: pool.submit(job, row) for row in selected}


@pytest.mark.parametrize("row", ROWS, ids=str)
def test_row(row: Row, row_results):
    if row.door in ("style", "deck") and not DRIVER.exists():
        pytest.skip("build/liggghts-intruder not built")
    code, text, tmp = row_results[row.id].result()
    assert "Traceback" not in text, text[-3000:]
    assert code == row.status, f"exit status {code}, expected {row.status}:\n{text[-3000:]}"
    assert row.fragment in text, f"{row.fragment!r} not in:\n{text[-3000:]}"
    if row.door in ("style", "deck") and row.status != 0 and (tmp / "log.row").exists():
        # nothing cut off: the log holds every command up to the one that failed
        log = (tmp / "log.row").read_text(errors="replace")
        assert log.startswith("LIGGGHTS (Version"), log[:200]
    if "after" in row.extra:
        assert row.extra["after"](tmp), "the files the row leaves are not as they must be"
    if row.door in ("style", "deck"):
        # no random bytes after an ERROR line (Debian LIGGGHTS' "tip of the day", restart_guard.h)
        assert all(c.isprintable() or c in "\n\t" for c in text), repr(text[-500:])


def test_the_front_doors_bounds_are_the_decks_and_the_fix_s():
    """intruder-study and intruder-diagnose refuse a V or K before any run with the bounds that
    drag.in and fix virtual/spring apply (rows deck_drag_V_just_above_the_bound and
    deck_drag_K_beyond_the_timestep hold those programs' own numbers)."""
    limits = drag_limits("parametric", SMALL_BED)
    assert f"{limits['V_max']:.12g}" == "47.3227259415"
    assert f"{limits['K_max']:g}" == "1.51446e+06"
    assert f"{limits['dt']:g}" == "1.90183e-05"


@needs_driver
def test_no_random_bytes_after_an_error_line(tmp_path):
    """Debian's libliggghts prints a "tip of the day" after 1 in 5 ERROR lines, from a string
    already freed: random bytes. It picks it with rand() after srand(time(NULL)); with time()
    fixed at a second that picks it (LD_PRELOAD), stock liggghts prints the bytes and
    liggghts-intruder, whose version string has no "PUBLIC", does not. What freed memory holds
    is not fixed (under load the stock's line was once blank on stdout and a space in the log),
    so stock liggghts must print bytes at one of the chosen seconds at least, and
    liggghts-intruder at none."""
    import ctypes
    import shutil

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the time() shim")
    (tmp_path / "t.c").write_text(
        "#include <stdlib.h>\n#include <time.h>\ntime_t time(time_t *t) { "
        'time_t v = (time_t) atoll(getenv("FAKE_TIME")); if (t) *t = v; return v; }\n'
    )
    subprocess.run(
        [cc, "-shared", "-fPIC", "-o", str(tmp_path / "t.so"), str(tmp_path / "t.c")], check=True
    )
    libc = ctypes.CDLL("libc.so.6")
    chosen = []
    for t in range(1000, 2000):
        libc.srand(t)
        if libc.rand() % 10 + 1 in (1, 2):
            chosen.append(t)
    (tmp_path / "in.bad").write_text("atom_style granular\nbogus_command\n")
    for exe, garbled in (("/usr/bin/liggghts", True), (str(DRIVER), False)):
        if not Path(exe).exists():
            continue
        printed = []
        for t in chosen[:4]:
            code, text = batch(
                [exe, "-in", "in.bad", "-log", "log.bad"],
                tmp_path,
                tmp_path / "out.txt",
                env={"LD_PRELOAD": str(tmp_path / "t.so"), "FAKE_TIME": str(t)},
            )
            log = (tmp_path / "log.bad").read_text(errors="replace")
            after = [
                text.split("ERROR: Unknown command: bogus_command", 1)[1].split("\n", 2)[1],
                log.split("ERROR: Unknown command: bogus_command", 1)[1].split("\n", 2)[1],
            ]
            assert code == 1
            printed.append((t, after, any(a.strip() != "" for a in after)))
        assert any(x[2] for x in printed) == garbled, (exe, printed)


@needs_driver
def test_mpi_abort_is_the_executable_s_own(tmp_path):
    """liggghts-intruder defines MPI_Abort (flush, then PMPI_Abort) and exports it, so
    libliggghts.so's calls bind to it; the log of an Error::one holds the failing command."""
    nm = subprocess.run(
        ["nm", "-D", str(DRIVER)], capture_output=True, text=True, check=True
    ).stdout
    assert any(line.split()[-2:] == ["T", "MPI_Abort"] for line in nm.splitlines() if line.strip())
    # 200 echoed commands fill no 4 KiB buffer boundary exactly: every one must be in the log
    lines = (
        ["atom_style granular"]
        + [f"variable v{i} equal {i}" for i in range(200)]
        + ["read_restart /nonexistent.restart"]
    )
    (tmp_path / "in.abort").write_text("\n".join(lines) + "\n")
    code, text = batch(
        [str(DRIVER), "-in", "in.abort", "-log", "log.abort"], tmp_path, tmp_path / "out.txt"
    )
    assert code != 0
    assert "ERROR on proc 0: Cannot open restart file /nonexistent.restart" in text
    assert (
        (tmp_path / "log.abort").read_text().rstrip().endswith("read_restart /nonexistent.restart")
    )


# ------------------------------------------------------------------ the runner under stress


def _study_cmd(root: Path, *extra: str) -> list[str]:
    return [PY, "-m", "intruder.study", "run", "--study", str(root), *extra]


def _start(root: Path, log: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(POSTPROC))
    return subprocess.Popen(
        _study_cmd(root),
        cwd=POSTPROC,
        stdin=subprocess.DEVNULL,
        stdout=open(log, "wb"),
        stderr=subprocess.STDOUT,
        env=env,
    )


def _wait_for(predicate, timeout: float = 120.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def _running_pid(meta_path: Path) -> int | None:
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError):
        return None
    return meta.get("pid") if meta.get("status") == "running" else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is not running
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _processes_in(root: Path) -> list[int]:
    """PIDs whose working directory lies inside `root` (a LIGGGHTS run works in its folder).
    A one-rank run is an Open MPI singleton with an `orted` of its own in the same folder; it
    exits when it sees the singleton die, a moment later: callers wait for the list to empty."""
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if str(Path(os.readlink(proc / "cwd"))).startswith(str(root)):
                    found.append(int(proc.name))
            except OSError:
                pass
    return [p for p in found if _alive(p)]


@pytest.mark.slow
@needs_driver
def test_two_runners_at_once_the_second_is_refused_and_nothing_is_lost(tmp_path):
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    first = _start(root, tmp_path / "first.log")
    assert _wait_for(
        lambda: (root / "locks" / "p00.lock").exists()
        and "pid" in (root / "locks" / "p00.lock").read_text()
    )
    code, text = batch(_study_cmd(root), POSTPROC, tmp_path / "second.log", timeout=60)
    assert code == 2, text
    assert f"packing p00 is being run by another runner (pid {first.pid} on" in text
    assert first.wait(timeout=300) == 0, (tmp_path / "first.log").read_text()
    assert s.pending() == []
    assert {e["status"] for e in s.manifest().values()} == {"ok"} and len(s.manifest()) == 3


def _signal_study_during_the_settle(tmp_path, sig, exit_status):
    """Start the TINY study, send `sig` to the runner while packing 0 settles; the runner must
    exit with `exit_status` and its LIGGGHTS settle be gone within 10 s."""
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    proc = _start(root, tmp_path / "run.log")
    settle_meta = (
        root / "packings" / ".p00.part" / "meta.json"
    )  # a run works under a temporary name
    assert _wait_for(lambda: _running_pid(settle_meta) is not None), (
        tmp_path / "run.log"
    ).read_text()
    child = _running_pid(settle_meta)
    proc.send_signal(sig)
    assert proc.wait(timeout=60) == exit_status
    assert _wait_for(lambda: not _alive(child), timeout=10), f"LIGGGHTS {child} still running"
    return root, s, settle_meta


@pytest.mark.slow
@needs_driver
def test_sigterm_ends_every_liggghts_and_the_study_resumes(tmp_path):
    root, s, settle_meta = _signal_study_during_the_settle(
        tmp_path, signal.SIGTERM, 128 + signal.SIGTERM
    )
    assert _wait_for(lambda: _processes_in(root) == [], timeout=10), _processes_in(root)
    meta = json.loads(settle_meta.read_text())
    assert meta["status"] == "failed" and "SIGTERM" in meta["error"], meta
    # the runner says why it stopped, not only meta.json
    text = (tmp_path / "run.log").read_text()
    assert (
        "intruder.study: stopped: the runner got SIGTERM; every LIGGGHTS run it started was ended"
        in text
    )
    assert "Traceback" not in text, text
    assert (
        s.manifest() == {} and not (root / "packings" / "p00").exists()
    )  # nothing partial accepted
    # resumes cleanly: everything runs, and only once
    assert s.run(out=open(tmp_path / "resume.log", "w")) == 0
    assert s.pending() == [] and len(s.manifest()) == 3


@pytest.mark.slow
@needs_driver
def test_kill_minus_nine_during_a_drag_loses_nothing_and_accepts_nothing_partial(tmp_path):
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    proc = _start(root, tmp_path / "run.log")
    drag_meta = root / "k1000_v1" / ".p00.part" / "meta.json"
    assert _wait_for(lambda: _running_pid(drag_meta) is not None), (
        tmp_path / "run.log"
    ).read_text()
    child = _running_pid(drag_meta)
    settle_entry = s.manifest()["packings/p00"]
    proc.kill()  # the runner alone: its LIGGGHTS must not live on
    proc.wait()
    assert _wait_for(lambda: not _alive(child), timeout=10), f"LIGGGHTS {child} outlived its runner"
    assert _wait_for(lambda: _processes_in(root) == [], timeout=10), _processes_in(root)
    assert json.loads(drag_meta.read_text())["status"] == "running"  # died half-way
    assert "k1000_v1/p00" not in s.manifest() and not (root / "k1000_v1" / "p00").exists()
    assert [r.key for r in s.pending()] == ["k1000_v1/p00", "k1000_v2/p00"]
    log = tmp_path / "resume.log"
    assert s.run(out=open(log, "w")) == 0
    assert (
        s.pending() == [] and s.manifest()["packings/p00"] == settle_entry
    )  # 0 runs lost or redone
    assert (
        not drag_meta.parent.exists()
    )  # the dead run's folder was cleared, the redone one renamed
    assert json.loads((root / "k1000_v1" / "p00" / "meta.json").read_text())["status"] == "ok"


def test_a_live_run_folder_is_refused_and_a_dead_one_cleared(tmp_path):
    """What a resumed study or the diagnosis's cache finds in a folder whose meta says running."""
    folder = tmp_path / "run"
    folder.mkdir()
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        import platform

        write_json_atomic(
            folder / "meta.json",
            {
                "status": "running",
                "pid": sleeper.pid,
                "host": platform.node(),
                "started": "now",
                "pid_start": process_start_time(sleeper.pid),
            },
        )
        with pytest.raises(
            RuntimeError, match=f"still going on in this folder \\(pid {sleeper.pid} on"
        ):
            check_run_folder(folder)
    finally:
        sleeper.kill()
        sleeper.wait()
    assert "dead run" in check_run_folder(folder)
    assert not folder.exists()


@pytest.mark.slow
@needs_driver
def test_sigterm_to_a_diagnosis_leaves_no_liggghts_and_its_cache_resumes(tmp_path):
    """The diagnosis starts its runs through run_stage too: SIGTERM ends its LIGGGHTS, and
    the half-made cache folder is not taken as finished by the next diagnosis."""
    cache = tmp_path / "cache"
    env = dict(os.environ, PYTHONPATH=str(POSTPROC))
    proc = subprocess.Popen(
        [
            PY,
            "-m",
            "intruder.diagnosis",
            str(_valid_recording(tmp_path)),
            "--out",
            str(tmp_path / "out"),
            "--cache",
            str(cache),
        ],
        cwd=POSTPROC,
        stdin=subprocess.DEVNULL,
        stdout=open(tmp_path / "log.txt", "wb"),
        stderr=subprocess.STDOUT,
        env=env,
    )
    metas = lambda: [
        m for m in cache.glob("*/packings/*/meta.json") if _running_pid(m)
    ]  # noqa: E731
    assert _wait_for(lambda: bool(metas()), timeout=60), (tmp_path / "log.txt").read_text()
    meta = metas()[0]
    child = _running_pid(meta)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert _wait_for(
        lambda: not _alive(child), timeout=10
    ), f"LIGGGHTS {child} outlived the diagnosis"
    assert _wait_for(lambda: _processes_in(cache) == [], timeout=10), _processes_in(cache)
    # the half-made folder is never taken as finished: either marked failed by the diagnosis
    # (its SIGTERM handler ends the child, run_stage records the exit) or found dead
    status = json.loads(meta.read_text())["status"]
    assert status != "ok"
    assert status == "failed" or "dead run" in (check_run_folder(meta.parent) or ""), status


@needs_driver
def test_meta_json_carries_liggghts_own_error_line(tmp_path):
    """A packing file that is no restart file: LIGGGHTS stops on one rank (Error::one, then
    MPI_Abort); run_stage's meta.json holds that ERROR line, not Open MPI's banner."""
    bad = tmp_path / "not_a.restart"
    bad.write_bytes(b"this is not a restart file\n" * 100)
    meta = run_stage("drag", tmp_path / "drag", {**SMALL_BED, "packing": bad})
    assert meta["status"] == "failed" and meta["exit_code"] != 0
    assert meta["error"].startswith("ERROR"), meta["error"]
    assert json.loads((tmp_path / "drag" / "meta.json").read_text())["error"] == meta["error"]
    assert meta["pid"] > 0 and "runner_pid" in meta


@pytest.mark.slow
@needs_driver
def test_ctrl_c_to_a_running_study_ends_its_liggghts_without_a_traceback(tmp_path):
    """A child in its own process group does not get the terminal's SIGINT: the runner ends it."""
    root, s, _ = _signal_study_during_the_settle(tmp_path, signal.SIGINT, 130)
    text = (tmp_path / "run.log").read_text()
    assert "Traceback" not in text and "interrupted (SIGINT)" in text, text
    assert s.manifest() == {}


@needs_driver
def test_cpu_time_wrapper_takes_its_run_along_when_killed(tmp_path):
    """scripts/cpu-time-wrapper.sh (the reconciliation's driver) forks the LIGGGHTS run; a
    kill -9 of the wrapper must end the run too (PR_SET_PDEATHSIG), not leave it running."""
    deck = tmp_path / "long.in"
    deck.write_text("\n".join(grain_deck([], run=200_000_000)) + "\n")
    wrapper = REPO / "scripts" / "cpu-time-wrapper.sh"
    with open(tmp_path / "screen.txt", "w") as screen:
        p = subprocess.Popen(
            ["bash", str(wrapper), "-in", str(deck), "-log", str(tmp_path / "log")],
            cwd=tmp_path,
            stdout=screen,
            stderr=subprocess.STDOUT,
            env=dict(os.environ, INTRUDER_DRIVER=str(DRIVER)),
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "Step" not in (tmp_path / "screen.txt").read_text():
            time.sleep(0.2)  # the run is stepping
        run = [
            int(x)
            for x in subprocess.run(
                ["pgrep", "-P", str(p.pid)], capture_output=True, text=True
            ).stdout.split()
        ]
        assert len(run) == 1, run
        os.kill(p.pid, signal.SIGKILL)
        p.wait(10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and os.path.exists(f"/proc/{run[0]}"):
            time.sleep(0.1)
        assert not os.path.exists(f"/proc/{run[0]}"), "the LIGGGHTS run outlived its wrapper"
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_atomic_json_two_writers_of_one_path(tmp_path):
    """Two processes writing one JSON file at once (two diagnoses sharing a cache both write its
    setup.json): neither fails on the other's temporary file, the file is always one whole
    document, and no temporary file is left behind."""
    target = tmp_path / "setup.json"
    code = (
        "import sys; from pathlib import Path; from intruder.files import write_json_atomic\n"
        "for i in range(300):\n"
        "    write_json_atomic(Path(sys.argv[1]), {'writer': sys.argv[2], 'i': i, 'pad': 'x' * 4000})\n"
    )
    env = dict(os.environ, PYTHONPATH=str(REPO / "postproc"))
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(target), w],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for w in "ab"
    ]
    seen = set()
    while any(p.poll() is None for p in procs):
        if target.exists():
            seen.add(json.loads(target.read_text())["writer"])
    for p in procs:
        _, err = p.communicate()
        assert p.returncode == 0, err
    assert json.loads(target.read_text())["i"] == 299
    assert seen <= {"a", "b"}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["setup.json"]
