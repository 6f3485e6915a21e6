"""Tracking commands: ``track`` and ``evaluate`` (no bpy needed).

``track`` writes ``result.npz`` and ``overlay.mp4`` into a temporary directory
beside RDIR and renames it at the end, so a failure leaves nothing behind and
an existing RDIR is replaced only with ``--overwrite``.
"""

import json
import os
import shutil
import sys
import tempfile

import numpy as np

from ..core import metrics
from ..core.atomic import atomic_write
from ..core.errors import TrackingError

#: result.npz keys of DESIGN.md (the file holds more: see ParticleFilter.run).
RESULT_KEYS = ("angles", "channels", "root_position", "root_rotation", "joints", "joint_names", "phase", "spread",
               "seconds_per_frame", "particles", "seed")


def add_parser(subparsers):
    """Add ``track`` and ``evaluate`` to the top-level parser."""
    p = subparsers.add_parser("track", help="track a walker in footage with the particle filter (paper §3)")
    p.add_argument("footage", metavar="DIR|VIDEO",
                   help="footage directory (footage.mp4 or frames/, truth.npz) or a video / image directory")
    p.add_argument("--model", required=True, metavar="MODEL.npz")
    p.add_argument("--out", required=True, metavar="RDIR")
    p.add_argument("--init", metavar="FILE", help="initial pose and camera (needed without truth.npz)")
    p.add_argument("--particles", type=int, default=10000, metavar="N", help="default 10000")
    p.add_argument("--seed", type=int, default=0, metavar="K")
    p.add_argument("--threads", type=int, metavar="T",
                   help="threads weighing the particles (default: up to 2; no effect on the result)")
    p.add_argument("--frames", type=int, metavar="N", help="track only the first N frames")
    p.add_argument("--baseline", choices=("prior-only", "no-model"),
                   help="prior-only: no image term; no-model: random walk on the joint angles")
    p.add_argument("--points", type=int, default=30, metavar="S", help="surface points per limb (default 30)")
    p.add_argument("--pyramid", type=int, default=0, metavar="L", help="track on images reduced L times")
    p.add_argument("--blur", type=float, default=1.0, metavar="PX", help="Gaussian smoothing (default 1 px)")
    p.add_argument("--temper", type=float, default=0.1, metavar="B",
                   help="exponent of the image terms (default 0.1; 1 = the paper's likelihood)")
    for name, default, what in (("ground", True, "feet on the known floor"),
                                ("gait", True, "root moves with the gait instead of a free random walk"),
                                ("contact", True, "with --gait: the stance foot stays planted (else speed x stride "
                                                  "along the heading)"),
                                ("gait_scale", False, "with --contact: a gait scale in the state, the root's "
                                                     "displacement over the planted foot's"),
                                ("silhouette", True, "two-sided silhouette from a median background"),
                                ("feet_row", True, "with --silhouette: the feet's lowest image row on the "
                                                   "foreground's lower edge"),
                                ("head_row", True, "with --silhouette: the head's highest image row on the "
                                                   "foreground's upper edge"),
                                ("template", False, "compare limbs with their frame-0 appearance too")):
        g = p.add_mutually_exclusive_group()
        flag = name.replace("_", "-")
        g.add_argument(f"--{flag}", dest=name, action="store_true", help=f"{what} (default {'on' if default else 'off'})")
        g.add_argument(f"--no-{flag}", dest=name, action="store_false")
        p.set_defaults(**{name: default})
    p.add_argument("--no-overlay", dest="overlay", action="store_false", help="skip overlay.mp4")
    p.add_argument("--overwrite", action="store_true", help="replace an existing RDIR")
    p.add_argument("--quiet", action="store_true", help="no per-frame progress")
    p.set_defaults(func=run_track)

    p = subparsers.add_parser("evaluate", help="accuracy of a tracking result against the footage's truth")
    p.add_argument("result", metavar="RDIR")
    p.add_argument("truth", metavar="TRUTHDIR")
    p.add_argument("--json", required=True, metavar="OUT")
    p.set_defaults(func=run_evaluate)


def _prepare_out(out, overwrite):
    out = os.path.abspath(out)
    parent = os.path.dirname(out)
    if not os.path.isdir(parent):
        raise TrackingError(f"{out}: parent directory does not exist")
    if os.path.exists(out) and not os.path.isdir(out):
        raise TrackingError(f"{out}: exists and is not a directory")
    if os.path.isdir(out) and os.listdir(out) and not overwrite:
        raise TrackingError(f"{out}: exists and is not empty (use --overwrite)")
    return out


