"""Time the ``render`` command: 90 frames of 07_03.bvh (the longest shipped walk) at 320x240 with Workbench (mp4).

Run: ``.venv/bin/python benchmarks/bench_render.py [--frames 90 --resolution 320x240 --body casual --shadows]``.
Prints the wall-clock time of the whole command and of the rendering and encoding alone (medians
over ``--repeat`` runs).
"""

import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--resolution", default="320x240")
    ap.add_argument("--engine", default="workbench")
    ap.add_argument("--mocap", default=str(ROOT / "sample_scenes" / "mocap" / "07_03.bvh"))
    ap.add_argument("--body", default="cylinders", help="cylinders, casual or dress")
    ap.add_argument("--shadows", action="store_true")
    ap.add_argument("--repeat", type=int, default=1, help="runs; the median is printed")
    a = ap.parse_args()
    import bpy

    from cyclic_motion.blender.footage import FootageOptions, render_footage

    w, h = (int(v) for v in a.resolution.split("x"))
    totals, renders = [], []
    for _ in range(a.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            bpy.ops.wm.read_factory_settings(use_empty=True)
            t = time.perf_counter()
            info = render_footage(a.mocap, os.path.join(tmp, "out"), FootageOptions(
                resolution=(w, h), frames=a.frames, engine=a.engine, body=a.body, shadows=a.shadows),
                scene=bpy.context.scene, log=lambda m: None)
            totals.append(time.perf_counter() - t)
            renders.append(info["seconds_render"])
    total, render = float(np.median(totals)), float(np.median(renders))
    print(f"bench_render: {info['frames']} frames {w}x{h} {a.engine} body {a.body}"
          f"{' with shadows' if a.shadows else ''}, median of {a.repeat}: total {total:.1f} s "
          f"(render + encode {render:.1f} s, {info['frames'] / render:.1f} frames/s) "
          f"on {os.cpu_count()} cores, bpy {bpy.app.version_string}", flush=True)


if __name__ == "__main__":
    main()
    os._exit(0)  # a bpy process sometimes hangs at interpreter exit
