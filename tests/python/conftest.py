"""The tests run against the installed package (scripts/install-python.sh puts an
editable install into .venv/; run them with .venv/bin/python -m pytest or
scripts/test.sh). Tests that need the liggghts-intruder driver carry the marker
`driver` and are skipped, with the reason, when find_driver() finds none."""
import pytest

try:
    from intruder.paths import find_driver
except ImportError as e:  # not installed: say how, rather than fail in every file
    raise pytest.UsageError(
        f"{e}: install the package first (bash scripts/install-python.sh), "
        "then run .venv/bin/python -m pytest"
    ) from e


def pytest_collection_modifyitems(config, items):
    try:
        find_driver()
    except FileNotFoundError as e:
        skip = pytest.mark.skip(reason=str(e))
        for item in items:
            if "driver" in item.keywords:
                item.add_marker(skip)


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "slow: a test of tens of seconds (whole studies under stress); "
        "deselect with -m 'not slow'",
    )


@pytest.fixture(scope="session")
def ci_diagnose_cache(tmp_path_factory):
    """One diagnosis cache for the session's reduced proofs (the model's ci box): the own
    generator's proof fills the baseline and fingerprints, the independent rig's reuses them."""
    return tmp_path_factory.mktemp("diagnose-cache-ci")
