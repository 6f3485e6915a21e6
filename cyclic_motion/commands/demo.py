"""``demo --out DIR``: the whole pipeline on the shipped sample data, ending in a report.

Steps: summarise the sample mocap; learn a model from the subject-07 walks with
the command line (model.npz, learn.json, the Figure 1 plots); in Blender, import
every sample, learn the same model from the armatures' actions, bake an
eigen-walk (scene.blend); render footage of a held-out walker (subject 02) with
ground truth; track it with the model and with the prior-only baseline and
evaluate both; track it again with the Blender operator and bake (tracked.blend);
track the shipped real video (sample_scenes/real) from its camera alone, the
walker found by the search, with overlay pictures in the report, and again in
Blender from a rest-pose armature with Find Walker (real_tracked.blend).
Each step appends to report.md.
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
    from ..blender.model_store import load_model, model_plots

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
                  f"on `{holder.name}` with its plots ({', '.join(model_plots(holder))}). "
                  f"*Bake Eigen-walk* at +1 sigma on component 1: action `{holder.animation_data.action.name}` "
                  "(one cycle, Cycles modifier). Everything is in `scene.blend`.\n")


HELD_OUT = "02_01"  # subject 02: not in the training set


def step_footage(work, report):
    """Render footage of the held-out walker with ground truth (default 640x480, 30 fps)."""
    from ..cli import main

    t = time.perf_counter()
    if main(["render", str(SAMPLE_DIR / "mocap" / f"{HELD_OUT}.bvh"), "--out", str(work / "footage")]):
        raise CyclicMotionError("render failed")
    import numpy as np

    truth = np.load(work / "footage" / "truth.npz")
    report.append("## Synthetic footage\n")
    report.append(f"`render {HELD_OUT}.bvh` (subject 02, not in the training set): {len(truth['joints'])} frames at "
                  f"{int(truth['resolution'][0])}x{int(truth['resolution'][1])}, {float(truth['fps']):g} fps, in "
                  f"{time.perf_counter() - t:.1f} s: `footage/footage.mp4`, `footage/truth.npz`, `footage/scene.blend`.\n")


def step_track(work, report):
    """Track the footage (the tracker and the prior-only baseline, same N and seed) and evaluate."""
    import json

    from ..cli import main

    runs = [("tracker", []), ("prior-only baseline", ["--baseline", "prior-only", "--no-overlay"])]
    rows = []
    for label, extra in runs:
        rdir = work / ("track" if not extra else "track_prior_only")
        if main(["track", str(work / "footage"), "--model", str(work / "model.npz"), "--out", str(rdir),
                 "--seed", "0", "--quiet", *extra]):
            raise CyclicMotionError(f"track ({label}) failed")
        if main(["evaluate", str(rdir), str(work / "footage"), "--json", str(rdir / "evaluation.json")]):
            raise CyclicMotionError(f"evaluate ({label}) failed")
        rows.append((label, json.loads((rdir / "evaluation.json").read_text())))
    report.append("## Tracking (N = 10^4 particles, seed 0)\n")
    report.append("| run | MPJPE (mm) | root-relative MPJPE (mm) | angle error (deg) | reprojection (px) | "
                  "frames | tracking fps |\n|---|---|---|---|---|---|---|")
    for label, e in rows:
        report.append(f"| {label} | {e['mpjpe_mm']:.1f} | {e['mpjpe_root_relative_mm']:.1f} | "
                      f"{e['angle_error_deg']:.2f} | {e['reprojection_px']:.1f} | {e['frames']} | "
                      f"{e['tracking_fps']:.1f} |")
    report.append("\nThe same command with the same seed reproduces these figures. `track/overlay.mp4` shows "
                  "the posterior mean over the footage.\n")


def step_blender_track(work, report):
    """The Track operator on the footage's scene: bake onto a new action, overlay strip, save."""
    import bpy
    import numpy as np

    from ..blender.headless import ensure_registered, run_operator, save_blend
    from ..blender.model_store import store_model
    from ..core.model import CyclicMotionModel

    bpy.ops.wm.open_mainfile(filepath=str(work / "footage" / "scene.blend"))
    ensure_registered()
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    store_model(arm, CyclicMotionModel.load(work / "model.npz"))
    strip = next(st for st in bpy.context.scene.sequence_editor.strips_all if st.type == "MOVIE")
    s = bpy.context.scene.cyclic_motion_track
    s.strip, s.armature, s.seed = strip.name, arm, 0
    # Find Walker (on by default) stands the walker on the floor: the scene's, as render wrote it (not the pose).
    with np.load(work / "footage" / "truth.npz") as z:
        s.floor = float(z["floor"])
    t = time.perf_counter()
    run_operator(bpy.ops.cyclic_motion.track)
    save_blend(work / "tracked.blend")
    report.append("## Tracking in Blender\n")
    report.append(f"The *Track* operator on strip `{strip.name}` of `footage/scene.blend`, started by *Find Walker* "
                  f"(the walker found in the first frames; the armature's pose is not read), in "
                  f"{time.perf_counter() - t:.1f} s: action "
                  f"`{arm.animation_data.action.name}` (the source action is kept), a `tracking_spread` "
                  "confidence curve, and the overlay strip above the footage; saved as `tracked.blend`.\n")


