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

from intruder import runs
from intruder.study import runner as study

REPO = Path(__file__).resolve().parents[2]
POSTPROC = REPO / "postproc"
DRIVER = runs.find_driver()
INPUTS = REPO / "inputs"
PY = sys.executable

needs_driver = pytest.mark.skipif(not DRIVER.exists(), reason="build/liggghts-intruder not built")

# the smallest useful programme (as test_study): one packing of the CI bed, one K, two rates
TINY = {"setup": "parametric", "rates": [1.0, 2.0], "stiffnesses": [1000], "packings": 1,
        "variables": {**study.SMALL_BED, "x_stop_d": 3}}
SMALL_BED = {"setup": "parametric", **study.SMALL_BED}


def batch(cmd: list[str], cwd: Path, log: Path, timeout: float = 120, env: dict | None = None):
    """Run `cmd` as a batch job: no stdin, stdout+stderr into `log`. (exit status, log text)."""
    full_env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                    PYTHONPATH=str(POSTPROC), **(env or {}))
    with open(log, "wb") as f:
        p = subprocess.Popen(cmd, cwd=cwd, stdin=subprocess.DEVNULL, stdout=f, stderr=subprocess.STDOUT,
                             env=full_env, start_new_session=True)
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
    door: str            # style | deck | recording | diagnose | study
    input: object        # what the door gets (deck lines, -var dict, CSV text, argv, ...)
    status: int
    fragment: str
    extra: dict = field(default_factory=dict)

    def __str__(self):
        return self.id


def grain_deck(lines: list[str], boundary: str = "p p f", box: float = 0.1, run: int = 10,
               gravity: bool = False) -> list[str]:
    """One resting 10 mm grain (the intruder, group intr) in a `box` m cube, then `lines`, run."""
    d = ["atom_style granular", "atom_modify map array", f"boundary {boundary}", "newton off",
         "communicate single vel yes", "units si", f"region box block 0 {box} 0 {box} 0 {box} units box",
         "create_box 1 box", "neighbor 0.002 bin", "neigh_modify delay 0",
         "fix m1 all property/global youngsModulus peratomtype 1e8",
         "fix m2 all property/global poissonsRatio peratomtype 0.3",
         "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
         "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
         "pair_style gran model hertz tangential history", "pair_coeff * *", "timestep 1e-5",
         f"create_atoms 1 single {box / 2} {box / 2} {box / 2}", "set atom 1 diameter 0.01 density 2650",
         "group intr id 1", "fix integr all nve/sphere"]
    if gravity:
        d.append("fix grav all gravity 9.81 vector 0 0 -1")
    return d + lines + ([f"run {run}"] if run else [])


SPRING = "fix pull intr virtual/spring "
VS = "ERROR: Fix virtual/spring: "
STYLE_ROWS = [Row(f"spring_{i}", "style", grain_deck([SPRING + a]), 1, VS + f) for i, (a, f) in enumerate([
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
    ("k 100 velocity 1 guide 0.09 0.05", "keyword 'guide' needs three coordinates GX GY GZ (m)"),
    ("k 100 velocity 1 guide 0.09 wall 0.05", "guide y must be a number (m), got 'wall'"),
    ("k 100 velocity 1 guide 0.05 0.05 0.05", "the intruder reached the guide point"),
    ("k 1000 velocity 1 k 5", "keyword 'k' is given twice (k 1000 ... k 5)"),
    ("k 100 velocity 1 velocity 2", "keyword 'velocity' is given twice"),
    ("k 100 velocity 1 cable yes cable no", "keyword 'cable' is given twice"),
    ("k 100 velocity 1 tmax 1e-4", "|T| = "),
])] + [
    Row("spring_empty_group", "style", grain_deck(["group none id 2", "fix pull none virtual/spring k 1 velocity 1"]),
        1, VS + "group 'none' has no atoms"),
]

WORK = "compute w intr intruder/work "
CW = "ERROR: Compute intruder/work: "
STYLE_ROWS += [Row(f"work_{i}", "style", grain_deck([SPRING + "k 100 velocity 1", WORK + a]), 1, CW + f)
               for i, (a, f) in enumerate([
                   ("", "missing keyword 'spring'"),
                   ("spring nope", "no fix with ID 'nope'"),
                   ("spring integr", "fix 'integr' is of style 'nve/sphere', not virtual/spring"),
                   ("spring pull work total", "work must be energy or literal, got 'total'"),
                   ("spring pull audit maybe", "audit must be yes or no, got 'maybe'"),
                   ("spring pull every 10", "unknown keyword 'every'"),
                   ("spring pull audit yes audit no", "keyword 'audit' is given twice"),
                   ("spring pull spring pull", "keyword 'spring' is given twice"),
                   ("spring", "keyword 'spring' needs a value"),
               ])]

