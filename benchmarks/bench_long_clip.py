"""Memory and exit status of tracking a long clip: a rendered clip looped to many frames.

    .venv/bin/python benchmarks/bench_long_clip.py --footage DIR --model MODEL.npz \\
        [--frames 3000] [--particles 300] [--compare REV]

The clip's ``footage.mp4`` is written forwards and backwards until it holds
``--frames`` frames (so the walker turns back at each end rather than jumping),
with the clip's ``truth.npz`` beside it for the frame-0 pose; ``track`` then runs
on it through the command line, overlay included, and the peak resident memory
of the process (its own ``ru_maxrss``), the wall time and the exit status are
printed. With ``--compare REV`` the same run of git revision REV follows.
"""

import argparse
import os
import shutil
import sys
import tempfile
import time

import cv2

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from bench_track import _checkout, _commit, _drop_checkout, track_process  # noqa: E402


def looped_clip(footage, frames, out):
    """Write ``out/footage.mp4`` (``frames`` frames: the clip forwards, backwards, ...) and copy ``truth.npz``."""
    cap = cv2.VideoCapture(os.path.join(footage, "footage.mp4"))
    clip = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        clip.append(img)
    cap.release()
    fps = 30.0
    h, w = clip[0].shape[:2]
    os.makedirs(out, exist_ok=True)
    writer = cv2.VideoWriter(os.path.join(out, "footage.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    order = list(range(len(clip))) + list(range(len(clip) - 2, 0, -1))
    for k in range(frames):
        writer.write(clip[order[k % len(order)]])
    writer.release()
    shutil.copy(os.path.join(footage, "truth.npz"), os.path.join(out, "truth.npz"))
    return w, h


def run(root, clip, model, particles, work, label):
    tic = time.time()
    proc, rss = track_process(["track", clip, "--model", model, "--out", os.path.join(work, f"track_{label}"),
                               "--particles", str(particles), "--quiet", "--overwrite"], root)
    wall = time.time() - tic
    print(f"{label} ({_commit(root)}): exit {proc.returncode}, peak RSS {rss:.0f} MB, {wall:.0f} s"
          + ("" if proc.returncode == 0 else f"\n{proc.stderr[-800:]}"), flush=True)
    return proc.returncode


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footage", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--particles", type=int, default=300)
    ap.add_argument("--compare", metavar="REV")
    args = ap.parse_args(argv)
    work = tempfile.mkdtemp(prefix="bench_long_")
    try:
        clip = os.path.join(work, "clip")
        w, h = looped_clip(args.footage, args.frames, clip)
        print(f"{args.frames} frames at {w}x{h}, N = {args.particles}", flush=True)
        code = run(ROOT, clip, os.path.abspath(args.model), args.particles, work, "this")
        if args.compare:
            other = _checkout(args.compare, work)
            try:
                run(other, clip, os.path.abspath(args.model), args.particles, work, args.compare)
            finally:
                _drop_checkout(other)
        return code
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
