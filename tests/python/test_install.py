"""An installed copy works outside the checkout: `cmake --install` of the build to a
prefix, a non-editable `pip install --no-build-isolation` into a fresh venv (on Debian's
/usr/bin/python3 with its system packages, offline), then from a folder outside the
checkout the console scripts start and a settle runs with the installed driver and the
installed decks (<prefix>/share/liggghts-intruder/inputs), found from PATH alone."""
import json
import os
import shutil
import subprocess

import pytest

from intruder import runs

pytestmark = [pytest.mark.driver, pytest.mark.slow]

SMALL_BED = {"setup": "parametric", "n_cells_x": 8, "n_cells_y": 8, "cover": 0.06,
             "z_start": 0.04, "x_start": 2, "y_start": 4, "x_stop_d": 5}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    if runs.CHECKOUT is None or not (runs.CHECKOUT / "build" / "cmake_install.cmake").exists():
        pytest.skip("needs the checkout's CMake build (build/)")
    root = tmp_path_factory.mktemp("install")
    prefix, venv = root / "prefix", root / "venv"
    subprocess.run(["cmake", "--install", str(runs.CHECKOUT / "build"), "--prefix", str(prefix)],
                   check=True, capture_output=True)
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "--no-index", "--no-build-isolation",
                    str(runs.CHECKOUT)], check=True, capture_output=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("INTRUDER_", "PYTHON"))}
    env["PATH"] = f"{prefix / 'bin'}:{venv / 'bin'}:/usr/bin:/bin"
    outside = root / "work"
    outside.mkdir()
    return prefix, venv, env, outside


@pytest.mark.parametrize("script", ["intruder-study", "intruder-report", "intruder-diagnose",
                                    "intruder-figure-chains"])
def test_console_scripts_start_outside_the_checkout(installed, script):
    prefix, venv, env, outside = installed
    p = subprocess.run([script, "--help"], cwd=outside, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: " + script)
    assert shutil.which(script, path=env["PATH"]) == str(venv / "bin" / script)


def test_the_installed_copy_runs_a_settle_with_the_installed_decks(installed):
    prefix, venv, env, outside = installed
    code = ("from intruder import runs; import json, sys; "
            f"m = runs.run_stage('settle', 'p00', {{**{SMALL_BED!r}, **runs.packing_seeds(0)}}); "
            "print(json.dumps({'checkout': str(runs.CHECKOUT), 'meta': m}))")
    p = subprocess.run([str(venv / "bin" / "python"), "-c", code], cwd=outside, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["checkout"] == "None"  # the installed copy, not the checkout's sources
    meta = out["meta"]
    assert meta["status"] == "ok", meta.get("error")
    assert meta["command"][0] == str(prefix / "bin" / "liggghts-intruder")
    assert meta["variables"]["inputs"] == str(prefix / "share" / "liggghts-intruder" / "inputs")
    assert meta["grain_count"] > 100  # an 8 x 8 bed under 6 cm of cover
    assert (outside / "p00" / "packing.restart").stat().st_size > 10_000
