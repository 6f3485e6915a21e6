"""Tracking commands: ``track`` and ``evaluate`` (no bpy needed).

``track`` writes ``result.npz`` and ``overlay.mp4`` into a temporary directory
beside RDIR and renames it at the end, so a failure leaves nothing behind and
an existing RDIR is replaced only with ``--overwrite``.
"""

import dataclasses
import json
import os
import shutil
import sys
import tempfile

import numpy as np

from ..core.atomic import atomic_write
from ..core.errors import TrackingError
from ..core.evaluation import evaluate
from ..tracking.options import FootageOptions

def add_parser(subparsers):
    """Add ``track`` and ``evaluate`` to the top-level parser."""
    from ..tracking.options import add_arguments

    p = subparsers.add_parser("track", help="track a walker in footage with the particle filter (paper §3)")
    p.add_argument("footage", metavar="DIR|VIDEO",
                   help="footage directory (footage.mp4 or frames/, truth.npz) or a video / image directory")
    p.add_argument("--model", required=True, metavar="MODEL.npz")
    p.add_argument("--out", required=True, metavar="RDIR")
    p.add_argument("--init", metavar="FILE", help="camera, skeleton and floor, and optionally the frame-0 pose "
                   "(needed without truth.npz; without a pose the tracker finds the walker)")
    p.add_argument("--auto-init", action="store_true",
                   help="find the walker in the first frames even when the init or truth.npz has a pose "
                        "(the pose is not read)")
    p.add_argument("--frames", type=int, metavar="N", help="track only the first N frames")
    add_arguments(p)
    add_arguments(p, FootageOptions)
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
    from ..tracking.engine import Tracker
    from ..tracking.options import from_namespace
    from ..tracking.overlay import write_overlay
    from ..tracking.problem import cylinder_footage_note, load_problem
    from ..tracking.refind import follow
    from ..tracking.walker_search import with_start

    out = _prepare_out(args.out, args.overwrite)
    if args.frames is not None and args.frames <= 0:
        raise TrackingError(f"--frames must be positive, got {args.frames}")
    options = from_namespace(args).check()
    footage_options = from_namespace(args, FootageOptions).check()
    model = CyclicMotionModel.load(args.model)
    problem = load_problem(args.footage, model, init=args.init, n_frames=args.frames, footage_options=footage_options,
                           noise=options.noise, seed=options.seed, auto_init=args.auto_init)
    note = cylinder_footage_note(problem.body, options)
    if note and not args.quiet:
        print(note, file=sys.stderr)
    if problem.start is None and not args.quiet:
        print("finding the walker in the first frames", file=sys.stderr)
    problem, found = with_start(problem, options)
    if found and not args.quiet:
        print(f"found the walker: heading {float(found['init_heading']):.1f} deg, phase "
              f"{float(found['init_phase']):.2f}, size {float(found['init_scale']):.3f}, "
              f"in {float(found['init_seconds']):.1f} s", file=sys.stderr)
    with Tracker(problem, options) as tracker:
        for prog in follow(tracker):
            if not args.quiet and (prog.frame % 10 == 0 or prog.frame == prog.n_frames - 1):
                print(f"frame {prog.frame + 1}/{prog.n_frames}  ess {prog.ess:.3f}  {prog.seconds:.3f} s",
                      file=sys.stderr)
        result = tracker.result()
    result.arrays.update(found)
    result.arrays["footage_options"] = np.array(json.dumps(dataclasses.asdict(footage_options)))
    tmp = tempfile.mkdtemp(prefix=".tmp-track-", dir=os.path.dirname(out))
    os.chmod(tmp, 0o755)
    try:
        result.save(os.path.join(tmp, "result.npz"))
        if args.overlay:
            write_overlay(os.path.join(tmp, "overlay.mp4"), problem.frames, result, problem.camera.K,
                          problem.fps)
        if os.path.isdir(out):
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    print(f"wrote {out}: {result.n_frames} frames, {result['seconds_per_frame']:.3f} s per frame "
          f"at N = {options.particles}")
    return 0


def run_evaluate(args):
    """Handler of ``evaluate``."""
    from ..core.truth import read_truth

    from ..tracking.result import TrackingResult

    report = evaluate(TrackingResult.load(args.result), read_truth(args.truth))
    with atomic_write(args.json, "w") as fh:
        json.dump(report, fh, indent=2)
    print(json.dumps(report))
    return 0
