"""Mocap commands: ``info`` (no Blender needed) and ``import`` (into a .blend)."""

import json
import os
import time

from ..core.atomic import atomic_write
from ..core.errors import CyclicMotionError
from ..core.mocap_io import read_sequence
from .batch import Batch


def sequence_summary(path, seq):
    """dict: what a user wants to know about a motion file at a glance."""
    sk = seq.skeleton
    return {
        "file": os.path.basename(str(path)),
        "frames": seq.n_frames,
        "fps": seq.fps,
        "seconds": round(seq.n_frames / seq.fps, 3),
        "channels": seq.n_channels,
        "joints": sk.n_joints if sk is not None else None,
        "metres_per_unit": sk.unit_scale if sk is not None else None,
        "missing_fraction": round(seq.missing_fraction(), 6),
        "notes": list(seq.notes),
    }


def format_summary(s):
    """str: one line of a summary dict."""
    joints = f"{s['joints']} joints, " if s["joints"] is not None else ""
    line = (f"{s['file']}: {s['frames']} frames at {s['fps']:g} fps ({s['seconds']:.2f} s), "
            f"{joints}{s['channels']} channels, {100 * s['missing_fraction']:.1f}% missing")
    if s["notes"]:
        line += "; " + "; ".join(s["notes"])
    return line


def _write_json(path, data):
    with atomic_write(path, "w") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")


def run_info(args):
    batch = Batch("info", args.files)
    summaries = []
    for p in batch.paths:
        seq = batch.attempt(p, read_sequence, p, None, not args.no_trim)
        if seq is not None:
            summaries.append(sequence_summary(p, seq))
    batch.require(len(summaries))
    for s in summaries:
        print(format_summary(s))
    if args.json:
        _write_json(args.json, {"sequences": summaries, "refused": batch.report()})
    print(f"read {len(summaries)} file(s){batch.tail()}")
    return batch.status


def run_import(args):
    from ..blender.headless import import_files

    if os.path.exists(args.out) and not args.overwrite:
        raise CyclicMotionError(f"{args.out}: exists (use --overwrite to replace it)")
    start = time.perf_counter()
    results = import_files(args.files, args.out, target_rig=args.target_rig, trim=not args.no_trim,
                           frame_start=args.frame_start, fps_mode=args.fps_mode.upper())
    for line in results:
        print(line)
    print(f"saved {args.out} in {time.perf_counter() - start:.2f} s")
    return 0


def add_parser(sub):
    p = sub.add_parser("info", help="summarise BVH/NPZ motion files (no Blender needed)")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--json", metavar="OUT", help="also write the summaries as JSON")
    p.add_argument("--no-trim", action="store_true", help="keep calibration frames")
    p.set_defaults(func=run_info)

    p = sub.add_parser("import", help="import motion files onto armatures and save a .blend (needs bpy)")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--out", required=True, metavar="BLEND")
    p.add_argument("--target-rig", metavar="BLEND", help="retarget onto the first armature of this .blend instead of new armatures")
    p.add_argument("--frame-start", type=int, default=1)
    p.add_argument("--fps-mode", choices=("keep", "scene", "resample"), default="keep")
    p.add_argument("--no-trim", action="store_true", help="keep calibration frames")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=run_import)
