"""Learning commands: ``periods``, ``learn``, ``fill``, ``synth`` (no bpy needed).

Every output is computed in full before anything is written, and each file is
written atomically, so a failing command leaves existing outputs untouched.
"""

import json
import os
import sys
import time

import numpy as np

from ..core.atomic import atomic_write
from ..core.errors import CyclicMotionError, ModelError
from .batch import Batch


def add_parser(subparsers):
    """Add the four learning commands to the top-level parser."""
    p = subparsers.add_parser("periods", help="estimate the cycle length of motion files (eq. 1)")
    p.add_argument("files", nargs="+", metavar="FILE", help="BVH or NPZ motion files")
    _period_range_args(p)
    p.add_argument("--json", metavar="OUT", help="write the report here (default: stdout)")
    p.add_argument("--plot", metavar="PNG", help="signal-to-noise curves (Figure 1, left)")
    p.set_defaults(func=run_periods)

    p = subparsers.add_parser("learn", help="learn a cyclic motion model (alignment + functional PCA)")
    p.add_argument("files", nargs="+", metavar="FILE", help="BVH or NPZ training files (NaN = missing)")
    p.add_argument("--out", required=True, metavar="MODEL.npz", help="model file to write")
    p.add_argument("--components", type=int, metavar="Q",
                   help="number of components (default: smallest explaining 90%% of the variance, at most 10)")
    p.add_argument("--fourier", type=int, default=20, metavar="N", help="Fourier coefficients per angle (default 20)")
    _period_range_args(p)
    p.add_argument("--json", metavar="REPORT", help="write the learning report here")
    p.add_argument("--plot-dir", metavar="DIR", help="write stn.png and aligned.png (Figure 1) here")
    p.add_argument("--bone-map", metavar="JSON",
                   help="the skeleton's canonical joints, {\"bones\": {\"LeftUpLeg\": \"<joint>\", ...}} "
                        "(default: detected from the names); kept with the model's skeleton")
    p.set_defaults(func=run_learn)

    p = subparsers.add_parser("fill", help="fill the missing values of motion files from a model")
    p.add_argument("inputs", nargs="+", metavar="IN", help="BVH or NPZ files with gaps (NaN)")
    p.add_argument("--model", required=True, metavar="MODEL.npz")
    p.add_argument("--out", required=True, metavar="OUT",
                   help="output .npz or .bvh for one input; a directory for several (each file keeps its name)")
    p.set_defaults(func=run_fill)

    p = subparsers.add_parser(
        "synth", help="synthesise a walk from a model",
        description="Synthesise a walk from a model. The root travels as the planted foot carries it, frame "
                    "by frame (the tracker's foot contact), at a height that keeps the feet's lowest point on "
                    "the floor, tilted and rocking as the training walks' pelvis did at each moment of the "
                    "cycle, and turned to face where it goes: the feet do not slide whatever the coefficients "
                    "and cadence do to the stride. A model without a skeleton moves the root at the learnt "
                    "stride instead.")
    p.add_argument("model", metavar="MODEL.npz")
    p.add_argument("--out", required=True, metavar="OUT", help="output .bvh (needs the training skeleton) or .npz")
    p.add_argument("--coeffs", default="", metavar="c1,c2,...", help="component coefficients in sigma units")
    p.add_argument("--cycles", type=float, default=4.0, metavar="N", help="number of cycles (default 4)")
    p.add_argument("--fps", type=float, metavar="F", help="frames per second (default: the training data's)")
    p.add_argument("--speed", type=float, default=1.0, metavar="S", help="cadence multiplier (default 1)")
    p.set_defaults(func=run_synth)


def _period_range_args(p):
    p.add_argument("--min-period", type=float, metavar="F",
                   help="shortest candidate period in frames (default 50 at 120 fps, scaled by fps)")
    p.add_argument("--max-period", type=float, metavar="F",
                   help="longest candidate period in frames (default 250 at 120 fps, scaled by fps)")


def _read(path):
    from ..core.mocap_io import read_sequence

    seq = read_sequence(path)
    seq.source = os.fspath(path)
    return seq


def _read_batch(batch):
    """The sequences of every file of ``batch`` that can be read."""
    return [s for s in (batch.attempt(p, _read, p) for p in batch.paths) if s is not None]


def _common_channels(seqs, batch):
    """Keep the sequences with the most common channel set, in the first one's channel order.

    A file of another skeleton (other joint names or channels) is refused
    rather than stopping the batch.
    """
    from collections import Counter

    if not seqs:
        return []
    counts = Counter(frozenset(s.channels) for s in seqs)
    best = max(counts.values())
    ref = next(s for s in seqs if counts[frozenset(s.channels)] == best)
    keep = []
    for s in seqs:
        have, want = set(s.channels), set(ref.channels)
        if have == want:
            keep.append(s if s.channels == ref.channels else s.select(ref.channels))
            continue
        lacking, extra = sorted(want - have), sorted(have - want)
        batch.refuse(s.source, f"{s.source}: channels differ from {ref.source} (the set of {best} of "
                     f"{len(seqs)} files)" + (f"; lacks {lacking[:3]}" if lacking else "")
                     + (f"; has extra {extra[:3]}" if extra else ""))
    return keep


