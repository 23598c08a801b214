"""intruder.tables: the one Markdown table writer."""
import pandas as pd

from intruder.tables import markdown


def test_one_row_per_record_text_kept_and_pipes_escaped():
    md = markdown(
        [{"claim": "max |F|", "ours": "4.10", "n": 3}, {"claim": "b", "ours": "1.0000", "n": 12}]
    )
    lines = md.splitlines()
    assert len(lines) == 4 and md.endswith("\n")
    assert [c.strip() for c in lines[0].strip("|").split("|")] == ["claim", "ours", "n"]
    assert set(lines[1]) <= set("|:- ")
    cells = [c.strip() for c in lines[2].strip("|").split(" | ")]
    assert cells == ["max \\|F\\|", "4.10", "3"]  # a | in a cell cannot split it; text as written
    assert "1.0000" in lines[3]


def test_pivot_index_becomes_the_first_column():
    p = pd.DataFrame({"K": [100, 1000], "V": [1, 1], "w": [3.0, 1.5]}).pivot_table(
        index="K", columns="V", values="w"
    )
    lines = markdown(p, index="K \\ V", floatfmt=".1f").splitlines()
    assert [c.strip() for c in lines[0].strip("|").split("|")] == ["K \\ V", "1"]
    assert [c.strip() for c in lines[2].strip("|").split("|")] == ["100", "3.0"]
    assert [c.strip() for c in lines[3].strip("|").split("|")] == ["1000", "1.5"]


def test_a_table_without_rows_is_its_header():
    lines = markdown([], columns=["effect", "fitted"]).splitlines()
    assert len(lines) == 2
    assert [c.strip() for c in lines[0].strip("|").split("|")] == ["effect", "fitted"]
    assert set(lines[1]) <= set("|:- ") and lines[1].count("|") == 3


def test_rows_of_cells_under_given_headers():
    lines = markdown([["a", "0.50"], ["b", "12"]], columns=["effect", "value"]).splitlines()
    assert [c.strip() for c in lines[0].strip("|").split("|")] == ["effect", "value"]
    assert [c.strip() for c in lines[2].strip("|").split("|")] == ["a", "0.50"]  # text as written
    assert [c.strip() for c in lines[3].strip("|").split("|")] == ["b", "12"]
