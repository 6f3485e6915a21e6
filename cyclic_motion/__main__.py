"""``python -m cyclic_motion <command>``: the headless entry point (see cli.py)."""

import os
import sys

# OpenBLAS's idle worker threads busy-wait for 2^28 cycles (~0.1 s) after each threaded call before
# they sleep: the tracker's estimate makes a few such calls a frame, so one worker spun through
# every frame, taking 15-25 ms of CPU a frame from the tracker's two threads (docs/TRACKING.md,
# "Speed"). With 2^4 they sleep at once; the thread count and so every result are the same. It only
# takes effect before numpy is first imported (here, before the commands import it); a setting of
# the user's own is kept.
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

from .cli import main  # noqa: E402

code = main()
if "bpy" in sys.modules:
    # The bpy module can crash or hang while tearing down at interpreter exit
    # (seen after open_mainfile); the command's work is done and flushed, so leave now.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
sys.exit(code)