def _estimate_batch(seqs, batch, args):
    """(sequences, period estimates) of the sequences whose cycle length can be found.

    Short takes (1.15-2 cycles) are read with the joint curve of the files given
    (:func:`~cyclic_motion.core.joint_period.estimate_periods`). A file that cannot be
    read at all is refused first, on its own, so that it does not stop the joint estimate;
    a file too short for its period is refused with the reason.
    """
    from ..core.joint_period import estimate_periods

    readable = [s for s in seqs if batch.attempt(s.source, estimate_periods, [_clip(s)], args.min_period,
                                                 args.max_period, return_errors=True) is not None]
    kept, estimates = [], []
    results = estimate_periods([_clip(s) for s in readable], args.min_period, args.max_period,
                               return_errors=True) if readable else []
    for s, e in zip(readable, results):
        if isinstance(e, CyclicMotionError):
            batch.refuse(s.source, e)
        else:
            kept.append(s)
            estimates.append(e)
    batch.require(len(kept))
    return kept, estimates


def _clip(s):
    return (s.angles, s.fps, s.source, s.channels)


def _say(text, to_stderr=False):
    """The one-line summary of a command that succeeded."""
    print(text, file=sys.stderr if to_stderr else sys.stdout)


def _json_bytes(report):
    return (json.dumps(report, indent=2, allow_nan=False) + "\n").encode("utf-8")


def _write(path, data):
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def _check_output(path, allowed=None):
    """Fail before any work if an output cannot be written where asked."""
    if path is None:
        return
    ext = os.path.splitext(path)[1].lower()
    if allowed is not None and ext not in allowed:
        raise CyclicMotionError(f"{path}: output must end in {' or '.join(allowed)}")
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise CyclicMotionError(f"{path}: directory {directory} does not exist")


def run_periods(args):
    """``periods``: cycle length per file; files that fail are refused, the rest reported."""
    _check_output(args.json)
    if args.plot:
        _check_output(args.plot, (".png",))
    batch = Batch("periods", args.files)
    seqs, estimates = _estimate_batch(_read_batch(batch), batch, args)
    rows = [{"file": s.source, "period": round(e.period, 4), "stn_peak": round(e.stn_peak, 4),
             "n_frames": int(s.n_frames), "fps": float(s.fps), "method": e.method, "n_cycles": round(e.n_cycles, 3)}
            for s, e in zip(seqs, estimates)]
    report = {"sequences": rows, "refused": batch.report()}
    outputs = [(args.json, _json_bytes(report))] if args.json else []
    if args.plot:
        from ..core.plots import stn_png

        outputs.append((args.plot, stn_png([e.curve for e in estimates], [os.path.basename(s.source) for s in seqs])))
    for path, data in outputs:
        _write(path, data)
    if not args.json:
        print(json.dumps(report, indent=2))
    seconds = [e.period / s.fps for s, e in zip(seqs, estimates)]
    # With the report on stdout the summary goes to stderr, so that stdout stays JSON.
    _say(f"periods of {len(rows)} file(s): {min(seconds):.3f}-{max(seconds):.3f} s per cycle{batch.tail()}",
         to_stderr=not args.json)
    return batch.status


def run_learn(args):
    """``learn``: fit a :class:`CyclicMotionModel` and write it (plus report and plots)."""
    from ..core.model import CyclicMotionModel

    _check_output(args.out, (".npz",))
    _check_output(args.json)
    if args.plot_dir and os.path.exists(args.plot_dir) and not os.path.isdir(args.plot_dir):
        raise CyclicMotionError(f"{args.plot_dir}: exists and is not a directory")
    start = time.perf_counter()
    bone_map = None
    if args.bone_map:
        from ..core.bone_maps import load_bone_map

        bone_map = load_bone_map(args.bone_map)
    batch = Batch("learn", args.files)
    seqs, estimates = _estimate_batch(_common_channels(_read_batch(batch), batch), batch, args)
    if bone_map is not None:
        from ..core.joints import with_bone_map

        for s in seqs:
            s.skeleton = with_bone_map(s.skeleton, bone_map, s.source)
    model = CyclicMotionModel(n_components=args.components, n_fourier=args.fourier,
                              min_period=args.min_period, max_period=args.max_period).fit(seqs, estimates=estimates)
    seconds = time.perf_counter() - start
    report = {
        "refused": batch.report(),
        "sequences": [
            {"file": s.source, "period": round(float(p), 4), "offset": round(float(o), 4), "n_cycles": int(k),
             "missing_fraction": round(float(f), 6), "period_method": how}
            for s, p, o, k, f, how in zip(seqs, model.periods_, model.offsets_, model.n_cycles_,
                                          model.missing_fraction_, model.period_methods_)
        ],
        "model": {
            "n_components": int(model.n_components_),
            "explained_variance_ratio": [round(float(v), 6) for v in model.explained_variance_ratio_],
            "iterations": int(model.n_iter_),
            "converged": bool(model.converged_),
            "channels": list(model.channels_),
            "alignment_iterations": int(model.alignment_.n_iter),
            "alignment_converged": bool(model.alignment_.converged),
            "phase_origin": _origin_text(model),
        },
        "seconds": round(seconds, 4),
    }
    outputs = []
    if args.plot_dir:
        from ..core.plots import aligned_png, stn_png

        names = [os.path.basename(s.source) for s in seqs]
        outputs.append((os.path.join(args.plot_dir, "stn.png"), stn_png(model.stn_curves_, names)))
        outputs.append((os.path.join(args.plot_dir, "aligned.png"),
                        aligned_png([s.angles for s in seqs], model.periods_, model.offsets_, list(model.channels_),
                                    names, reference=model.alignment_.reference, origin=_origin_text(model))))
    model.save(args.out)
    if args.json:
        _write(args.json, _json_bytes(report))
    if args.plot_dir:
        os.makedirs(args.plot_dir, exist_ok=True)
        for path, data in outputs:
            _write(path, data)
    explained = 100 * float(np.sum(model.explained_variance_ratio_))
    _say(f"learnt {model.n_components_} components ({explained:.0f}% of the variance) from "
         f"{int(model.n_cycles_.sum())} cycles of {len(seqs)} file(s){batch.tail()}: {args.out}")
    return batch.status


