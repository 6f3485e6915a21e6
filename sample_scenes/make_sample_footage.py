"""Regenerate the shipped sample footage in sample_scenes/footage/.

Held-out subject 02 (the planned training set is subject 07), 60 frames at
30 fps, 320x240, Workbench, seed 0, camera framed from the walk:

    .venv/bin/python sample_scenes/make_sample_footage.py

which is the same as

    .venv/bin/python -m cyclic_motion render sample_scenes/mocap/02_01.bvh \\
        --out sample_scenes/footage --resolution 320x240 --frames 60 --start 10 --seed 0 --overwrite

The result (footage.mp4, truth.npz, scene.blend; about 1 MB) lets the demo and
tests use footage without rendering.
"""

import os
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
ARGS = ["render", str(HERE / "mocap" / "02_01.bvh"), "--out", str(HERE / "footage"), "--resolution", "320x240",
        "--frames", "60", "--start", "10", "--seed", "0", "--overwrite"]

if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parent))
    from cyclic_motion.cli import main

    status = main(ARGS)
    sys.stdout.flush()
    os._exit(status)  # a bpy process sometimes hangs at interpreter exit
