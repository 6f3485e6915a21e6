"""A straight walk bent into a turn, as BVH: footage to test that the tracker finds a turning walker again.

    .venv/bin/python benchmarks/make_turn_clip.py WALK.bvh OUT.bvh --turn 180 --at 1.0 --over 1.2

From ``--at`` seconds on, the walk turns by ``--turn`` degrees (counter-clockwise seen from above) over
``--over`` seconds, at a smooth (cosine) rate: the root's heading and its horizontal velocity are both
turned by the angle reached, and the path is integrated again from the turned velocities. The joint
angles are the walk's own (a real turn also changes the steps; the feet slide a little in the turn).
Render it with ``python -m cyclic_motion render OUT.bvh ...``.
"""

import argparse
import os
import sys

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def bend(sequence, turn_deg, at_s, over_s):
    """A copy of ``sequence`` (MotionSequence) turning ``turn_deg`` degrees from ``at_s`` over ``over_s`` seconds."""
    from dataclasses import replace

    from cyclic_motion.core.rotations import euler_to_matrix, matrix_to_euler

    t = np.arange(sequence.n_frames) / sequence.fps
    ramp = np.clip((t - at_s) / over_s, 0.0, 1.0)
    angle = np.radians(turn_deg) * (1 - np.cos(np.pi * ramp)) / 2                 # (T,)
    turn = Rotation.from_euler("y", angle[:, None]).as_matrix()                   # about the file's up (Y)
    pos = np.asarray(sequence.root_position, dtype=np.float64)
    step = np.diff(pos, axis=0)
    step[:, [0, 2]] = np.einsum("tij,tj->ti", turn[1:], step)[:, [0, 2]]
    new_pos = pos.copy()
    new_pos[1:, [0, 2]] = pos[0, [0, 2]] + np.cumsum(step[:, [0, 2]], axis=0)
    order = sequence.rotation_order
    rot = turn @ euler_to_matrix(sequence.root_rotation, order)
    return replace(sequence, root_position=new_pos, root_rotation=matrix_to_euler(rot, order),
                   source=f"{sequence.source} turned {turn_deg:g} deg")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("walk")
    ap.add_argument("out")
    ap.add_argument("--turn", type=float, default=180.0, help="degrees, counter-clockwise from above")
    ap.add_argument("--at", type=float, default=1.0, help="seconds into the walk")
    ap.add_argument("--over", type=float, default=1.2, help="seconds the turn takes")
    args = ap.parse_args(argv)
    from cyclic_motion.core.atomic import atomic_write
    from cyclic_motion.core.bvh import format_bvh
    from cyclic_motion.core.mocap_io import read_sequence

    seq = bend(read_sequence(args.walk), args.turn, args.at, args.over)
    with atomic_write(args.out, "w") as fh:
        fh.write(format_bvh(seq))
    print(f"wrote {args.out}: {seq.n_frames} frames, turning {args.turn:g} deg from {args.at:g} s over {args.over:g} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
