"""Forward kinematics of 10^4 poses over the joints the body model needs (the tracker's batch size).

    .venv/bin/python benchmarks/bench_kinematics.py [--runs 7]

Random poses about a shipped CMU walk (07_01); prints the median and best of ``--runs``.
"""

import argparse
import os
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from cyclic_motion.core.body import BodyModel  # noqa: E402
from cyclic_motion.core.kinematics import Kinematics  # noqa: E402
from cyclic_motion.core.mocap_io import read_sequence  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--poses", type=int, default=10_000)
    args = ap.parse_args(argv)
    walk = read_sequence(os.path.join(ROOT, "sample_scenes", "mocap", "07_01.bvh"))
    rng = np.random.default_rng(0)
    pick = rng.integers(0, walk.n_frames, args.poses)
    a = walk.angles[pick] + 0.4 * rng.standard_normal((args.poses, walk.angles.shape[1]))
    rp, rr = walk.root_position[pick], walk.root_rotation[pick]
    body = BodyModel(walk.skeleton)
    kin = Kinematics(walk.skeleton, walk.channels, joints=body.joints)
    kin(a[:10], rp[:10], rr[:10])
    times = []
    for _ in range(args.runs):
        tic = time.perf_counter()
        kin(a, rp, rr)
        times.append(time.perf_counter() - tic)
    print(f"forward kinematics of {args.poses} poses ({len(kin.joints)} joints): median "
          f"{1e3 * statistics.median(times):.1f} ms, best {1e3 * min(times):.1f} ms over {args.runs} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
