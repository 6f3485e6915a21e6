"""Foot skate of eigen-walks: stance toe speed of the training walks, of `synth` at every
slider setting, of the baked action and after retargeting onto legs 15 % longer and shorter.

    .venv/bin/python benchmarks/bench_skate.py [--walks DIR ...] [--fps 120] [--cycles 4]

The measure is :func:`cyclic_motion.core.skate.foot_skate`: the median horizontal speed of
each toe joint while within 2 cm of its lowest height, averaged over both feet. The model
is learnt from the subject-07 walks (07_*.bvh) of every DIR (default sample_scenes/mocap).
Rows:

* each training walk (median, range);
* `synth` (CyclicMotionModel.synthesize, ``--cycles`` cycles at ``--fps``): c = 0, +-2 sigma
  on each of the first three components, cadence x0.8 and x1.25; beside it the same walk
  with the root at the learnt stride and height (what synth did before the root followed
  the legs);
* the Bake Eigen-walk operator at the same settings (scene at ``--fps``; the one-cycle action
  read back and repeated as its Cycles modifiers play it) and the Retarget operator onto
  armatures whose legs are 15 % longer and shorter, foot lock Auto and Off; beside the toe
  speed, the mean speed of the planted foot's contact point
  (:func:`~cyclic_motion.core.foot_lock.contact_slip_speed`, what the lock removes).

Stride/leg: root travel per cycle over thigh + shin length, against the training walks'
range (per walk, and per whole cycle: the model's sigma is a spread over cycles). The
stride check beside it: each whole training cycle's captured stride against the model's
root travel at that cycle's own coefficients (its FPCA scores), and the captured strides
regressed on the first three scores, read at +-2 sigma (what the captures themselves say
the stride is at each slider setting). Target: stance toe speed <= 1.5x the training walks'
median at every setting.

Pelvis: per whole cycle, the root's bob (its height's range, cm) and its roll (the range of
the rotation about the forward axis once the heading is taken out, degrees), medians over the
cycles: the eigen-walk's pelvis rocks by the model's tilt curve (docs/EIGENWALKS.md).
"""

import argparse
import pathlib
import sys

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cyclic_motion.core.eigenwalk import repeat_cycle  # noqa: E402
from cyclic_motion.core.foot_lock import contact_slip_speed, leg_lengths, scale_legs  # noqa: E402
from cyclic_motion.core.fpca import dissect  # noqa: E402
from cyclic_motion.core.mocap_io import read_sequence  # noqa: E402
from cyclic_motion.core.model import CyclicMotionModel  # noqa: E402
from cyclic_motion.core.root_travel import model_travel  # noqa: E402
from cyclic_motion.core.rotations import euler_to_matrix  # noqa: E402
from cyclic_motion.core.skate import foot_skate  # noqa: E402

SETTINGS = [("c = 0", [], 1.0)] + [
    (f"{s:+d} sigma on component {k + 1}", [0.0] * k + [float(s)], 1.0) for k in range(3) for s in (2, -2)
] + [("cadence x0.8", [], 0.8), ("cadence x1.25", [], 1.25)]


def stride_ratio(travel, period, skeleton):
    """Horizontal root travel per cycle over the mean thigh + shin length."""
    return float(np.hypot(travel[0], travel[2]) / period / np.mean(leg_lengths(skeleton)))


def pelvis_motion(seq, period):
    """Median over the whole cycles of ``period`` frames: the root's bob (cm) and roll (degrees)."""
    # file axes, Y up and Z forward: yaw about Y first, then the roll about Z
    R = euler_to_matrix(seq.root_rotation, seq.rotation_order)
    roll = np.degrees(Rotation.from_matrix(R).as_euler("YZX")[:, 1])
    height = seq.root_position[:, 1] * 100.0
    starts = np.arange(0, seq.n_frames - period, period).astype(int)
    n = int(round(period))
    return (float(np.median([np.ptp(height[a:a + n + 1]) for a in starts])),
            float(np.median([np.ptp(roll[a:a + n + 1]) for a in starts])))


def training_rows(walks, model):
    rows = []
    for seq, period in zip(walks, model.periods_):
        rp = seq.root_position
        rows.append((seq.source, foot_skate(seq).speed, stride_ratio(rp[-1] - rp[0], (len(rp) - 1) / period,
                                                                     seq.skeleton), *pelvis_motion(seq, period)))
    return rows