def _origin_text(model):
    if model.phase_channel in model.channels_:
        what = "minimum" if model.phase_extremum == "min" else "maximum"
        return f"{what} of {model.phase_channel} in the mean cycle"
    ch = model.channels_[model.alignment_.phase_channel]
    return f"{model.phase_extremum} of {ch} in the mean cycle ({model.phase_channel} absent)"


def _fill_one(model, path, out):
    from ..core.mocap_io import read_sequence

    seq = read_sequence(path)
    seq.source = path
    filled = model.fill(seq)
    if out.lower().endswith(".bvh"):
        if np.isnan(filled.angles).any():
            left = [c for c, bad in zip(filled.channels, np.isnan(filled.angles).any(axis=0)) if bad]
            raise ModelError(f"{path}: channels {left[:5]} are not in the model and stay missing; write .npz")
        if filled.skeleton is None:
            raise ModelError(f"{path}: has no skeleton, so it cannot be written as BVH; write .npz")
    return int(np.isnan(seq.angles).sum() - np.isnan(filled.angles).sum()), filled


def run_fill(args):
    """``fill``: each input with its missing values filled from a model."""
    from ..core.mocap_io import EXTENSIONS, write_sequence
    from ..core.model import CyclicMotionModel

    batch = Batch("fill", args.inputs)
    if len(batch.paths) == 1:
        _check_output(args.out, (".npz", ".bvh"))
        outputs = {batch.paths[0]: args.out}
    else:
        if os.path.exists(args.out) and not os.path.isdir(args.out):
            raise CyclicMotionError(f"{args.out}: with several inputs --out must be a directory")
        _check_output(args.out)
        outputs = {p: os.path.join(args.out, os.path.basename(p)) for p in batch.paths}
        names = [os.path.basename(p) for p in batch.paths]
        same = sorted({n for n in names if names.count(n) > 1})
        if same:
            raise CyclicMotionError(f"several inputs are named {same[0]}; they would be written to one file")
    model = CyclicMotionModel.load(args.model)
    done = []
    for path in batch.paths:
        out = outputs[path]
        if len(batch.paths) > 1 and os.path.splitext(out)[1].lower() not in EXTENSIONS:
            batch.refuse(path, f"{path}: not a .bvh or .npz file")
            continue
        if os.path.abspath(out) == os.path.abspath(path):
            batch.refuse(path, f"{path}: the output would overwrite the input")
            continue
        result = batch.attempt(path, _fill_one, model, path, out)
        if result is not None:
            done.append((out, *result))
    batch.require(len(done))
    if len(batch.paths) > 1:
        os.makedirs(args.out, exist_ok=True)
    for out, _, filled in done:
        write_sequence(filled, out)
    _say(f"filled {sum(n for _, n, _ in done)} missing values in {len(done)} file(s){batch.tail()}: {args.out}")
    return batch.status


def run_synth(args):
    """``synth``: a walk from the model's mean and components."""
    from ..core.mocap_io import write_sequence
    from ..core.model import CyclicMotionModel

    _check_output(args.out, (".npz", ".bvh"))
    try:
        coeffs = [float(c) for c in args.coeffs.split(",") if c.strip()] if args.coeffs else None
    except ValueError:
        raise CyclicMotionError(f"--coeffs must be comma-separated numbers, got {args.coeffs!r}") from None
    model = CyclicMotionModel.load(args.model)
    seq = model.synthesize(coeffs, n_cycles=args.cycles, fps=args.fps, speed=args.speed)
    if args.out.lower().endswith(".bvh") and seq.skeleton is None:
        raise ModelError(f"{args.model}: the model has no skeleton (trained from NPZ); write .npz instead")
    write_sequence(seq, args.out)
    _say(f"synthesised {seq.n_frames} frames at {seq.fps:g} fps: {args.out}")
    return 0
