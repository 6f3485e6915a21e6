"""sample_scenes/headless_pipeline.py runs with the bpy module and leaves a tracked scene."""

import pathlib
import subprocess
import sys

import bpy

from cyclic_motion.blender.model_store import has_model

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_pipeline_script(tmp_path):
    run = subprocess.run([sys.executable, str(ROOT / "sample_scenes" / "headless_pipeline.py"), "--out", str(tmp_path),
                          "--particles", "300", "--frames", "12"], capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    for f in ("model.npz", "footage/footage.mp4", "footage/truth.npz", "pipeline.blend"):
        assert (tmp_path / f).exists(), f
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "pipeline.blend"))
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    assert arm.animation_data.action.name.startswith("Tracked")
    assert has_model(arm)
    assert any(s.name.endswith("overlay") for s in bpy.context.scene.sequence_editor.strips_all)