def cycle_strides(walks, model):
    """Per kept training cycle: captured stride/leg (NaN for a cycle cut by the clip's ends), the
    model's at the cycle's own scores, and the scores in sigma units, shape (K, 2 + q).

    The cycles are cut as ``fit`` cut them (same periods, offsets and keep rule), so row k is
    the k-th row of the FPCA design.
    """
    rows = []
    for seq, period, offset in zip(walks, model.periods_, model.offsets_):
        cut = dissect(seq.angles, period, offset, model.n_samples, max_gap=int(round(model.max_gap * seq.fps)))
        keep = (~np.isnan(cut)).mean(axis=(1, 2)) >= model.min_cycle_observed
        t, rp = np.arange(seq.n_frames), seq.root_position
        for k in np.arange(-1, len(keep) - 1)[keep]:
            a, b = offset + k * period, offset + (k + 1) * period
            ends = np.array([[np.interp(x, t, rp[:, i]) for i in (0, 2)] for x in (a, b)]) if a >= 0 and \
                b <= t[-1] else np.full((2, 2), np.nan)
            rows.append([np.hypot(*(ends[1] - ends[0])) / np.mean(leg_lengths(seq.skeleton))])
    scores = model.fpca_.scores
    assert len(rows) == len(scores), "cycles cut differently from fit"
    for row, c in zip(rows, scores):
        row.append(stride_ratio(model_travel(model, c).per_cycle, 1.0, model.skeleton_))
    return np.column_stack([np.array(rows), scores / model.sigma_])


def synth_rows(model, fps, cycles):
    rows = []
    for name, c, speed in SETTINGS:
        s = model.synthesize(c, n_cycles=cycles, fps=fps, speed=speed)
        period = model.period_seconds_ * fps / speed
        old = s.copy()
        old.root_position[:, [0, 2]] = 0.0
        old.root_position[:, 1] = model.root_height_
        old.root_rotation[:] = 0.0
        old.root_position[:, 2] = np.arange(s.n_frames) / period * model.stride_length_
        travel = s.root_position[-1] - s.root_position[0]
        rows.append((name, foot_skate(s).speed, foot_skate(old).speed,
                     stride_ratio(travel, (s.n_frames - 1) / period, model.skeleton_), *pelvis_motion(s, period)))
    return rows


