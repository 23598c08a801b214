"""An installed copy works outside the checkout, as a new user gets it: `cmake --install` of
the build to a prefix, the package built as a wheel offline and `pip install`ed (not
editable, --no-build-isolation) into a fresh venv on Debian's /usr/bin/python3 with its
system packages; then, from a folder outside the checkout with only PREFIX/bin and the
venv on PATH, every command does its real work on a tiny case: the ci study, its report,
its study file (read back by xarray alone), status and the SLURM script, a drag's frames as
pictures and a ParaView series, a diagnosis, and a program of one's own linked against the
installed library through find_package and pkg-config."""
import ast
import json
import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder.paths import CHECKOUT

pytestmark = [pytest.mark.driver, pytest.mark.slow]

COMMANDS = ["intruder-study", "intruder-report", "intruder-diagnose", "intruder-figure-chains"]
# a shortened calibration box (40 x 16 cm, 6 cm of cover, 739 grains): a settle and a drag in ~10 s
TINY_BOX = {
    "box_x": "0.4",
    "x_stop_m": "0.3",
    "box_y": "0.16",
    "y_start_m": "0.08",
    "cover": "0.06",
}


def requirement_gaps(imports: set[str], requires: list[str]) -> tuple[set[str], set[str]]:
    """(distributions imported but not declared, declared but never imported) for the
    top-level module names `imports` and the Requires-Dist lines `requires`."""
    owners = metadata.packages_distributions()
    needed = set()
    for name in imports:
        dists = owners.get(name)
        if not dists:
            raise AssertionError(f"import {name}: no installed distribution provides it")
        needed.add(dists[0].lower())
    declared = {re.split(r"[ ;<>=!~\[(]", r, maxsplit=1)[0].lower() for r in requires}
    return needed - declared, declared - needed


