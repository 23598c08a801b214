import sys

from .diagnose import main

sys.exit(main())
