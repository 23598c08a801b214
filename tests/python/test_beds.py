"""intruder.paper.beds: the claims tables of several reports side by side. Two synthetic
studies that differ in one statement by construction (claims_world's counter-example of that
statement) differ in that statement's row alone."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import claims_world as W
from intruder.paper import beds
from intruder.paper import claims as C

POSTPROC = Path(__file__).resolve().parents[2] / "postproc"
KEY = sorted(W.COUNTERS)[0]  # a statement with a counter-example


def _report(folder: Path, world: dict) -> Path:
    folder.mkdir(parents=True)
    C.evaluate(C.Evidence(**world))[C.CSV_COLUMNS].to_csv(folder / "claims.csv", index=False)
    return folder


def test_two_studies_differ_in_the_statement_that_was_changed_alone(tmp_path):
    a = _report(tmp_path / "a", W.world())
    b = _report(tmp_path / "b", W.COUNTERS[KEY](W.world()))
    reports = {"first": beds.read_report(a), "second": beds.read_report(b)}
    table = beds.compare(reports)
    assert len(table) == len(C.CLAIMS)
    assert table.loc[table["differs"], "key"].tolist() == [KEY]
    row = table.set_index("key").loc[KEY]
    assert row["first"].startswith("yes") and row["second"].startswith("no")


def test_the_command_writes_the_tally_and_refuses_bad_reports(tmp_path):
    a = _report(tmp_path / "a", W.world())
    b = _report(tmp_path / "b", W.COUNTERS[KEY](W.world()))
    out = tmp_path / "beds.md"

    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "intruder.paper.beds", *args],
            cwd=POSTPROC,
            capture_output=True,
            text=True,
        )

    p = run("--report", f"A={a}", "--report", f"B={b}", "--out", str(out))
    assert p.returncode == 0, p.stderr
    text = out.read_text()
    assert f"## Statements whose verdict differs (1 of {len(C.CLAIMS)})" in text
    assert "Traceback" not in p.stderr
    p = run("--report", f"A={a}", "--out", str(out))
    assert p.returncode == 2 and "give two or more reports" in p.stderr
    p = run("--report", f"A={a}", "--report", f"B={tmp_path}", "--out", str(out))
    assert p.returncode == 2 and f"{tmp_path}: no claims.csv" in p.stderr
    p = run("--report", f"A={a}", "--report", "B", "--out", str(out))
    assert p.returncode == 2 and "expected NAME=FOLDER" in p.stderr
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "claims.csv").write_text("key,verdict\nx,reproduced\n")
    p = run("--report", f"A={a}", "--report", f"C={tmp_path / 'c'}", "--out", str(out))
    assert p.returncode == 2 and "lacks the column(s) section" in p.stderr