CHAINS = "compute c all force/chains "
CC = "ERROR: Compute force/chains: "
STYLE_ROWS += [Row(f"chains_{i}", "style", grain_deck([CHAINS + a]), 1, CC + f) for i, (a, f) in enumerate([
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
    ("intruder intr every 10 every 20", "keyword 'every' is given twice (every 10 ... every 20)"),
    ("intruder intr contacts sometimes", "contacts must be recompute or store, got 'sometimes'"),
])] + [
    # contacts recompute needs the pair style's one compute pair/gran/local slot
    Row("chains_pair_local_taken", "style",
        grain_deck(["compute pgl all pair/gran/local id force", CHAINS + "intruder intr"]), 1,
        "ERROR: Compute force/chains (contacts recompute): the granular pair style serves one "
        "compute pair/gran/local and another one holds it; remove that compute"),
    Row("chains_two_recompute", "style",
        grain_deck([CHAINS + "intruder intr", "compute c2 all force/chains intruder intr"]), 1,
        "ERROR: Compute force/chains (contacts recompute): another compute force/chains with contacts "
        "recompute holds the granular pair style's one compute pair/gran/local slot; give this one "
        "contacts store"),
]

WIN = "compute win all intruder/window "
CI = "ERROR: Compute intruder/window: "
STYLE_ROWS += [Row(f"window_{i}", "style", grain_deck([WIN + a], gravity=True), 1, CI + f)
               for i, (a, f) in enumerate([
                   ("delta 0.01", "missing keyword 'intruder'"),
                   ("intruder nope", "no group 'nope'"),
                   ("intruder intr delta 0", "delta must be a positive number, got '0'"),
                   ("intruder intr width -1", "width must be a positive number, got '-1'"),
                   ("intruder intr above abc", "above must be a positive number, got 'abc'"),
                   ("intruder intr stress maybe", "stress must be yes or no, got 'maybe'"),
                   ("intruder intr axis 3", "axis must be x, y or z, got '3'"),
                   ("intruder intr width 6 width 8", "keyword 'width' is given twice"),
               ])] + [
    # a window wider than the walled box (12 x 10 mm in a 100 mm box) would count empty space
    Row("window_wider_than_walls", "style",
        grain_deck(["fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0",
                    WIN + "intruder intr delta 0.01 width 12", "thermo_style custom step c_win[1]"],
                   boundary="f f f", gravity=True), 1,
        CI + "the window (width 12 delta = 0.12 m, centred on the intruder at x = 0.05 m) reaches outside "
        "the walled box (0 .. 0.1 m) in x"),
    Row("window_no_gravity", "style", grain_deck([WIN + "intruder intr", "thermo_style custom step c_win[1]"]),
        1, "needs exactly one fix gravity"),
    # the error command and its path checks
    Row("error_message", "style", grain_deck(['error "stop here: the deck says so"']), 1,
        "ERROR: stop here: the deck says so"),
    Row("error_unless_file", "style", grain_deck(['error unless_file /nonexistent/x.in "no file /nonexistent/x.in"']),
        1, "ERROR: no file /nonexistent/x.in"),
    Row("error_unless_dir", "style", grain_deck(['error unless_dir /nonexistent "no folder /nonexistent"']),
        1, "ERROR: no folder /nonexistent"),
    Row("error_unless_file_usage", "style", grain_deck(["error unless_file"]), 1, "error: usage: error unless_file"),
    Row("error_unless_file_passes", "style", grain_deck([f'error unless_file {INPUTS}/drag.in "missing"',
                                                         'print "checked: drag.in is there"']), 0,
        "checked: drag.in is there"),
    Row("error_unless_in", "style", grain_deck(['error unless_in epsd9 "cdt epsd2" "law must be cdt or epsd2"']),
        1, "ERROR: law must be cdt or epsd2"),
    Row("error_unless_in_passes", "style", grain_deck(['error unless_in epsd2 "cdt epsd2" "never said"',
                                                       'print "checked: epsd2 is a law"']), 0,
        "checked: epsd2 is a law"),
    Row("error_unless_in_usage", "style", grain_deck(['error unless_in epsd2 "cdt epsd2"']), 1,
        "error: usage: error unless_in VALUE"),
    # LIGGGHTS' own Error::one (one rank, then MPI_Abort): the message reaches the file
    Row("read_restart_missing", "style", ["atom_style granular", "read_restart /nonexistent.restart"], 1,
        "ERROR on proc 0: Cannot open restart file /nonexistent.restart"),
    Row("include_missing", "style", ["print 'before the include'", "include /nonexistent/setup.in"], 1,
        "Cannot open input script /nonexistent/setup.in"),
    Row("read_restart_missing_2_ranks", "style", ["atom_style granular", "read_restart /nonexistent.restart"],
        1, "Cannot open restart file /nonexistent.restart", {"ranks": 2}),
]

