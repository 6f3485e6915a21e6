"""``python -m cyclic_motion <command>``: the headless entry point (see cli.py)."""

import sys

from .cli import main

sys.exit(main())
