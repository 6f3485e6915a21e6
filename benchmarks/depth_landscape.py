"""Where along the viewing ray the tracker's scene terms put a body: true poses and model-bound poses.

For every frame, the true pose (angles from ``truth.npz``) and the model
bound's pose (the model fitted to the true angles) are placed at the true root
shifted along the ray from the camera to the true pelvis by -0.3 ... +0.3 m
(+ farther), and each term of the silhouette (body side, outline side) and
the ground term, the feet row and the head row are summed over the frames:

    .venv/bin/python benchmarks/depth_landscape.py --footage DIR --model MODEL.npz [--frames 60]

An unbiased term peaks at 0. Printed: the best shift of each term and its
sum relative to the unshifted pose at every shift (nats).
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from cyclic_motion.core.model import CyclicMotionModel  # noqa: E402
from cyclic_motion.core.retarget import BVH_TO_BLENDER  # noqa: E402
from cyclic_motion.core.rotations import euler_to_matrix  # noqa: E402
from cyclic_motion.core.truth import read_truth, truth_sequence  # noqa: E402
from cyclic_motion.tracking.engine import Tracker  # noqa: E402
from cyclic_motion.tracking.likelihood import project  # noqa: E402
from cyclic_motion.tracking.options import TrackerOptions  # noqa: E402
from cyclic_motion.tracking.problem import load_problem  # noqa: E402
from cyclic_motion.tracking.terms.base import on_edge  # noqa: E402

SHIFTS = np.round(np.linspace(-0.3, 0.3, 13), 3)


def landscape(footage, model_path, frames):
    """Per pose source and term, the summed log-density at each of :data:`SHIFTS`, shape (13,)."""
    model = CyclicMotionModel.load(model_path)
    truth = read_truth(footage)
    problem = load_problem(footage, model, n_frames=frames)
    tracker = Tracker(problem, TrackerOptions(particles=len(SHIFTS)))
    geo, sil, ground = tracker.geometry, tracker.term("silhouette"), tracker.term("ground")
    feet_px, head_px = tracker.term("feet_row").sigma_px, tracker.term("head_row").sigma_px
    channels = [str(c) for c in truth["channels"]]
    true_angles = truth["angles"][:, [channels.index(c) for c in tracker.channels]]
    fit = model.project(truth_sequence(truth))
    bound_angles = model.evaluate(fit["phase"], fit["coeffs"])[:, [model.channels_.index(c) for c in tracker.channels]]
    camera = -truth["R"].T @ truth["t"]
    to_file = np.asarray(BVH_TO_BLENDER).T           # world -> file axes
    order = str(truth["rotation_order"])
    out = {}
    for name, angles in (("true pose", true_angles), ("model bound", bound_angles)):
        sums = {k: np.zeros(len(SHIFTS)) for k in ("body side", "outline side", "ground", "feet row", "head row")}
        for t in range(1, len(problem.frames)):
            pelvis = truth["joints"][t, 0]
            ray = (pelvis - camera) / np.linalg.norm(pelvis - camera)
            root = truth["root_position"][t][None] + (SHIFTS[:, None] * ray[None]) @ to_file.T
            rotation = np.repeat(euler_to_matrix(truth["root_rotation"][t:t + 1], order), len(SHIFTS), axis=0)
            a = np.repeat(angles[t:t + 1].astype(np.float32), len(SHIFTS), axis=0)
            P, _, axes, pose = geo.place(a, root, rotation)
            u, v, _ = project(problem.camera.K, P[:, :: sil.stride])
            u, v = u.reshape(-1, len(SHIFTS)), v.reshape(-1, len(SHIFTS))
            body = sil.body_cost(t, u, v)
            both = sil.combine(t, body, u.shape[0], axes, geo.radii)
            outline = sil.combine(t, np.zeros_like(body), u.shape[0], axes, geo.radii)
            sums["body side"] += both - outline
            sums["outline side"] += outline
            low, row, top = geo.extremes(pose)
            sums["ground"] += ground.log_density(low)
            sums["feet row"] += on_edge(row, sil.foreground.bottom(t), feet_px)
            sums["head row"] += on_edge(top, sil.foreground.top(t), head_px)
        sums["silhouette"] = sums["body side"] + sums["outline side"]
        out[name] = sums
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--footage", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--frames", type=int, default=60)
    args = ap.parse_args(argv)
    zero = int(np.argmin(np.abs(SHIFTS)))
    print("shifts (m, + farther): " + " ".join(f"{s:+.2f}" for s in SHIFTS))
    for name, sums in landscape(args.footage, args.model, args.frames).items():
        for term, values in sums.items():
            rel = values - values[zero]
            print(f"{name:11s} {term:12s} best {SHIFTS[np.argmax(values)]:+.2f} m: "
                  + " ".join(f"{x:+.0f}" for x in rel))
    return 0


if __name__ == "__main__":
    sys.exit(main())