# restart: what the command says wins, what it leaves out continues, and the log says which
RESTART_FIRST = grain_deck([SPRING + "k 100 velocity 1 tmax 0.2"], run=10) + ["write_restart spring.restart"]


def restart_deck(fix_args: str, run: int = 10) -> list[str]:
    return ["atom_style granular", "atom_modify map array", "newton off", "communicate single vel yes",
            "read_restart spring.restart",
            "fix m1 all property/global youngsModulus peratomtype 1e8",
            "fix m2 all property/global poissonsRatio peratomtype 0.3",
            "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
            "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
            "pair_style gran model hertz tangential history", "pair_coeff * *", "timestep 1e-5",
            "fix integr all nve/sphere", SPRING + fix_args, f"run {run}"]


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
        (size,) = struct.unpack("i", data[at - 4:at])
        assert size == 19 * 8, size  # version 4: 19 fields
        record = struct.pack("d", version) + data[at + 8:at + doubles * 8]
        path.write_bytes(data[:at - 4] + struct.pack("i", doubles * 8) + record + data[at + size:])
    return patch


STYLE_ROWS += [
    Row("restart_version3_read", "style", restart_deck("k 100 velocity 1"), 0,
        "continues from the restart file: tether 0.0501 m, 0.0001 s elapsed, W_spring",
        {"first": RESTART_FIRST, "patch": _older_record(3.0, 15)}),
    Row("restart_version3_keeps_tmax", "style", restart_deck("k 100 velocity 1"), 0, ", tmax 0.2 N",
        {"first": RESTART_FIRST, "patch": _older_record(3.0, 15)}),
    Row("restart_version2_has_no_tmax", "style", restart_deck("k 100 velocity 1"), 0, ", tmax none",
        {"first": RESTART_FIRST, "patch": _older_record(2.0, 14)}),
    Row("restart_tether3d_differs", "style", restart_deck("k 100 velocity 1 tether3d yes"), 1,
        "ERROR: Fix virtual/spring: tether3d differs from the restart file", {"first": RESTART_FIRST}),
    Row("restart_unknown_version", "style", restart_deck("k 100 velocity 1"), 1,
        "ERROR: Fix virtual/spring: restart data of an unknown version 7 (this package reads versions 2, 3 and 4)",
        {"first": RESTART_FIRST, "patch": _version_7}),
    Row("restart_explicit_tether_wins", "style", restart_deck("k 100 velocity 1 tether 0.07 tmax 10"), 0,
        "WARNING: Fix virtual/spring: tether 0.07 m given explicitly replaces the restart file's tether",
        {"first": RESTART_FIRST}),
    Row("restart_keeps_tmax", "style", restart_deck("k 100 velocity 1"), 0,
        "continues from the restart file: tether 0.0501 m, 0.0001 s elapsed", {"first": RESTART_FIRST}),
    Row("restart_says_tmax", "style", restart_deck("k 100 velocity 1"), 0, ", tmax 0.2 N", {"first": RESTART_FIRST}),
    Row("restart_tmax_still_applies", "style", restart_deck("k 100 velocity 1", run=6000), 1,
        "exceeds tmax = 0.2 N", {"first": RESTART_FIRST}),
]