def run_track(args):
    """Handler of ``track``."""
    from ..core.model import CyclicMotionModel
    from ..tracking.filter import ParticleFilter, TrackerOptions
    from ..tracking.inputs import load_problem
    from ..tracking.overlay import write_overlay
    from ..core.joints import JOINT_NAMES

    out = _prepare_out(args.out, args.overwrite)
    if args.particles <= 0:
        raise TrackingError(f"--particles must be positive, got {args.particles}")
    if args.frames is not None and args.frames <= 0:
        raise TrackingError(f"--frames must be positive, got {args.frames}")
    if args.pyramid < 0:
        raise TrackingError(f"--pyramid must be >= 0, got {args.pyramid}")
    options = TrackerOptions(particles=args.particles, seed=args.seed, n_points=args.points, ground=args.ground,
                             gait=args.gait, contact=args.contact, gait_scale=args.gait_scale,
                             silhouette=args.silhouette, feet_row=args.feet_row, head_row=args.head_row,
                             template=args.template,
                             temper=args.temper, baseline=args.baseline,
                             **({} if args.threads is None else {"threads": args.threads}))
    options.check()
    model = CyclicMotionModel.load(args.model)
    problem = load_problem(args.footage, model, init=args.init, n_frames=args.frames, pyramid=args.pyramid,
                           blur=args.blur, noise=options.noise, seed=args.seed)
    pf = ParticleFilter(problem, options)
    for prog in pf.run():
        if not args.quiet and (prog.frame % 10 == 0 or prog.frame == prog.n_frames - 1):
            print(f"frame {prog.frame + 1}/{prog.n_frames}  ess {prog.ess:.3f}  {prog.seconds:.3f} s", file=sys.stderr)
    result = dict(pf.result)
    result["joint_names"] = np.array(JOINT_NAMES, dtype=str)
    result["baseline"] = np.array(args.baseline or "")
    result["options"] = np.array(json.dumps({k: getattr(args, k) for k in
                                             ("ground", "gait", "contact", "gait_scale", "silhouette", "feet_row",
                                              "head_row", "template",
                                              "temper", "points", "pyramid", "blur")}))
    tmp = tempfile.mkdtemp(prefix=".tmp-track-", dir=os.path.dirname(out))
    os.chmod(tmp, 0o755)
    try:
        with open(os.path.join(tmp, "result.npz"), "wb") as fh:
            np.savez_compressed(fh, **result)
        if args.overlay:
            write_overlay(os.path.join(tmp, "overlay.mp4"), problem.colour_frames, result, problem.camera.K,
                          problem.fps)
        if os.path.isdir(out):
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    print(f"wrote {out}: {len(result['joints'])} frames, {result['seconds_per_frame']:.3f} s per frame "
          f"at N = {args.particles}")
    return 0


def read_result(rdir):
    """Arrays of ``RDIR/result.npz`` (or of the file given), checked for the DESIGN.md keys."""
    from ..tracking.inputs import load_checked

    path = os.path.join(rdir, "result.npz") if os.path.isdir(rdir) else rdir
    return load_checked(path, RESULT_KEYS, "tracking result")


def evaluate(result, truth):
    """The accuracy report of ``evaluate`` as a dict.

    Parameters
    ----------
    result, truth : dict
        result.npz and truth.npz arrays.

    Returns
    -------
    dict
        ``mpjpe_mm``, ``mpjpe_root_relative_mm``, ``angle_error_deg`` (over the
        tracked channels), ``reprojection_px``, ``frames``, ``tracking_fps``,
        and ``depth_error_mm`` (mean |pelvis depth error| along the optical axis).
    """
    F = len(result["joints"])
    if F > len(truth["joints"]):
        raise TrackingError(f"the result has {F} frames, the truth only {len(truth['joints'])}")
    if [str(n) for n in result["joint_names"]] != [str(n) for n in truth["joint_names"]]:
        raise TrackingError("result and truth name different evaluation joints")
    tj = truth["joints"][:F]
    channels = [str(c) for c in result.get("tracked_channels", result["channels"])]
    true_ch = [str(c) for c in truth["channels"]]
    res_ch = [str(c) for c in result["channels"]]
    common = [c for c in channels if c in true_ch and c in res_ch]
    ang = (metrics.angle_error(result["angles"][:, [res_ch.index(c) for c in common]],
                               truth["angles"][:F, [true_ch.index(c) for c in common]]) if common else float("nan"))
    depth = lambda J: (J[:, 0] @ truth["R"].T + truth["t"])[:, 2]  # noqa: E731
    spf = float(result["seconds_per_frame"])
    return {
        "mpjpe_mm": metrics.mpjpe(result["joints"], tj),
        "mpjpe_root_relative_mm": metrics.mpjpe_root_relative(result["joints"], tj),
        "angle_error_deg": ang,
        "reprojection_px": metrics.reprojection_error(result["joints"], tj, truth["K"], truth["R"], truth["t"]),
        "frames": int(F),
        "tracking_fps": 1.0 / spf if spf > 0 else float("nan"),
        "depth_error_mm": float(np.abs(depth(result["joints"]) - depth(tj)).mean() * 1000.0),
    }


def run_evaluate(args):
    """Handler of ``evaluate``."""
    from ..core.truth import read_truth

    report = evaluate(read_result(args.result), read_truth(args.truth))
    with atomic_write(args.json, "w") as fh:
        json.dump(report, fh, indent=2)
    print(json.dumps(report))
    return 0
