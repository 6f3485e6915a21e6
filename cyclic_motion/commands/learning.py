"""Learning commands: ``periods``, ``learn``, ``fill``, ``synth`` (no bpy needed).

Every output is computed in full before anything is written, and each file is
written atomically, so a failing command leaves existing outputs untouched.
"""

import json
import os
import time

import numpy as np

from ..core.atomic import atomic_write
from ..core.errors import CyclicMotionError, ModelError, SequenceError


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
    p.set_defaults(func=run_learn)

    p = subparsers.add_parser("fill", help="fill the missing values of a motion file from a model")
    p.add_argument("input", metavar="IN", help="BVH or NPZ file with gaps (NaN)")
    p.add_argument("--model", required=True, metavar="MODEL.npz")
    p.add_argument("--out", required=True, metavar="OUT", help="output .npz or .bvh")
    p.set_defaults(func=run_fill)

    p = subparsers.add_parser("synth", help="synthesise a walk from a model")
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


def _read_all(paths):
    from ..core.mocap_io import read_sequence

    if not paths:
        raise SequenceError("no input files given")
    seqs = []
    for path in paths:
        seq = read_sequence(path)
        seq.source = os.fspath(path)
        seqs.append(seq)
    return seqs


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
    """``periods``: cycle length per file."""
    from ..core.joint_period import estimate_periods

    _check_output(args.json)
    if args.plot:
        _check_output(args.plot, (".png",))
    seqs = _read_all(args.files)
    rows, curves = [], []
    # short takes (1.15-2 cycles) are read with the joint curve of the files given
    ests = estimate_periods([(s.angles, s.fps, s.source, s.channels) for s in seqs], args.min_period,
                            args.max_period)
    for seq, est in zip(seqs, ests):
        curves.append(est.curve)
        rows.append({"file": seq.source, "period": round(est.period, 4), "stn_peak": round(est.stn_peak, 4),
                     "n_frames": int(seq.n_frames), "fps": float(seq.fps), "method": est.method,
                     "n_cycles": round(est.n_cycles, 3)})
    outputs = [(args.json, _json_bytes({"sequences": rows}))] if args.json else []
    if args.plot:
        from ..core.plots import stn_png

        outputs.append((args.plot, stn_png(curves, [os.path.basename(s.source) for s in seqs])))
    for path, data in outputs:
        _write(path, data)
    if not args.json:
        print(json.dumps({"sequences": rows}, indent=2))
    return 0


def run_learn(args):
    """``learn``: fit a :class:`CyclicMotionModel` and write it (plus report and plots)."""
    from ..core.model import CyclicMotionModel

    _check_output(args.out, (".npz",))
    _check_output(args.json)
    if args.plot_dir and os.path.exists(args.plot_dir) and not os.path.isdir(args.plot_dir):
        raise CyclicMotionError(f"{args.plot_dir}: exists and is not a directory")
    start = time.perf_counter()
    seqs = _read_all(args.files)
    model = CyclicMotionModel(n_components=args.components, n_fourier=args.fourier,
                              min_period=args.min_period, max_period=args.max_period).fit(seqs)
    seconds = time.perf_counter() - start
    report = {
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
    return 0


def _origin_text(model):
    if model.phase_channel in model.channels_:
        what = "minimum" if model.phase_extremum == "min" else "maximum"
        return f"{what} of {model.phase_channel} in the mean cycle"
    ch = model.channels_[model.alignment_.phase_channel]
    return f"{model.phase_extremum} of {ch} in the mean cycle ({model.phase_channel} absent)"


def run_fill(args):
    """``fill``: the input with its missing values filled from a model."""
    from ..core.mocap_io import read_sequence, write_sequence
    from ..core.model import CyclicMotionModel

    _check_output(args.out, (".npz", ".bvh"))
    model = CyclicMotionModel.load(args.model)
    seq = read_sequence(args.input)
    seq.source = args.input
    filled = model.fill(seq)
    if np.isnan(filled.angles).any() and args.out.lower().endswith(".bvh"):
        left = [c for c, bad in zip(filled.channels, np.isnan(filled.angles).any(axis=0)) if bad]
        raise ModelError(f"{args.input}: channels {left[:5]} are not in the model and stay missing; write .npz")
    write_sequence(filled, args.out)
    return 0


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
    return 0