# the decks, with -var settings (a packing of the small bed is made once for the drag rows)
DECK_ROWS = [Row(f"deck_{name}", "deck", (stage, v), 1, f if f.startswith("ERROR") else "ERROR: " + f)
             for name, stage, v, f in [
    ("settle_setup", "settle", {"setup": "wrong"},
     "settle.in: no file {inputs}/setup_wrong.in: setup must be parametric or calibration (got wrong)"),
    ("settle_inputs", "settle", {"inputs": "/nonexistent"},
     "settle.in: no file /nonexistent/setup_parametric.in: setup must be parametric or calibration (got parametric), "
     "inputs the folder of the decks (got /nonexistent)"),
    ("settle_out", "settle", {"out": "/nonexistent/out"},
     "settle.in: the output folder out = /nonexistent/out does not exist or is not writable"),
    ("settle_seed_not_prime", "settle", {"seed": "10000", **SMALL_BED},
     "ERROR on proc 0: Random number generation: It is required that the random seed value is > 10000 "
     "and a prime number"),
    ("drag_setup", "drag", {"setup": "calibrated", "packing": "{packing}"},
     "drag.in: no file {inputs}/setup_calibrated.in"),
    ("drag_packing", "drag", {"packing": "/nonexistent/packing.restart"},
     "drag.in: no packing file /nonexistent/packing.restart"),
    ("drag_packing_folder", "drag", {"packing": "{tmp}"}, "drag.in: no packing file"),
    ("drag_out", "drag", {"packing": "{packing}", "out": "/nonexistent/out"},
     "drag.in: the output folder out = /nonexistent/out does not exist"),
    ("drag_v_zero", "drag", {**SMALL_BED, "packing": "{packing}", "V": "0"},
     "drag.in: V = 0 m/s: the drag rate must be > 0"),
    ("drag_v_negative", "drag", {**SMALL_BED, "packing": "{packing}", "V": "-1"},
     "drag.in: V = -1 m/s: the drag rate must be > 0"),
    ("drag_k_zero", "drag", {**SMALL_BED, "packing": "{packing}", "K": "0"}, "drag.in: K = 0 N/m"),
    ("drag_x_stop_behind", "drag", {**SMALL_BED, "packing": "{packing}", "x_stop_d": "1"},
     "drag.in: x_stop = 0.01 m is not ahead of the intruder"),
    ("drag_x_stop_at_start", "drag", {**SMALL_BED, "packing": "{packing}", "x_stop_d": "0"},
     "drag.in: x_stop = 0 m is not ahead of the intruder"),
    ("drag_tmax", "drag", {**SMALL_BED, "packing": "{packing}", "tmax": "-1"},
     "Fix virtual/spring: tmax must be a positive number (N), got '-1'"),
    ("drag_cable", "drag", {**SMALL_BED, "packing": "{packing}", "cable": "maybe"},
     "Fix virtual/spring: cable must be yes or no, got 'maybe'"),
    ("example_deck_k", "example", {"K": "0"}, "Fix virtual/spring: k must be > 0 (N/m), got '0'"),
]]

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
    ("nan", csv_text("time_s,tension_N", zip(T, np.where(T == T[300], np.nan, F))),
     "column tension_N has 1 missing or non-finite value(s), first at row 302"),
    ("inf", csv_text("time_s,tension_N", zip(T, np.where(T == T[300], np.inf, F))), "non-finite"),
    ("blank_cell", GOOD.replace("\n0.3,", "\n,", 1), "missing or non-finite"),
    ("few", csv_text("time_s,tension_N", zip(T[:50], F[:50])), "50 samples; at least 100 are needed"),
    ("backwards", csv_text("time_s,tension_N", zip(T[::-1], F)), "time_s does not increase (row 3)"),
    ("repeated_time", csv_text("time_s,tension_N", zip(np.repeat(T[::2], 2), F)), "time_s does not increase"),
    ("slow", csv_text("time_s,tension_N", zip(np.arange(0, 10, 0.01), np.linspace(0, 5, 1000))),
     "sampled at 100 Hz; at least 200 Hz are needed"),
    ("two_tension_columns", csv_text("time_s,tension_N,tension_N", zip(T, F, 2 * F)),
     "column(s) tension_N appear more than once"),
    ("two_time_columns", csv_text("time_s,time_s,tension_N", zip(T, T, F)), "column(s) time_s appear more than once"),
    ("ten_second_gap", csv_text("time_s,tension_N", zip(gap, F)), "a gap of 10 s in time_s at row 502"),
]
RECORDING_ROWS = [Row(f"recording_{n}", "recording", text, 2, f) for n, text, f in REC]

# intruder-diagnose's own arguments: exit status 2 before any LIGGGHTS run, naming the argument
DIAGNOSE_ROWS = [Row(f"diagnose_{n}", "diagnose", argv, 2, f) for n, argv, f in [
    ("jobs_zero", ["--jobs", "0"], "--jobs"),
    ("out_is_a_file", ["--out", "{file}"], "--out"),
    ("out_not_writable", ["--out", "{file}/sub"], "--out"),
    ("set_unknown_name", ["--set", "bogus_name=1"], "bogus_name"),
    ("set_not_a_number", ["--set", "K=stiff"], "K"),
    ("set_without_value", ["--set", "K"], "--set"),
    ("unknown_effect", ["--effects", "magic"], "--effects"),
    ("too_few_seeds", ["--seeds", "1"], "--seeds"),
]]

