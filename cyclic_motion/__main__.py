"""``python -m cyclic_motion <command>``: the headless entry point (see cli.py)."""

import os
import sys

from .cli import main

code = main()
if "bpy" in sys.modules:
    # The bpy module can crash or hang while tearing down at interpreter exit
    # (seen after open_mainfile); the command's work is done and flushed, so leave now.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
sys.exit(code)
