"""A pipeline TD's script: the whole cyclic_motion pipeline through its operators.

    blender -b --python sample_scenes/headless_pipeline.py -- --out /tmp/pipeline [--particles 2000]
    python sample_scenes/headless_pipeline.py --out /tmp/pipeline      (a Python with the bpy module)

Import the subject-07 walks onto armatures, learn a model on the first and export
it, render footage of a held-out walker (02_01) with ground truth, open that
scene, put the model on its armature, track the footage strip and bake; save
``pipeline.blend`` in the output folder. Every step is an operator call a user
could make in the UI; an error report stops the script with exit status 1.
"""

import argparse
import os
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
MOCAP = HERE / "mocap"

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", required=True)
parser.add_argument("--particles", type=int, default=10000)
parser.add_argument("--frames", type=int, default=0, help="frames of footage to render and track (0: all)")
args = parser.parse_args(argv)

import bpy  # noqa: E402

if not hasattr(bpy.types, "CYCLIC_MOTION_OT_import_mocap"):
    # A bare bpy module: register the add-on from this repository.
    sys.path.insert(0, str(HERE.parent))
    import cyclic_motion

    cyclic_motion.register()


def step(what, op, **kw):
    print(f"pipeline: {what}")
    try:
        result = op(**kw)
    except RuntimeError as exc:
        sys.exit(f"pipeline: {what} failed: {str(exc).strip()}")
    if "FINISHED" not in result:
        sys.exit(f"pipeline: {what} did not finish")


out = pathlib.Path(args.out).resolve()
out.mkdir(parents=True, exist_ok=True)
bpy.ops.wm.read_factory_settings(use_empty=True)
walks = sorted(MOCAP.glob("07_0*.bvh"))
for f in walks:
    step(f"import {f.name}", bpy.ops.cyclic_motion.import_mocap, filepath=str(f))
for o in bpy.data.objects:
    o.select_set(True)
holder = bpy.data.objects[walks[0].stem]
bpy.context.view_layer.objects.active = holder
step("learn", bpy.ops.cyclic_motion.learn_model)
step("export model", bpy.ops.cyclic_motion.export_model, filepath=str(out / "model.npz"))
step("render footage", bpy.ops.cyclic_motion.render_footage, mocap=str(MOCAP / "02_01.bvh"),
     output=str(out / "footage"), frames=args.frames, overwrite=True)
bpy.ops.wm.open_mainfile(filepath=str(out / "footage" / "scene.blend"))
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
bpy.context.view_layer.objects.active = arm
step("import model", bpy.ops.cyclic_motion.import_model, filepath=str(out / "model.npz"))
settings = bpy.context.scene.cyclic_motion_track
settings.strip = next(s.name for s in bpy.context.scene.sequence_editor.strips_all if s.type == "MOVIE")
settings.armature = arm
settings.particles = args.particles
step("track", bpy.ops.cyclic_motion.track)
bpy.ops.wm.save_as_mainfile(filepath=str(out / "pipeline.blend"))
print(f"pipeline: saved {out / 'pipeline.blend'} (action '{arm.animation_data.action.name}')")
sys.stdout.flush()
os._exit(0)  # the bpy module can hang while tearing down