# the study runner and the report
ST = "intruder.study: "
STUDY_ROWS = [Row(f"study_{n}", "study", (setup, argv), status, f) for n, setup, argv, status, f in [
    ("jobs_zero", "ci", ["run", "--study", "{s}", "--jobs", "0"], 2, ST + "--jobs must be >= 1, got 0"),
    ("jobs_negative", "ci", ["run", "--study", "{s}", "--jobs", "-2"], 2, ST + "--jobs must be >= 1, got -2"),
    ("jobs_text", "ci", ["run", "--study", "{s}", "--jobs", "many"], 2, "argument --jobs: invalid int value"),
    ("ranks_negative", "ci", ["run", "--study", "{s}", "--ranks", "-3"], 2, ST + "--ranks must be >= 1, got -3"),
    ("ranks_zero", "ci", ["run", "--study", "{s}", "--ranks", "0"], 2, ST + "--ranks must be >= 1, got 0"),
    ("slurm_ranks_zero", "ci", ["slurm", "--study", "{s}", "--ranks", "0"], 2, ST + "--ranks must be >= 1"),
    ("packing_out_of_range", "ci", ["run", "--study", "{s}", "--packing", "5"], 2,
     ST + "--packing 5: the study has packings 0 .. 0"),
    ("unknown_profile", None, ["run", "--study", "{s}", "--profile", "huge"], 2, "invalid choice: 'huge'"),
    ("study_is_a_file", "file", ["run", "--study", "{s}", "--profile", "ci"], 2, "is a file, not a study folder"),
    ("study_under_a_file", "file", ["run", "--study", "{s}/sub", "--profile", "ci"], 2, "cannot write there"),
    ("status_missing", None, ["status", "--study", "{s}"], 2, "no study there (no study.json)"),
    ("run_missing_without_profile", None, ["run", "--study", "{s}"], 2, "is not a study; give --profile"),
    ("status_of_a_file", "file", ["status", "--study", "{s}"], 2, "no study there"),
    ("another_profile", "ci", ["run", "--study", "{s}", "--profile", "laptop"], 2,
     "holds a different programme ({s}/study.json, profile ci); leave out --profile"),
    ("study_json_corrupt", "study.json={oops", ["status", "--study", "{s}"], 2,
     "study.json is unreadable (JSONDecodeError"),
    ("study_json_truncated", "study.json:truncate", ["run", "--study", "{s}"], 2, "study.json is unreadable"),
    ("study_json_list", "study.json=[1, 2]", ["status", "--study", "{s}"], 2, "study.json does not hold a JSON object"),
    ("study_json_empty_object", "study.json={}", ["status", "--study", "{s}"], 2,
     "no 'setup' in the programme"),
    ("manifest_corrupt", "manifest.json={\"packings/p00\": {", ["status", "--study", "{s}"], 2,
     "manifest.json is unreadable"),
    ("manifest_truncated_run", "manifest.json={\"packings/p00\": {\"status\": \"ok\"", ["run", "--study", "{s}"],
     2, "manifest.json is unreadable"),
    ("manifest_binary", "manifest.json=\u0000\u0001", ["status", "--study", "{s}"], 2, "manifest.json is unreadable"),
    ("status_ok", "ci", ["status", "--study", "{s}"], 0, "0/5 runs finished"),
    ("report_meta_corrupt", "report:meta", ["report"], 2, "meta.json is unreadable"),
    ("report_series_truncated", "report:series_truncated", ["report"], 2, "series.csv is truncated"),
    ("report_series_missing", "report:series_missing", ["report"], 2, "series.csv is missing"),
    ("report_series_binary", "report:series_binary", ["report"], 2, "series.csv is"),
    ("report_out_is_a_file", "report:out_file", ["report"], 2, "--out {tmp}/a_file: cannot be made a folder"),
    ("report_study_missing", "report:no_study", ["report"], 2, "--study {tmp}/s: no such study folder"),
]]

ROWS = STYLE_ROWS + DECK_ROWS + RECORDING_ROWS + DIAGNOSE_ROWS + STUDY_ROWS


def test_the_suite_has_at_least_80_rows_over_the_four_doors():
    doors = {r.door for r in ROWS}
    assert len(ROWS) >= 80 and {"style", "deck", "recording", "study"} <= doors
    assert len({r.id for r in ROWS}) == len(ROWS)


# ------------------------------------------------------------------ running them

@pytest.fixture(scope="module")
def packing(tmp_path_factory):
    if not DRIVER.exists():
        pytest.skip("build/liggghts-intruder not built")
    root = tmp_path_factory.mktemp("packing")
    meta = runs.run_stage("settle", root, {**SMALL_BED, **runs.packing_seeds(0)})
    assert meta["status"] == "ok", meta.get("error")
    return root / "packing.restart"


