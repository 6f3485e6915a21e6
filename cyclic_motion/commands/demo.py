"""``demo --out DIR``: the whole pipeline on the shipped sample data, ending in a report.

Steps so far: summarise the sample mocap; learn a model from the subject-07 walks
with the command line (model.npz, learn.json, the Figure 1 plots); in Blender,
import every sample, learn the same model from the armatures' actions, bake an
eigen-walk, and save it all in scene.blend. Each step appends to report.md.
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


TRAINING = ("07_01", "07_02", "07_03", "07_06", "07_12")


def step_summary(work, report):
    """Per-file summary of the shipped mocap."""
    files = sample_mocap()
    report.append("## Sample motion capture\n")
    report.append("| file | frames | fps | seconds | joints | notes |\n|---|---|---|---|---|---|")
    for f in files:
        s = sequence_summary(f, read_sequence(f))
        print(format_summary(s))
        report.append(f"| {s['file']} | {s['frames']} | {s['fps']:g} | {s['seconds']:.2f} | {s['joints']} | {'; '.join(s['notes'])} |")


def step_learn(work, report):
    """The command line's learn on the subject-07 walks (bpy-free path)."""
    import json

    from ..cli import main

    files = [str(SAMPLE_DIR / "mocap" / f"{n}.bvh") for n in TRAINING]
    t = time.perf_counter()
    code = main(["learn", *files, "--out", str(work / "model.npz"), "--json", str(work / "learn.json"),
                 "--plot-dir", str(work / "plots")])
    if code:
        raise CyclicMotionError("learn failed")
    seconds = time.perf_counter() - t
    r = json.loads((work / "learn.json").read_text())
    m = r["model"]
    report.append("## Learning (command line)\n")
    report.append(f"`learn` on {len(files)} walks of subject 07 in {seconds:.2f} s: {m['n_components']} components "
                  f"explaining {100 * sum(m['explained_variance_ratio'][: m['n_components']]):.1f} % of the variance, "
                  f"FPCA {'converged' if m['converged'] else 'not converged'} in {m['iterations']} iterations.\n")
    report.append("| file | period (frames) | offset | cycles | missing |\n|---|---|---|---|---|")
    for s in r["sequences"]:
        report.append(f"| {os.path.basename(s['file'])} | {s['period']:.2f} | {s['offset']:.2f} | {s['n_cycles']} | "
                      f"{100 * s['missing_fraction']:.1f} % |")
    plots = sorted(p.name for p in (work / "plots").glob("*.png"))
    report.append("\nFigure 1 of the paper: " + ", ".join(f"`plots/{p}`" for p in plots) + "\n")


def step_blender(work, report):
    """Import every sample into Blender, learn from the 07 armatures, bake an eigen-walk."""
    import bpy

    from ..blender.headless import ensure_registered, import_files, run_operator, save_blend
    from ..blender.model_store import load_model

    files = sample_mocap()
    t = time.perf_counter()
    lines = import_files([str(f) for f in files], str(work / "scene.blend"))
    seconds = time.perf_counter() - t
    for line in lines:
        print(line)
    report.append(f"\nImported all {len(files)} files onto new armatures in {seconds:.2f} s.\n")
    ensure_registered()
    for o in bpy.data.objects:
        o.select_set(o.name in TRAINING)
    holder = bpy.data.objects[TRAINING[0]]
    bpy.context.view_layer.objects.active = holder
    t = time.perf_counter()
    run_operator(bpy.ops.cyclic_motion.learn_model)
    learn_s = time.perf_counter() - t
    model = load_model(holder)
    holder.cyclic_motion_walk.coeffs[0] = 1.0
    run_operator(bpy.ops.cyclic_motion.bake_eigenwalk)
    save_blend(work / "scene.blend")
    report.append("## In Blender\n")
    report.append(f"*Learn Model* on the armatures {', '.join(TRAINING)} in {learn_s:.2f} s: {model.n_components_} "
                  f"components, periods {', '.join(f'{p:.1f}' for p in model.periods_)} frames; the model is stored "
                  f"on `{holder.name}` with its plots ({', '.join(holder['cyclic_motion_plots'])}). "
                  f"*Bake Eigen-walk* at +1 sigma on component 1: action `{holder.animation_data.action.name}` "
                  "(one cycle, Cycles modifier). Everything is in `scene.blend`.\n")


STEPS = (step_summary, step_learn, step_blender)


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
