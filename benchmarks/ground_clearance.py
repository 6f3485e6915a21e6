"""How high the body model's lowest point sits above the floor over a walk: the ground term's clearance.

Each walk is planned as footage is (``render``: resampled to 30 fps and
levelled), on the cylinder body of its own skeleton. The floor of cylinder
footage is the lowest rim vertex over the frames; in each frame the lowest
rim vertex lies above it by the clearance, because the cylinder feet have no
heel and a walker's two feet do not sit equally low:

    .venv/bin/python benchmarks/ground_clearance.py FILE.bvh [FILE.bvh ...] [--model MODEL.npz]

Printed per walk: frames, mean and sd of the clearance, its 5th, 50th and
95th percentiles (mm); then the median of the walks' means, the value
``TrackerOptions.ground_clearance`` takes from the training walks.

With ``--model``, also how far the model's fit moves that lowest point: the
walk's angles replaced by the model's projection of them (per-cycle
coefficients and per-frame phase, :meth:`CyclicMotionModel.project`), the
root kept, the lowest point's height minus the true pose's in each frame
(mm: RMS, 5th and 95th percentiles). The tracker's poses are the model's, so
this is an error the ground term sees in every frame on top of the true
feet's own spread; ``TrackerOptions.ground_sigma`` should not be below it.
"""

import argparse
import dataclasses
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from cyclic_motion.core.footage_plan import plan_footage  # noqa: E402
from cyclic_motion.core.kinematics import Kinematics  # noqa: E402
from cyclic_motion.core.mocap_io import read_sequence  # noqa: E402
from cyclic_motion.core.model import CyclicMotionModel  # noqa: E402
from cyclic_motion.core.model_bound import fitted_angles  # noqa: E402
from cyclic_motion.core.retarget import BVH_TO_BLENDER, nan_as_rest  # noqa: E402
from cyclic_motion.tracking.options import TrackerOptions  # noqa: E402


def clearance_mm(path, fps=30.0):
    """The body model's lowest point above the footage floor in each frame of a walk, mm, shape (F,)."""
    plan = plan_footage(read_sequence(path), fps=fps)
    return 1000.0 * (plan.lowest - plan.floor)


def model_fit_shift_mm(path, model, fps=30.0):
    """The model's fit of a walk minus the walk: the body model's lowest point's height in each frame, mm, (F,)."""
    plan = plan_footage(read_sequence(path), fps=fps)
    seq = plan.sequence
    angles = seq.angles.copy()
    angles[:, [seq.channels.index(c) for c in model.channels_]] = fitted_angles(model, seq)[0]
    fitted = dataclasses.replace(seq, angles=angles)
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, joints=list(plan.body.joints),
                     axes=BVH_TO_BLENDER, dtype=np.float64)
    return 1000.0 * (plan.body.lowest_height(kin.sequence(nan_as_rest(fitted))) - plan.lowest)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", metavar="FILE.bvh")
    ap.add_argument("--model", metavar="MODEL.npz", help="also the model fit's shift of the lowest point")
    args = ap.parse_args(argv)
    means = []
    print("| walk | frames | mean | sd | p5 | p50 | p95 |")
    print("|---|---|---|---|---|---|---|")
    for path in args.files:
        c = clearance_mm(path)
        means.append(c.mean())
        p5, p50, p95 = np.percentile(c, [5, 50, 95])
        print(f"| {os.path.basename(path)} | {len(c)} | {c.mean():.1f} | {c.std():.1f} | {p5:.1f} | {p50:.1f} | {p95:.1f} |")
    print(f"median of the walks' means: {np.median(means):.1f} mm "
          f"(TrackerOptions.ground_clearance: {1000 * TrackerOptions().ground_clearance:.1f} mm)")
    if args.model:
        model = CyclicMotionModel.load(args.model)
        rms = []
        print("\n| walk | model fit's shift of the lowest point: RMS | p5 | p95 |")
        print("|---|---|---|---|")
        for path in args.files:
            d = model_fit_shift_mm(path, model)
            rms.append(np.sqrt(np.mean(d ** 2)))
            p5, p95 = np.percentile(d, [5, 95])
            print(f"| {os.path.basename(path)} | {rms[-1]:.1f} | {p5:.1f} | {p95:.1f} |")
        print(f"median RMS: {np.median(rms):.1f} mm (TrackerOptions.ground_sigma: "
              f"{1000 * TrackerOptions().ground_sigma:.1f} mm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