def _run_style(row: Row, tmp: Path):
    if not DRIVER.exists():
        pytest.skip("build/liggghts-intruder not built")
    if "first" in row.extra:
        (tmp / "in.first").write_text("\n".join(row.extra["first"]) + "\n")
        code, text = batch([str(DRIVER), "-in", "in.first", "-log", "log.first"], tmp, tmp / "first.txt")
        assert code == 0, text[-2000:]
        if "patch" in row.extra:
            row.extra["patch"](tmp / "spring.restart")
    (tmp / "in.row").write_text("\n".join(row.input) + "\n")
    cmd = [str(DRIVER), "-in", "in.row", "-log", "log.row"]
    if row.extra.get("ranks", 1) > 1:
        cmd = ["mpirun", "--oversubscribe", "-np", str(row.extra["ranks"])] + cmd
    return batch(cmd, tmp, tmp / "out.txt")


def _run_deck(row: Row, tmp: Path, packing_path):
    stage, v = row.input
    fmt = {"inputs": str(INPUTS), "tmp": str(tmp), "packing": str(packing_path)}
    variables = {"inputs": str(INPUTS), "out": str(tmp), **{k: str(x).format(**fmt) for k, x in v.items()}}
    row.fragment = row.fragment.format(**fmt)
    deck = REPO / "fix_virtual_spring" / "in.virtual_spring" if stage == "example" else INPUTS / f"{stage}.in"
    cmd = [str(DRIVER), "-in", str(deck), "-log", "log.row"]
    for k, x in (variables.items() if stage != "example" else v.items()):
        cmd += ["-var", k, x]
    return batch(cmd, tmp, tmp / "out.txt")


def _valid_recording(tmp: Path) -> Path:
    path = tmp / "good.csv"
    path.write_text(GOOD)
    return path


def _run_recording(row: Row, tmp: Path):
    path = tmp / "rec.csv"
    if row.input == "<folder>":
        path.mkdir()
    elif isinstance(row.input, bytes):
        path.write_bytes(row.input)
    elif row.input is not None:
        path.write_text(row.input)
    row.fragment = row.fragment.replace("{path}", str(path))
    return batch([PY, "-m", "intruder.diagnosis", str(path), "--out", str(tmp / "out"),
                  "--cache", str(tmp / "cache")], POSTPROC, tmp / "log.txt", timeout=60)


def _run_diagnose(row: Row, tmp: Path):
    afile = tmp / "a_file"
    afile.write_text("not a folder\n")
    argv = [a.format(file=afile) for a in row.input]
    if "--out" not in argv:
        argv += ["--out", str(tmp / "out")]
    # a missing check would start LIGGGHTS: the timeout then fails the row instead of waiting
    return batch([PY, "-m", "intruder.diagnosis", str(_valid_recording(tmp)), "--cache", str(tmp / "cache")]
                 + argv, POSTPROC, tmp / "log.txt", timeout=30)


def _run_study(row: Row, tmp: Path):
    setup, argv = row.input
    s = tmp / "s"
    if setup == "file":
        s.write_text("a file\n")
    elif setup and setup.startswith("report:"):
        case = s / "k1000_v1" / "p00"
        case.mkdir(parents=True)
        kind = setup.split(":")[1]
        (case / "meta.json").write_text('{"status": "ok", "wall' if kind == "meta" else '{"status": "ok"}')
        (case / "drag.txt").write_text("K_N_per_m = 1000\nV_m_per_s = 1\n")
        series = "time_s,tension_N,intruder_x_m\n0,0,0\n0.001,1,0.0001\n0.002,"
        if kind == "series_truncated":
            (case / "series.csv").write_text(series)
        elif kind == "series_binary":
            (case / "series.csv").write_bytes(b"\x00\xff\xfe" * 100)
        out = tmp / "report"
        if kind == "out_file":
            out = tmp / "a_file"
            out.write_text("a file\n")
        if kind == "no_study":
            import shutil
            shutil.rmtree(s)
        row.fragment = row.fragment.replace("{tmp}", str(tmp))
        argv = [PY, "-m", "intruder.paper.report", "--study", str(s), "--out", str(out)]
        return batch(argv, POSTPROC, tmp / "log.txt", timeout=60)
    elif setup:
        study.Study(s, study.PROFILES["ci"])
        if "=" in setup:
            name, text = setup.split("=", 1)
            (s / name).write_text(text)
        elif setup.endswith(":truncate"):
            name = setup.split(":")[0]
            (s / name).write_text((s / name).read_text()[:40])
    row.fragment = row.fragment.replace("{s}", str(s.resolve()) if s.exists() else str(s))
    return batch([PY, "-m", "intruder.study"] + [a.replace("{s}", str(s)) for a in argv], POSTPROC,
                 tmp / "log.txt", timeout=60)