REAL = SAMPLE_DIR / "real"
#: Frames of the real clip's overlay shown in the report.
REAL_PICTURES = (0, 40, 80, 119)


def step_real(work, report):
    """The real video from its camera alone: the camera command, track with the search, overlay pictures."""
    import cv2
    import numpy as np

    from ..cli import main

    video, rdir = REAL / "walk_side.mp4", work / "real"
    rdir.mkdir()
    if main(["camera", "--calibration", str(REAL / "calibration.toml"), "--video", str(video),
             "--out", str(rdir / "camera.npz")]):
        raise CyclicMotionError("camera failed")
    t = time.perf_counter()
    if main(["track", str(video), "--init", str(rdir / "camera.npz"), "--model", str(work / "model.npz"),
             "--out", str(rdir / "track"), "--seed", "0", "--quiet"]):
        raise CyclicMotionError("track (real video) failed")
    seconds = time.perf_counter() - t
    with np.load(rdir / "track" / "result.npz") as r:
        found = {k: r[k] for k in ("init_heading", "init_position", "init_scale", "init_seconds")}
        n, scale = len(r["joints"]), float(np.median(r["scale"]))
    cap = cv2.VideoCapture(str(rdir / "track" / "overlay.mp4"))
    pictures = []
    for k in range(max(REAL_PICTURES) + 1):
        ok, img = cap.read()
        if not ok:
            break
        if k in REAL_PICTURES:
            pictures.append(f"real/overlay_{k:03d}.png")
            cv2.imwrite(str(work / pictures[-1]), img)
    cap.release()
    x, y, _ = found["init_position"]
    report.append("## A real video\n")
    report.append(f"`sample_scenes/real/walk_side.mp4` (Sports2D's demo clip, BSD-3: a woman walking side-on "
                  f"outdoors, a second person on a box behind): `camera --calibration` from its camera model, then "
                  f"`track` with no pose. The search found the walker at ({x:.2f}, {y:.2f}) m on the floor, heading "
                  f"{float(found['init_heading']):.0f} deg, size {float(found['init_scale']):.2f} of the model's "
                  f"skeleton, in {float(found['init_seconds']):.1f} s; {n} frames tracked in {seconds:.1f} s in all "
                  f"(median size {scale:.2f}). There is no ground truth: judge the overlay (`real/track/overlay.mp4`). "
                  "Frames " + ", ".join(str(k) for k in REAL_PICTURES) + ":\n")
    report.append(" ".join(f"![frame {p[-7:-4]}]({p})" for p in pictures) + "\n")


def step_real_blender(work, report):
    """Track the real video in Blender: a rest-pose armature, the calibration's camera, Track with Find Walker."""
    import bpy
    import numpy as np

    from ..blender.camera_io import pinhole_to_blender
    from ..blender.headless import ensure_registered, import_files, run_operator, save_blend
    from ..blender.model_store import store_model
    from ..core.camera import PinholeCamera
    from ..core.model import CyclicMotionModel

    blend = work / "real_tracked.blend"
    import_files([str(SAMPLE_DIR / "mocap" / f"{TRAINING[0]}.bvh")], str(blend))
    ensure_registered()
    scene = bpy.context.scene
    arm = bpy.data.objects[TRAINING[0]]
    # The model's own subject at rest: no action, the rest pose (Find Walker poses it).
    arm.animation_data_clear()
    store_model(arm, CyclicMotionModel.load(work / "model.npz"))
    with np.load(work / "real" / "camera.npz") as z:
        cam = PinholeCamera.from_arrays(z)
        fps = float(z["fps"])
    cam_obj = bpy.data.objects.new("real camera", bpy.data.cameras.new("real camera"))
    scene.collection.objects.link(cam_obj)
    pinhole_to_blender(cam, scene, cam_obj)
    scene.camera = cam_obj
    scene.render.fps, scene.render.fps_base = int(round(fps)), 1.0
    ed = scene.sequence_editor_create()
    strip = ed.strips.new_movie("walk_side", str(REAL / "walk_side.mp4"), channel=1, frame_start=1)
    scene.frame_start, scene.frame_end = 1, strip.frame_final_duration
    s = scene.cyclic_motion_track
    s.strip, s.armature, s.camera, s.seed, s.find_walker, s.floor = strip.name, arm, cam_obj, 0, True, 0.0
    t = time.perf_counter()
    run_operator(bpy.ops.cyclic_motion.track)
    save_blend(blend)
    report.append("## The real video in Blender\n")
    report.append(f"The *Track* operator on strip `{strip.name}` with *Find Walker* on, from the rest pose of "
                  f"armature `{arm.name}` (the model's subject 07), the scene camera set from the calibration, in "
                  f"{time.perf_counter() - t:.1f} s: action `{arm.animation_data.action.name}`, object scale "
                  f"{arm.scale[0]:.2f} (the estimated size); saved as `real_tracked.blend`.\n")


STEPS = (step_summary, step_learn, step_blender, step_footage, step_track, step_blender_track, step_real,
         step_real_blender)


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
