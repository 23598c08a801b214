import sys
from pathlib import Path

# the package lives in postproc/ and is used without installation
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "postproc"))