@pytest.mark.parametrize("row", ROWS, ids=str)
def test_row(row: Row, tmp_path, request):
    if row.door == "style":
        code, text = _run_style(row, tmp_path)
    elif row.door == "deck":
        needs = any("{packing}" in str(x) for x in row.input[1].values())
        code, text = _run_deck(row, tmp_path, request.getfixturevalue("packing") if needs else None)
    elif row.door == "recording":
        code, text = _run_recording(row, tmp_path)
    elif row.door == "diagnose":
        code, text = _run_diagnose(row, tmp_path)
    else:
        code, text = _run_study(row, tmp_path)
    assert "Traceback" not in text, text[-3000:]
    assert code == row.status, f"exit status {code}, expected {row.status}:\n{text[-3000:]}"
    assert row.fragment in text, f"{row.fragment!r} not in:\n{text[-3000:]}"
    if row.door in ("style", "deck") and row.status != 0 and (tmp_path / "log.row").exists():
        # nothing cut off: the log holds every command up to the one that failed
        log = (tmp_path / "log.row").read_text(errors="replace")
        assert log.startswith("LIGGGHTS (Version"), log[:200]


@needs_driver
def test_mpi_abort_is_the_executable_s_own(tmp_path):
    """liggghts-intruder defines MPI_Abort (flush, then PMPI_Abort) and exports it, so
    libliggghts.so's calls bind to it; the log of an Error::one holds the failing command."""
    nm = subprocess.run(["nm", "-D", str(DRIVER)], capture_output=True, text=True, check=True).stdout
    assert any(line.split()[-2:] == ["T", "MPI_Abort"] for line in nm.splitlines() if line.strip())
    # 200 echoed commands fill no 4 KiB buffer boundary exactly: every one must be in the log
    lines = ["atom_style granular"] + [f"variable v{i} equal {i}" for i in range(200)] + \
            ["read_restart /nonexistent.restart"]
    (tmp_path / "in.abort").write_text("\n".join(lines) + "\n")
    code, text = batch([str(DRIVER), "-in", "in.abort", "-log", "log.abort"], tmp_path, tmp_path / "out.txt")
    assert code != 0
    assert "ERROR on proc 0: Cannot open restart file /nonexistent.restart" in text
    assert (tmp_path / "log.abort").read_text().rstrip().endswith("read_restart /nonexistent.restart")


# ------------------------------------------------------------------ the runner under stress

def _study_cmd(root: Path, *extra: str) -> list[str]:
    return [PY, "-m", "intruder.study", "run", "--study", str(root), *extra]


def _start(root: Path, log: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(POSTPROC))
    return subprocess.Popen(_study_cmd(root), cwd=POSTPROC, stdin=subprocess.DEVNULL, stdout=open(log, "wb"),
                            stderr=subprocess.STDOUT, env=env)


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
    assert _wait_for(lambda: (root / "locks" / "p00.lock").exists()
                     and "pid" in (root / "locks" / "p00.lock").read_text())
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
    settle_meta = root / "packings" / "p00" / "meta.json"
    assert _wait_for(lambda: _running_pid(settle_meta) is not None), (tmp_path / "run.log").read_text()
    child = _running_pid(settle_meta)
    proc.send_signal(sig)
    assert proc.wait(timeout=60) == exit_status
    assert _wait_for(lambda: not _alive(child), timeout=10), f"LIGGGHTS {child} still running"
    return root, s, settle_meta


@pytest.mark.slow
@needs_driver
def test_sigterm_ends_every_liggghts_and_the_study_resumes(tmp_path):
    root, s, settle_meta = _signal_study_during_the_settle(tmp_path, signal.SIGTERM, 128 + signal.SIGTERM)
    assert _wait_for(lambda: _processes_in(root) == [], timeout=10), _processes_in(root)
    meta = json.loads(settle_meta.read_text())
    assert meta["status"] == "failed" and "SIGTERM" in meta["error"], meta
    assert s.manifest() == {}  # nothing partial accepted
    # resumes cleanly: everything runs, and only once
    assert s.run(out=open(tmp_path / "resume.log", "w")) == 0
    assert s.pending() == [] and len(s.manifest()) == 3


