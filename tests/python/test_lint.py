"""The Python sources are formatted by black (pyproject.toml's [tool.black]) and pass flake8
(setup.cfg's [flake8]): pyflakes' undefined names and unused imports, pycodestyle, 120 columns.
scripts/setup.sh installs both (Debian's black and python3-flake8)."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SOURCES = ["postproc", "benchmarks", "tests/python"]


def test_flake8_finds_nothing():
    p = subprocess.run(
        [sys.executable, "-m", "flake8", *SOURCES], cwd=REPO, capture_output=True, text=True
    )
    assert (
        "No module named flake8" not in p.stderr
    ), "python3-flake8 is missing: bash scripts/setup.sh"
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]


def test_flake8_sees_an_undefined_name_and_a_long_line(tmp_path):
    """The configuration is the one read (setup.cfg) and it can fail."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    return hashlib.sha256(b'')\n\n\nx = '" + "y" * 130 + "'\n")
    p = subprocess.run(
        [sys.executable, "-m", "flake8", "--config", str(REPO / "setup.cfg"), str(bad)],
        capture_output=True,
        text=True,
    )
    assert p.returncode != 0
    assert "F821 undefined name 'hashlib'" in p.stdout and "E501" in p.stdout, p.stdout


def test_black_would_change_nothing():
    black = shutil.which("black")
    if black is None:
        pytest.fail("black is missing: bash scripts/setup.sh installs it")
    p = subprocess.run(
        [black, "--check", "--quiet", *SOURCES], cwd=REPO, capture_output=True, text=True
    )
    assert p.returncode == 0, "black would reformat:\n" + p.stderr[-4000:]
