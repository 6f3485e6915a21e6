"""Import time of every sample BVH file: cyclic_motion.import_mocap against Blender's
own import_anim.bvh, in one run, same process, alternating, median of several runs.

    .venv/bin/python benchmarks/bench_import.py [--runs 7]

Both importers build a new armature and key every frame of every bone; ours also
detects calibration frames and units. The scene is reset (untimed) before each run.
"""

import argparse
import os
import pathlib
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402

import cyclic_motion  # noqa: E402


def timed(op, **kw):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # Both importers print progress; keep it out of the table (it is part of the time).
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            t = time.perf_counter()
            op(**kw)
            dt = time.perf_counter() - t
        finally:
            os.dup2(saved, 1)
            os.close(saved)
    return dt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    cyclic_motion.register()
    files = sorted((ROOT / "sample_scenes" / "mocap").glob("*.bvh"))
    print(f"bpy {bpy.app.version_string}, {args.runs} runs each, median seconds")
    print(f"{'file':<12}{'frames':>8}{'ours':>10}{'import_anim.bvh':>17}{'ours/theirs':>13}")
    ratios = []
    for f in files:
        ours, theirs = [], []
        for _ in range(args.runs):
            ours.append(timed(bpy.ops.cyclic_motion.import_mocap, filepath=str(f), trim=False))
            theirs.append(timed(bpy.ops.import_anim.bvh, filepath=str(f)))
        frames = sum(1 for _ in open(f)) - open(f).read().splitlines().index("MOTION") - 3
        mo, mt = statistics.median(ours), statistics.median(theirs)
        ratios.append(mo / mt)
        print(f"{f.name:<12}{frames:>8}{mo:>10.4f}{mt:>17.4f}{mo / mt:>13.2f}")
    print(f"median ratio ours/theirs: {statistics.median(ratios):.2f} (below 1 = ours faster)")
    sys.stdout.flush()
    os._exit(0)  # bpy sometimes hangs at interpreter exit


if __name__ == "__main__":
    main()