def third_party_imports(sources: dict[str, str]) -> set[str]:
    """The top-level modules imported by the Python `sources` {name: text}, less the standard
    library and the package itself."""
    mods = set()
    for text in sources.values():
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                mods |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                mods.add(node.module.split(".")[0])
    return {m for m in mods if m not in sys.stdlib_module_names and m != "intruder"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    if CHECKOUT is None or not (CHECKOUT / "build" / "cmake_install.cmake").exists():
        pytest.skip("needs the checkout's CMake build (build/)")
    root = tmp_path_factory.mktemp("install")
    prefix, venv, wheels = root / "prefix", root / "venv", root / "wheels"
    t0 = time.monotonic()
    subprocess.run(
        ["cmake", "--install", str(CHECKOUT / "build"), "--prefix", str(prefix)],
        check=True,
        capture_output=True,
    )
    subprocess.run(
        ["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(venv)], check=True
    )
    pip = [str(venv / "bin" / "python"), "-m", "pip", "-q", "--no-input"]
    subprocess.run(
        pip
        + [
            "wheel",
            "--no-deps",
            "--no-index",
            "--no-build-isolation",
            "-w",
            str(wheels),
            str(CHECKOUT),
        ],
        check=True,
        capture_output=True,
        cwd=root,
    )
    wheel = next(wheels.glob("liggghts_intruder-*.whl"))
    subprocess.run(pip + ["install", "--no-index", str(wheel)], check=True, capture_output=True)
    seconds = time.monotonic() - t0
    env = {k: v for k, v in os.environ.items() if not k.startswith(("INTRUDER_", "PYTHON"))}
    env["PATH"] = f"{prefix / 'bin'}:{venv / 'bin'}:/usr/bin:/bin"
    outside = root / "work"
    outside.mkdir()
    print(f"installed in {seconds:.1f} s")
    return {
        "prefix": prefix,
        "venv": venv,
        "env": env,
        "cwd": outside,
        "wheel": wheel,
        "seconds": seconds,
    }


def run(installed, *cmd, timeout=600, check=True):
    p = subprocess.run(
        list(map(str, cmd)),
        cwd=installed["cwd"],
        env=installed["env"],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    if check:
        assert (
            p.returncode == 0
        ), f"{cmd}: exit {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


def installed_python(installed, code: str, timeout=600):
    return run(installed, installed["venv"] / "bin" / "python", "-c", code, timeout=timeout)


def test_the_wheel_declares_every_distribution_it_imports(installed):
    with zipfile.ZipFile(installed["wheel"]) as w:
        sources = {n: w.read(n).decode() for n in w.namelist() if n.endswith(".py")}
        meta = next(n for n in w.namelist() if n.endswith(".dist-info/METADATA"))
        fields = [
            line.split(": ", 1) for line in w.read(meta).decode().splitlines() if ": " in line
        ]
    requires = [v for k, v in fields if k == "Requires-Dist"]
    imports = third_party_imports(sources)
    assert {"numpy", "pandas", "tqdm", "xarray", "netCDF4"} <= imports
    missing, unused = requirement_gaps(imports, requires)
    assert (missing, unused) == (
        set(),
        set(),
    ), f"undeclared: {missing}, declared but not imported: {unused}"
    # the check fails on a wheel that forgets one (tqdm, as it once did) or declares one it never imports
    assert requirement_gaps(imports, [r for r in requires if r != "tqdm"])[0] == {"tqdm"}
    assert requirement_gaps(imports, requires + ["requests"])[1] == {"requests"}
    assert dict(fields)["License"] == "GPL-2.0-or-later"
    version = (CHECKOUT / "VERSION").read_text().strip()
    assert dict(fields)["Version"] == version


def test_every_command_prints_the_one_version(installed):
    version = (CHECKOUT / "VERSION").read_text().strip()
    for script in COMMANDS:
        assert shutil.which(script, path=installed["env"]["PATH"]) == str(
            installed["venv"] / "bin" / script
        )
        assert run(installed, script, "--version").stdout.strip() == f"{script} {version}"
    assert run(installed, "liggghts-intruder", "--version").stdout.startswith(
        f"liggghts-intruder {version} "
    )
    code = "import intruder, intruder.paths; print(intruder.__version__, intruder.paths.CHECKOUT)"
    assert installed_python(installed, code).stdout.split() == [
        version,
        "None",
    ]  # not the checkout's
    assert (
        installed["prefix"] / "share" / "doc" / "liggghts-intruder" / "LICENSE"
    ).read_text() == (CHECKOUT / "LICENSE").read_text()


def test_the_installed_driver_lists_the_packages_styles_after_liggghts_own(installed):
    p = run(installed, "liggghts-intruder", "-h", check=False)
    assert p.returncode == 1  # as LIGGGHTS' own -h
    stock, _, ours = p.stdout.partition("Styles of liggghts-intruder")
    assert "* Fix styles" in stock and "virtual/spring" not in stock
    sections = dict(re.findall(r"\* ([^\n]+):\n\n(.*?)\n(?:\n|$)", ours, re.S))
    assert sections["Fix styles"].split() == ["virtual/spring"]
    assert sections["Compute styles"].split() == [
        "intruder/work",
        "force/chains",
        "intruder/window",
    ]
    assert sections["Command styles"].split() == ["error"]
    assert sections[
        "Stock commands replaced by guarded ones of the same syntax (restart_guard.h)"
    ].split() == ["read_restart", "write_restart"]


@pytest.fixture(scope="module")
def ci_study(installed):
    """The ci profile (1 settle, 4 drags on 722 grains) run by the installed intruder-study."""
    t0 = time.monotonic()
    p = run(installed, "intruder-study", "run", "--study", "ci", "--profile", "ci")
    print(f"ci study from the installed copy: {time.monotonic() - t0:.0f} s")
    assert "5/5 k100000_v4/p00: ok" in p.stderr  # progress on stderr
    return installed["cwd"] / "ci"


def test_the_installed_study_runs_with_the_installed_driver_and_decks(installed, ci_study):
    for meta_path in ci_study.glob("*/p00/meta.json"):
        meta = json.loads(meta_path.read_text())
        assert meta["status"] == "ok"
        assert meta["command"][0] == str(installed["prefix"] / "bin" / "liggghts-intruder")
        assert meta["variables"]["inputs"] == str(
            installed["prefix"] / "share" / "liggghts-intruder" / "inputs"
        )
        assert meta["package_version"] == (CHECKOUT / "VERSION").read_text().strip()
    assert json.loads((ci_study / "packings/p00/meta.json").read_text())["grain_count"] == 722
    assert (
        run(installed, "intruder-study", "status", "--study", "ci").stdout.splitlines()[0]
        == f"{ci_study}: 5/5 runs finished"
    )
    script = Path(run(installed, "intruder-study", "slurm", "--study", "ci").stdout.strip())
    text = script.read_text()
    assert f"export INTRUDER_DRIVER={installed['prefix'] / 'bin' / 'liggghts-intruder'}" in text
    assert (
        f"exec {installed['venv'] / 'bin' / 'python'} -m intruder.study run --study {ci_study}"
        in text
    )


def test_the_installed_report_draws_every_figure_and_the_claims(installed, ci_study):
    """The ci profile through to figures and claims (intruder-report of the installed copy)."""
    out = installed["cwd"] / "report"
    run(installed, "intruder-report", "--study", "ci", "--out", out)
    for name in ("fig6_cases", "fig7_froude_solid_fraction", "fig8_maxima", "fig9_work"):
        for ext in ("png", "pdf"):
            assert (out / f"{name}.{ext}").stat().st_size > 1000
    assert (out / "claims.md").read_text().count("| 4.") >= 20
    measures = pd.read_csv(out / "measures.csv")
    assert len(measures) == 4
    assert measures["w_bulk_fraction"].between(0, 1).all()  # a share of the work


def test_the_study_file_is_read_by_xarray_alone_and_holds_series_csv(installed, ci_study):
    """intruder-study export of the installed copy; then Debian's python3, isolated (no venv, no
    package: it cannot import intruder), opens the file with xarray and reads a drag's tension
    at one sample: the value in series.csv, at its time, with its units."""
    p = run(installed, "intruder-study", "export", "--study", "ci")
    nc = ci_study / "study.nc"
    assert p.stdout.startswith(f"wrote {nc}") and nc.stat().st_size > 0
    series = pd.read_csv(ci_study / "k1000_v0.5" / "p00" / "series.csv")
    row = len(series) // 2
    code = f"""
import importlib.util, json, xarray
assert importlib.util.find_spec("intruder") is None
ds = xarray.open_dataset({str(nc)!r})
run = dict(packing=0, K=1000.0, V=0.5)
t = ds.series_time_s.sel(**run)
i = int(abs(t - {series['time_s'].iloc[row]!r}).argmin())
print(json.dumps({{"T": float(ds.series_tension_N.sel(**run)[i]), "t": float(t[i]),
                   "axis": float(ds.time[i]), "dt": ds.attrs["sampling_interval_s"],
                   "units": ds.series_tension_N.attrs["units"], "K_units": ds.K.attrs["units"],
                   "n": int(t.notnull().sum()), "mean_T": float(ds.mean_tension_N.sel(**run)),
                   "source": ds.attrs["source"], "kind": ds.attrs["source_kind"]}}))
"""
    r = subprocess.run(
        ["/usr/bin/python3", "-I", "-c", code],
        capture_output=True,
        text=True,
        cwd=installed["cwd"],
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["T"] == series["tension_N"].iloc[row]  # the value itself, not a rounding of it
    assert got["t"] == series["time_s"].iloc[row]
    assert abs(got["axis"] - got["t"]) <= got["dt"] / 2  # on the common axis at its nearest point
    assert got["n"] == len(series)  # <= 400 rows: nothing downsampled
    assert (got["units"], got["K_units"]) == ("N", "N m-1")
    measures = (
        pd.read_csv(installed["cwd"] / "report" / "measures.csv")
        if (installed["cwd"] / "report" / "measures.csv").exists()
        else None
    )
    if measures is not None:
        case = measures[(measures["K"] == 1000) & (measures["V"] == 0.5)]
        assert got["mean_T"] == pytest.approx(float(case["mean_tension_N"].iloc[0]), rel=1e-12)
    assert got["source"].startswith("liggghts-intruder ") and got["kind"] == "study folder"


def test_the_installed_figure_chains_draws_a_drag_and_writes_its_paraview_series(
    installed, ci_study
):
    """A drag of the ci packing with frames (drag.in -var dump_every 4), drawn by the installed
    intruder-figure-chains without --dt (read from drag.txt): the .pvd has every frame, its
    times those of series.csv, and VTK's reader parses a grain frame with every field."""
    from intruder.study.runner import SMALL_BED

    code = (
        f"from pathlib import Path; from intruder.stage import run_stage; m = "
        f"run_stage('drag', 'frames', {{'setup': 'parametric', "
        f"**{SMALL_BED!r}, 'K': 1000, 'V': 4, 'dump_every': 4, "
        f"'packing': Path('ci/packings/p00/packing.restart').resolve()}}); print(m['status'])"
    )
    assert installed_python(installed, code).stdout.strip() == "ok"
    frames = installed["cwd"] / "frames"
    run(
        installed,
        "intruder-figure-chains",
        "--atoms",
        frames / "atoms.dump",
        "--chains",
        frames / "chains.dump",
        "--out",
        frames / "fig",
        "--pvd",
        frames / "vtk",
        "--force-max",
        "6",
    )
    from PIL import Image

    with Image.open(frames / "fig.png") as im:
        assert round(im.info["dpi"][0]) == 300
    import xml.etree.ElementTree as ET

    sets = [
        d
        for d in ET.parse(frames / "vtk" / "drag.pvd").getroot().iter("DataSet")
        if d.get("part") == "0"
    ]
    steps = [
        int(line)
        for line in re.findall(r"ITEM: TIMESTEP\n(\d+)", (frames / "atoms.dump").read_text())
    ]
    assert len(sets) == len(steps)
    series = pd.read_csv(frames / "series.csv")
    times = np.array([float(d.get("timestep")) for d in sets])
    assert times[0] == 0.0
    assert all(np.min(np.abs(series["time_s"] - t)) < 1e-9 for t in times[1:])
    vtk = pytest.importorskip("vtkmodules.vtkIOXML")
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(frames / "vtk" / sets[-1].get("file")))
    reader.Update()
    data = reader.GetOutput().GetPointData()
    assert reader.GetOutput().GetNumberOfPoints() == 723  # the 722 grains and the intruder
    assert {data.GetArrayName(i) for i in range(data.GetNumberOfArrays())} == {
        "id",
        "type",
        "radius_m",
        "velocity_m_s",
        "force_N",
        "angular_velocity_rad_s",
    }


def test_the_installed_diagnosis_runs_on_a_recording_of_the_model(installed):
    """intruder-diagnose of the installed copy on a tiny calibration box: a recording made from
    the model's own drag of packing 0 (1 kHz, 0.05 N of noise, a 0.1 s lead), which the
    baseline ensemble reproduces, is not called a mismatch; the baseline drags run with the
    installed driver and decks; the report and its figures (300 dpi, intruder.plotstyle) are
    written. Was a FileNotFoundError from an installed copy (the decks looked up without the
    driver)."""
    box = {"setup": "calibration", **{k: float(v) for k, v in TINY_BOX.items()}}
    code = (
        "from pathlib import Path; from intruder.seeds import packing_seeds; "
        f"from intruder.stage import run_stage; import numpy as np, pandas as pd; v = {box!r}; "
        "s = run_stage('settle', 'rec/settle', {**v, **packing_seeds(0)}); "
        "d = run_stage('drag', 'rec/drag', {**v, 'chains_every': 1000000, 'out_of_bed': -20, "
        "'packing': Path('rec/settle/packing.restart').resolve()}); "
        "sr = pd.read_csv('rec/drag/series.csv'); t = np.arange(0, 0.1 + sr.time_s.iloc[-1], 1e-3); "
        "f = np.interp(t - 0.1, sr.time_s, sr.tension_N, left=0.0) "
        "+ np.random.default_rng(7).normal(0, 0.05, len(t)); "
        "pd.DataFrame({'time_s': t, 'tension_N': f}).to_csv('rec.csv', index=False); print(s['status'], d['status'])"
    )
    assert installed_python(installed, code).stdout.split() == ["ok", "ok"]
    args = [a for k, v in TINY_BOX.items() for a in ("--set", f"{k}={v}")]
    t0 = time.monotonic()
    p = run(
        installed,
        "intruder-diagnose",
        "rec.csv",
        "--out",
        "diag",
        "--cache",
        "cache",
        *args,
        "--seeds",
        "8",
        "--max-seeds",
        "8",
        "--effects",
        "sensor_lowpass",
        "--jobs",
        "2",
        timeout=1200,
    )
    print(f"diagnosis from the installed copy: {time.monotonic() - t0:.0f} s")
    assert "model runs to do" in p.stderr  # the tqdm bar of the baseline
    result = json.loads((installed["cwd"] / "diag" / "diagnosis.json").read_text())
    assert result["ensemble"]["n"] == 8
    assert result["mismatch"] is False and result["diagnosis"] == "none", result["diagnosis"]
    assert p.stdout.strip().startswith("intruder-diagnose: mismatch False, diagnosis none")
    from PIL import Image

    with Image.open(installed["cwd"] / "diag" / "recording_vs_baseline.png") as im:
        assert round(im.info["dpi"][0]) == 300
    baseline = next(
        (installed["cwd"] / "cache").glob("calibration-*/drags/baseline/p000/meta.json")
    )
    meta = json.loads(baseline.read_text())
    assert meta["command"][0] == str(installed["prefix"] / "bin" / "liggghts-intruder")
    assert meta["variables"]["inputs"] == str(
        installed["prefix"] / "share" / "liggghts-intruder" / "inputs"
    )


def test_a_program_linked_through_find_package_and_pkg_config_runs_the_styles(installed):
    """tests/install/consumer.cpp, a driver of one's own around lammps_open(), built against the
    installed copy with CMake (find_package(liggghts-intruder)) and with pkg-config, runs the
    installed example deck: its spring's history is byte for byte that of the installed
    liggghts-intruder."""
    prefix, work = installed["prefix"], installed["cwd"] / "consumer"
    deck = prefix / "share" / "liggghts-intruder" / "examples" / "in.virtual_spring"
    assert deck.is_file()
    run(
        installed,
        "cmake",
        "-S",
        CHECKOUT / "tests" / "install",
        "-B",
        work / "cmake",
        f"-DCMAKE_PREFIX_PATH={prefix}",
    )
    run(installed, "cmake", "--build", work / "cmake")
    env = dict(installed["env"], PKG_CONFIG_PATH=str(prefix / "lib" / "pkgconfig"))
    flags = subprocess.run(
        ["pkg-config", "--cflags", "--libs", "liggghts-intruder"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    (work / "pc").mkdir(parents=True)
    subprocess.run(
        [
            "g++",
            "-o",
            str(work / "pc" / "consumer"),
            str(CHECKOUT / "tests" / "install" / "consumer.cpp"),
            *flags,
        ],
        check=True,
        capture_output=True,
    )
    outputs = {}
    for name, cmd in (
        ("driver", ["liggghts-intruder", "-in", deck]),
        ("cmake", [work / "cmake" / "consumer", deck]),
        ("pkg-config", [work / "pc" / "consumer", deck]),
    ):
        out = work / f"run-{name}"
        out.mkdir()
        p = subprocess.run(
            [*map(str, cmd), "-var", "out", str(out), "-log", str(out / "log")],
            cwd=out,
            env=installed["env"],
            stdout=open(out / "screen", "w"),
            stderr=subprocess.STDOUT,
        )
        assert p.returncode == 0, (out / "screen").read_text()[-2000:]
        outputs[name] = (out / "spring.series").read_bytes()
    rows = outputs["driver"].decode().splitlines()
    assert rows[-1].split()[:2] == [
        "19000",
        "0.38",
    ]  # the deck's whole drag, 19 000 steps of 2e-5 s
    assert outputs["cmake"] == outputs["driver"] and outputs["pkg-config"] == outputs["driver"]
    assert "consumer: liggghts-intruder " in (work / "run-cmake" / "screen").read_text()
