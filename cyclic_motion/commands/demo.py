"""``demo --out DIR``: the whole pipeline on the shipped sample data, ending in a report.

Steps so far: import every sample mocap file into one Blender scene and summarise
it. Later steps (learn, render, track, evaluate) append to the same report.
The output is built in a temporary folder beside DIR and moved into place only
when every step succeeded, so a failed run never leaves a half-written DIR.
"""

import os
import pathlib
import shutil
import tempfile
import time

from ..core.errors import CyclicMotionError
from ..core.mocap_io import read_sequence
from .mocap import format_summary, sequence_summary

SAMPLE_DIR = pathlib.Path(__file__).resolve().parents[2] / "sample_scenes"


def sample_mocap():
    """list of pathlib.Path: the shipped BVH files."""
    files = sorted((SAMPLE_DIR / "mocap").glob("*.bvh"))
    if not files:
        raise CyclicMotionError(f"no sample mocap in {SAMPLE_DIR / 'mocap'}")
    return files


def step_import(work, report):
    """Import the samples into a .blend and summarise each file."""
    from ..blender.headless import import_files

    files = sample_mocap()
    report.append("## Sample motion capture\n")
    report.append("| file | frames | fps | seconds | joints | notes |\n|---|---|---|---|---|---|")
    for f in files:
        s = sequence_summary(f, read_sequence(f))
        print(format_summary(s))
        report.append(f"| {s['file']} | {s['frames']} | {s['fps']:g} | {s['seconds']:.2f} | {s['joints']} | {'; '.join(s['notes'])} |")
    t = time.perf_counter()
    lines = import_files([str(f) for f in files], str(work / "mocap.blend"))
    seconds = time.perf_counter() - t
    for line in lines:
        print(line)
    report.append(f"\nImported all {len(files)} files onto new armatures in {seconds:.2f} s: `mocap.blend`.\n")


STEPS = (step_import,)


def run_demo(args):
    out = pathlib.Path(args.out).resolve()
    if out.exists() and any(out.iterdir()) and not args.overwrite:
        raise CyclicMotionError(f"{out}: exists and is not empty (use --overwrite to replace it)")
    out.parent.mkdir(parents=True, exist_ok=True)
    work = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        report = ["# cyclic_motion demo report\n"]
        start = time.perf_counter()
        for step in STEPS:
            step(work, report)
        report.append(f"Total time: {time.perf_counter() - start:.1f} s.\n")
        (work / "report.md").write_text("\n".join(report) + "\n", encoding="utf-8")
        if out.exists():
            shutil.rmtree(out)
        os.replace(work, out)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    print(f"report: {out / 'report.md'}")
    return 0


def add_parser(sub):
    p = sub.add_parser("demo", help="run the whole pipeline on the shipped sample data (needs bpy)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--overwrite", action="store_true", help="replace DIR if it is not empty")
    p.set_defaults(func=run_demo)
