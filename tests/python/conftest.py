import sys
from pathlib import Path

# the package lives in postproc/ and is used without installation
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "postproc"))


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a test of tens of seconds (whole studies under stress); "
                                       "deselect with -m 'not slow'")
