"""Gap filling on held-out CMU walks: the model's fill against linear interpolation, per gap kind.

Run from the repository root, with the directory holding the held-out CMU walks::

    .venv/bin/python benchmarks/bench_fill.py --mocap DIR [--seeds 3]

The model is learnt from the six shipped walks (sample_scenes/mocap: 07_01,
07_02, 07_03, 07_06, 07_12, 02_01), or with ``--training leave-one-out`` for each
target from the fifteen other walks (the shipped six and the other targets), or
with ``leave-subject-out`` from the walks of the other subjects only; the
targets are other walks (subjects 02, 03, 05, 07) found in DIR, and a walk is
never filled by a model that learnt it. In each target a third of the moving channels
(chosen at random per seed) get gaps of one kind:

* ``contiguous 30 %``: one gap of 30 % of the frames per channel;
* ``isolated 0.1-0.3 s``: gaps of 0.1-0.3 s at random places, at least one
  observed frame apart, until 25 % of the channel's frames are missing;
* ``1-5 frames``: gaps of 1-5 frames likewise, until 25 % are missing.

Gaps stay off the first and last frames (so every method interpolates).
Printed: RMSE over the missing entries in degrees, median over walks x seeds,
for ``fill`` (the command's method), linear interpolation and a naive
periodic fill (each channel's own mean cycle at the walk's period), and
ours/linear both as the ratio of the medians and as the median of the
per-case ratios.
"""

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, REPO)
sys.path.insert(0, HERE)

from bench_learn import SHIPPED, linear_fill, periodic_fill  # noqa: E402

from cyclic_motion.core.mocap_io import read_sequence  # noqa: E402
from cyclic_motion.core.model import CyclicMotionModel  # noqa: E402
from cyclic_motion.core.sequence import MotionSequence  # noqa: E402

HELD_OUT = ["02_02", "03_01", "05_01", "07_04", "07_05", "07_07", "07_08", "07_09", "07_10", "07_11"]
KINDS = ("contiguous 30 %", "isolated 0.1-0.3 s", "1-5 frames")
TRAINING = ("shipped", "leave-one-out", "leave-subject-out")


def _scatter(n, lengths, cover, rng):
    """A mask of gaps drawn from ``lengths()`` at random free places until ``cover`` of n is missing."""
    mask = np.zeros(n, dtype=bool)
    for _ in range(100 * n):
        if mask.sum() >= cover * n:
            break
        length = int(lengths())
        s = int(rng.integers(1, n - 1 - length))
        # keep one observed frame on each side: gaps do not merge
        if not mask[s - 1: s + length + 1].any():
            mask[s: s + length] = True
    return mask


def gap_mask(shape, kind, fps, rng, moving):
    """Missing entries (T, m) of one gap kind on a third of the ``moving`` channels."""
    n = shape[0]
    mask = np.zeros(shape, dtype=bool)
    chosen = rng.choice(moving, size=max(1, len(moving) // 3), replace=False)
    for a in chosen:
        if kind == "contiguous 30 %":
            length = int(round(0.3 * n))
            s = int(rng.integers(1, n - 1 - length))
            mask[s: s + length, a] = True
        elif kind == "isolated 0.1-0.3 s":
            mask[:, a] = _scatter(n, lambda: round(rng.uniform(0.1, 0.3) * fps), 0.25, rng)
        else:
            mask[:, a] = _scatter(n, lambda: rng.integers(1, 6), 0.25, rng)
    return mask


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mocap", required=True, metavar="DIR", help="directory with the held-out CMU walks")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--training", choices=TRAINING, default="shipped",
                        help="the model: from the six shipped walks (one for all); from every other walk of the "
                             "sixteen (leave one out); from the walks of the other subjects (leave the subject out)")
    args = parser.parse_args(argv)
    names = [n for n in HELD_OUT if os.path.exists(os.path.join(args.mocap, f"{n}.bvh"))]
    targets = [read_sequence(os.path.join(args.mocap, f"{n}.bvh")) for n in names]
    if not targets:
        sys.exit(f"no held-out walks in {args.mocap}")
    shipped = {n: read_sequence(os.path.join(REPO, "sample_scenes", "mocap", f"{n}.bvh")) for n in SHIPPED}
    walks = {**shipped, **dict(zip(names, targets))}
    models, fitted, sizes = {}, {}, set()   # per target; per training set (targets of a subject share one)
    for name in names:
        if args.training == "shipped":
            train = list(shipped.values())
        elif args.training == "leave-one-out":
            train = [w for n, w in walks.items() if n != name]
        else:
            train = [w for n, w in walks.items() if n.split("_")[0] != name.split("_")[0]]
        key = tuple(sorted(id(w) for w in train))
        if key not in fitted:
            fitted[key] = CyclicMotionModel().fit(train)
        models[name] = fitted[key]
        sizes.add(len(train))
    print(f"== Fill RMSE on missing entries, degrees: median over {len(targets)} held-out walks x {args.seeds} "
          f"seeds (model: {args.training}, from {'/'.join(str(n) for n in sorted(sizes))} walks) ==")
    print(f"{'gaps':20s} {'ours (fill)':>12s} {'linear':>10s} {'periodic':>10s} {'ours/linear':>12s}"
          f" {'median ratio':>13s} {'fill s':>8s}")
    for k, kind in enumerate(KINDS):
        res, seconds = [[], [], []], []
        for seed in range(args.seeds):
            rng = np.random.default_rng(1000 * seed + k)
            for name, seq in zip(names, targets):
                model = models[name]
                moving = np.flatnonzero(np.ptp(seq.angles, axis=0) > 1e-6)
                mask = gap_mask(seq.angles.shape, kind, seq.fps, rng, moving)
                z = np.where(mask, np.nan, seq.angles)
                gappy = MotionSequence(z, seq.channels, seq.fps, source=seq.source)
                t = time.perf_counter()
                ours = model.fill(gappy).angles
                seconds.append(time.perf_counter() - t)
                period = model.project(gappy)["period"]
                for j, f in enumerate((ours, linear_fill(z), periodic_fill(z, period))):
                    res[j].append(np.degrees(np.sqrt(np.mean((f[mask] - seq.angles[mask]) ** 2))))
        med = [float(np.median(r)) for r in res]
        ratio = float(np.median(np.array(res[0]) / np.array(res[1])))
        print(f"{kind:20s} {med[0]:12.2f} {med[1]:10.2f} {med[2]:10.2f} {med[0] / med[1]:12.2f} {ratio:13.2f}"
              f" {np.median(seconds):8.3f}")


if __name__ == "__main__":
    main()