@pytest.mark.slow
@needs_driver
def test_kill_minus_nine_during_a_drag_loses_nothing_and_accepts_nothing_partial(tmp_path):
    root = tmp_path / "s"
    s = study.Study(root, TINY)
    proc = _start(root, tmp_path / "run.log")
    drag_meta = root / "k1000_v1" / "p00" / "meta.json"
    assert _wait_for(lambda: _running_pid(drag_meta) is not None), (tmp_path / "run.log").read_text()
    child = _running_pid(drag_meta)
    settle_entry = s.manifest()["packings/p00"]
    proc.kill()  # the runner alone: its LIGGGHTS must not live on
    proc.wait()
    assert _wait_for(lambda: not _alive(child), timeout=10), f"LIGGGHTS {child} outlived its runner"
    assert _wait_for(lambda: _processes_in(root) == [], timeout=10), _processes_in(root)
    assert json.loads(drag_meta.read_text())["status"] == "running"  # died half-way
    assert "k1000_v1/p00" not in s.manifest()
    assert [r.key for r in s.pending()] == ["k1000_v1/p00", "k1000_v2/p00"]
    log = tmp_path / "resume.log"
    assert s.run(out=open(log, "w")) == 0
    assert s.pending() == [] and s.manifest()["packings/p00"] == settle_entry  # 0 runs lost or redone
    assert json.loads(drag_meta.read_text())["status"] == "ok"


def test_a_live_run_folder_is_refused_and_a_dead_one_cleared(tmp_path):
    """What a resumed study or the diagnosis's cache finds in a folder whose meta says running."""
    folder = tmp_path / "run"
    folder.mkdir()
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        import platform
        runs.write_json_atomic(folder / "meta.json", {"status": "running", "pid": sleeper.pid,
                                                      "host": platform.node(), "started": "now",
                                                      "pid_start": runs._process_start_time(sleeper.pid)})
        with pytest.raises(RuntimeError, match=f"still going on in this folder \\(pid {sleeper.pid} on"):
            runs.check_run_folder(folder)
    finally:
        sleeper.kill()
        sleeper.wait()
    assert "dead run" in runs.check_run_folder(folder)
    assert not folder.exists()


@pytest.mark.slow
@needs_driver
def test_sigterm_to_a_diagnosis_leaves_no_liggghts_and_its_cache_resumes(tmp_path):
    """The diagnosis starts its runs through runs.run_stage too: SIGTERM ends its LIGGGHTS, and
    the half-made cache folder is not taken as finished by the next diagnosis."""
    cache = tmp_path / "cache"
    env = dict(os.environ, PYTHONPATH=str(POSTPROC))
    proc = subprocess.Popen([PY, "-m", "intruder.diagnosis", str(_valid_recording(tmp_path)), "--out",
                             str(tmp_path / "out"), "--cache", str(cache)], cwd=POSTPROC,
                            stdin=subprocess.DEVNULL, stdout=open(tmp_path / "log.txt", "wb"),
                            stderr=subprocess.STDOUT, env=env)
    metas = lambda: [m for m in cache.glob("*/packings/*/meta.json") if _running_pid(m)]  # noqa: E731
    assert _wait_for(lambda: bool(metas()), timeout=60), (tmp_path / "log.txt").read_text()
    meta = metas()[0]
    child = _running_pid(meta)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert _wait_for(lambda: not _alive(child), timeout=10), f"LIGGGHTS {child} outlived the diagnosis"
    assert _wait_for(lambda: _processes_in(cache) == [], timeout=10), _processes_in(cache)
    # the half-made folder is never taken as finished: either marked failed by the diagnosis
    # (its SIGTERM handler ends the child, run_stage records the exit) or found dead
    status = json.loads(meta.read_text())["status"]
    assert status != "ok"
    assert status == "failed" or "dead run" in (runs.check_run_folder(meta.parent) or ""), status


@needs_driver
def test_meta_json_carries_liggghts_own_error_line(tmp_path):
    """A packing file that is no restart file: LIGGGHTS stops on one rank (Error::one, then
    MPI_Abort); run_stage's meta.json holds that ERROR line, not Open MPI's banner."""
    bad = tmp_path / "not_a.restart"
    bad.write_bytes(b"this is not a restart file\n" * 100)
    meta = runs.run_stage("drag", tmp_path / "drag", {**SMALL_BED, "packing": bad})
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
        p = subprocess.Popen(["bash", str(wrapper), "-in", str(deck), "-log", str(tmp_path / "log")],
                             cwd=tmp_path, stdout=screen, stderr=subprocess.STDOUT,
                             env=dict(os.environ, INTRUDER_DRIVER=str(DRIVER)), start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "Step" not in (tmp_path / "screen.txt").read_text():
            time.sleep(0.2)  # the run is stepping
        run = [int(x) for x in subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True,
                                              text=True).stdout.split()]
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
    code = ("import sys; from pathlib import Path; from intruder import runs\n"
            "for i in range(300):\n"
            "    runs.write_json_atomic(Path(sys.argv[1]), {'writer': sys.argv[2], 'i': i, 'pad': 'x' * 4000})\n")
    env = dict(os.environ, PYTHONPATH=str(REPO / "postproc"))
    procs = [subprocess.Popen([sys.executable, "-c", code, str(target), w], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for w in "ab"]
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