def blender_rows(model, fps, cycles):
    """Bake at every setting, then retarget onto longer and shorter legs (foot lock Auto and Off)."""
    import bpy

    import cyclic_motion
    from cyclic_motion.blender.action_io import action_to_sequence, keys_fps
    from cyclic_motion.blender.model_store import store_model
    from cyclic_motion.blender.rig import build_armature

    cyclic_motion.register()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = int(fps), 1.0
    walker = build_armature(bpy.context, model.skeleton_, "Walker")
    store_model(walker, model)
    rigs = {f: build_armature(bpy.context, scale_legs(model.skeleton_, f), name)
            for f, name in ((1.15, "LongLegs"), (0.85, "ShortLegs"))}

    def measure(obj):
        seq, _ = action_to_sequence(obj, keys_fps(obj.animation_data.action, scene))
        travel = seq.root_position[-1] - seq.root_position[0]
        played = repeat_cycle(seq, cycles)
        return (foot_skate(played).speed, contact_slip_speed(played), stride_ratio(travel, 1.0, seq.skeleton))

    rows = []
    for name, c, speed in SETTINGS:
        w = walker.cyclic_motion_walk
        for k in range(len(w.coeffs)):
            w.coeffs[k] = c[k] if k < len(c) else 0.0
        w.cycle_frames = max(2, int(round(model.period_seconds_ * fps / speed)))
        bpy.context.view_layer.objects.active = walker
        assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
        row = [name, *measure(walker)]
        for f, rig in rigs.items():
            for mode in ("AUTO", "OFF"):
                for o in bpy.data.objects:
                    o.select_set(o in (walker, rig))
                bpy.context.view_layer.objects.active = rig
                assert bpy.ops.cyclic_motion.retarget(foot_lock=mode) == {"FINISHED"}
                row.extend(measure(rig))
        rows.append(row)
    cyclic_motion.unregister()
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", nargs="+", default=[str(ROOT / "sample_scenes" / "mocap")], metavar="DIR",
                    help="folders whose 07_*.bvh are the training walks")
    ap.add_argument("--fps", type=float, default=120.0)
    ap.add_argument("--cycles", type=int, default=4)
    ap.add_argument("--no-blender", action="store_true", help="skip the Bake and Retarget rows")
    args = ap.parse_args()
    files = {p.name: p for d in args.walks for p in sorted(pathlib.Path(d).glob("07_*.bvh"))}
    walks = [read_sequence(files[n]) for n in sorted(files)]
    model = CyclicMotionModel().fit(walks)
    train = training_rows(walks, model)
    speeds = np.array([r[1] for r in train]) * 1000
    ratios = np.array([r[2] for r in train])
    bobs, rolls = np.array([r[3] for r in train]), np.array([r[4] for r in train])
    target = 1.5 * np.median(speeds)
    print(f"training walks ({len(walks)}, subject 07): stance toe speed median {np.median(speeds):.0f} mm/s, "
          f"range {speeds.min():.0f}-{speeds.max():.0f}; stride/leg {ratios.min():.3f}-{ratios.max():.3f}; "
          f"pelvis bob {bobs.min():.1f}-{bobs.max():.1f} cm, roll {rolls.min():.1f}-{rolls.max():.1f} deg a cycle")
    for name, v, r, bob, roll in train:
        print(f"  {name:<10} {v * 1000:6.0f} mm/s  stride/leg {r:.2f}  bob {bob:.1f} cm  roll {roll:.1f} deg")
    cyc = cycle_strides(walks, model)
    whole = cyc[np.isfinite(cyc[:, 0])]
    diff = whole[:, 1] - whole[:, 0]
    print(f"  whole training cycles ({len(whole)}): stride/leg {whole[:, 0].min():.3f}-{whole[:, 0].max():.3f}; "
          f"the model at each cycle's own scores minus its captured stride: median {np.median(diff):+.3f} "
          f"({diff.min():+.3f} to {diff.max():+.3f})")
    X = np.column_stack([np.ones(len(whole)), whole[:, 2:5]])
    beta = np.linalg.lstsq(X, whole[:, 0], rcond=None)[0]
    print("  captured stride/leg regressed on the first three scores, at +-2 sigma: "
          + ", ".join(f"c{k + 1} {beta[0] + 2 * beta[k + 1]:.2f}/{beta[0] - 2 * beta[k + 1]:.2f}" for k in range(3)))
    print(f"target: <= {target:.0f} mm/s (1.5x the median)\n")
    print(f"synth, {args.cycles} cycles at {args.fps:g} fps     toe speed  (root at learnt stride)  stride/leg"
          "  bob cm  roll deg")
    worst = 0.0
    for name, v, old, r, bob, roll in synth_rows(model, args.fps, args.cycles):
        worst = max(worst, v * 1000)
        print(f"  {name:<28} {v * 1000:6.0f} mm/s   ({old * 1000:4.0f})              {r:.3f}  {bob:6.1f}  {roll:8.1f}")
    if not args.no_blender:
        print(f"\nBake (scene {args.fps:g} fps) and Retarget onto other legs: toe speed / planted contact "
              "point's slip, mm/s (stride/leg)")
        print(f"  {'setting':<28} {'bake':>15} {'x1.15 auto':>15} {'x1.15 off':>15} {'x0.85 auto':>15} "
              f"{'x0.85 off':>15}")
        for row in blender_rows(model, args.fps, args.cycles):
            cells = [f"{row[i] * 1000:3.0f}/{row[i + 1] * 1000:3.0f} ({row[i + 2]:.2f})" for i in range(1, len(row), 3)]
            worst = max(worst, row[1] * 1000, row[4] * 1000, row[10] * 1000)
            print(f"  {row[0]:<28} " + " ".join(f"{c:>15}" for c in cells))
    print(f"\nworst with the defaults: {worst:.0f} mm/s against the target {target:.0f}: "
          + ("met" if worst <= target else "NOT met"))


if __name__ == "__main__":
    main()
