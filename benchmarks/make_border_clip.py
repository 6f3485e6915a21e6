"""A rendered clip cropped at one side, so that the walker starts cut by the image border.

Run from the repository root::

    .venv/bin/python benchmarks/make_border_clip.py CLIP OUT --left PX | --right PX

Reads ``CLIP/footage.mp4`` and ``CLIP/truth.npz`` (``render``'s output),
writes ``OUT/footage.mp4`` with ``PX`` columns cut from the given side and
``OUT/truth.npz`` with the camera's principal point and resolution moved to
match (the world, the walk and the joints are unchanged). A side-view clip,
whose walker starts within about 4 % of the border (the framing rule's margin),
cropped by more than that starts with the walker partly outside the picture:
the walker search's border case (``bench_auto_init.py``).
"""

import argparse
import os
import sys

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from cyclic_motion.core.atomic import atomic_write  # noqa: E402


def crop_clip(clip, out, left=0, right=0):
    """Write the cropped clip to ``out``; the number of frames."""
    with np.load(os.path.join(clip, "truth.npz"), allow_pickle=False) as z:
        truth = {k: z[k] for k in z.files}
    w, h = (int(v) for v in truth["resolution"])
    if left < 0 or right < 0 or left + right >= w or (w - left - right) % 2:
        raise SystemExit(f"crop of {left} + {right} px does not leave an even width of {w} px")
    K = truth["K"].astype(float).copy()
    K[0, 2] -= left
    truth["K"], truth["resolution"] = K, np.array([w - left - right, h])
    cap = cv2.VideoCapture(os.path.join(clip, "footage.mp4"))
    fps = cap.get(cv2.CAP_PROP_FPS) or float(truth["fps"])
    os.makedirs(out, exist_ok=True)
    video = os.path.join(out, "footage.mp4")
    partial = os.path.join(out, ".partial-footage.mp4")
    writer = cv2.VideoWriter(partial, cv2.VideoWriter_fourcc(*"mp4v"), fps, (w - left - right, h))
    n = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        writer.write(np.ascontiguousarray(frame[:, left:w - right]))
        n += 1
    writer.release()
    os.replace(partial, video)
    with atomic_write(os.path.join(out, "truth.npz")) as fh:
        np.savez(fh, **truth)
    cap.release()
    return n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("clip")
    ap.add_argument("out")
    ap.add_argument("--left", type=int, default=0, help="columns cut on the left")
    ap.add_argument("--right", type=int, default=0, help="columns cut on the right")
    args = ap.parse_args(argv)
    n = crop_clip(args.clip, args.out, args.left, args.right)
    print(f"wrote {args.out}: {n} frames, cut {args.left} px left and {args.right} px right")
    return 0


if __name__ == "__main__":
    sys.exit(main())
