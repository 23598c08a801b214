"""intruder.schema: every channel name it gives is one inputs/drag.in writes, in the file it
is said to be in (the deck is where the names come from)."""
import re

from intruder import schema
from intruder.decks import deck_lines
from intruder.paths import find_inputs


def _drag_in():
    return deck_lines(find_inputs() / "drag.in")


def series_columns() -> list[str]:
    """The columns of series.csv: drag.in's ``variable series index ...`` list."""
    line = next(x for x in _drag_in() if x.split()[:3] == ["variable", "series", "index"])
    return line.split()[3:]


def fast_columns() -> list[str]:
    """The columns of fast.csv: the title of drag.in's ``fix fast``."""
    line = next(x for x in _drag_in() if x.split()[:2] == ["fix", "fast"])
    return re.search(r'title "([^"]+)"', line).group(1).split(",")


def test_every_channel_name_is_a_column_the_deck_writes():
    names = {k: v for k, v in vars(schema).items() if k.isupper() and isinstance(v, str)}
    assert len(names) >= 7
    series = series_columns()
    assert len(series) > 20 and len(set(series)) == len(series)
    missing = {k: v for k, v in names.items() if v not in series}
    assert not missing


def test_the_fast_columns_are_the_decks_in_its_order():
    assert list(schema.FAST_COLUMNS) == fast_columns()


def test_every_group_of_names_is_made_of_series_columns():
    series = set(series_columns())
    for group in (schema.TENSION_TRACE, schema.POSITIONS, schema.FAST_COLUMNS):
        assert set(group) <= series
