"""The Track operator on the shipped rendered clip: a new action whose joints match the
command line's result.npz and the truth within the tracker's own error; partial bake on
cancel; undo; bad input."""

import pathlib
import subprocess
import sys

import bpy
import numpy as np
import pytest

from cyclic_motion.blender.action_io import action_to_sequence
from cyclic_motion.blender.model_store import store_model
from cyclic_motion.blender.strips import strip_start
from cyclic_motion.blender.tracking import SPREAD_PROP, bake_result, track_steps
from cyclic_motion.core.joints import evaluation_joints
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel

ROOT = pathlib.Path(__file__).resolve().parents[2]
FOOTAGE = ROOT / "sample_scenes" / "footage"
N, SEED, FRAMES = 400, 3, 16


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "walks07.npz"
    CyclicMotionModel().fit([read_sequence(f) for f in sorted((ROOT / "sample_scenes" / "mocap").glob("07_0*.bvh"))]).save(path)
    return path


@pytest.fixture
def footage_scene(model_path, tmp_path):
    bpy.ops.wm.open_mainfile(filepath=str(FOOTAGE / "scene.blend"))
    # Work on a copy: the overlay movie is written beside the .blend, never into the repository.
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"), relative_remap=True)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    store_model(arm, CyclicMotionModel.load(model_path))
    s = bpy.context.scene.cyclic_motion_track
    strip = next(st for st in bpy.context.scene.sequence_editor.strips_all if st.type == "MOVIE")
    s.strip, s.armature, s.particles, s.seed, s.frames, s.overlay = strip.name, arm, N, SEED, FRAMES, True
    s.find_walker = False    # these tests start from the armature's pose (test_find_walker.py: the search)
    return arm, strip


def world_joints(seq, skeleton):
    """(T, 15, 3) evaluation joints of a sequence on a skeleton (the tracker's own joint definition)."""
    joints = evaluation_joints(skeleton)
    kin = Kinematics(skeleton, seq.channels, seq.rotation_order, joints=set(joints.joints.tolist()), dtype=np.float64)
    return joints.positions(kin(seq.angles, seq.root_position, seq.root_rotation))


def test_track_operator_bakes_what_the_tracker_found(footage_scene, model_path, tmp_path):
    arm, strip = footage_scene
    assert bpy.data.filepath == str(tmp_path / "scene.blend")
    source = arm.animation_data.action
    source_keys = sum(len(fc.keyframe_points) for fc in source.layers[0].strips[0].channelbags[0].fcurves)
    assert bpy.ops.cyclic_motion.track() == {"FINISHED"}
    baked = arm.animation_data.action
    assert baked != source and baked.name.startswith("Tracked") and source.name in bpy.data.actions
    assert sum(len(fc.keyframe_points) for fc in source.layers[0].strips[0].channelbags[0].fcurves) == source_keys
    assert any(s.name.endswith("overlay") and s.channel == strip.channel + 1 for s in bpy.context.scene.sequence_editor.strips_all)
    seq, frames = action_to_sequence(arm, 30.0)
    assert len(frames) == FRAMES and frames[0] == strip_start(strip)
    ours = world_joints(seq, seq.skeleton)
    # The same clip through the command line, same N and seed.
    assert (tmp_path / f"{strip.name}_overlay.mp4").exists() and not list(FOOTAGE.glob("*overlay*"))
    rdir = tmp_path / "r"
    run = subprocess.run([sys.executable, "-m", "cyclic_motion", "track", str(FOOTAGE), "--model", str(model_path),
                          "--out", str(rdir), "--particles", str(N), "--seed", str(SEED), "--frames", str(FRAMES),
                          "--no-overlay", "--quiet"], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr
    result = np.load(rdir / "result.npz")
    truth = np.load(FOOTAGE / "truth.npz")["joints"][:FRAMES]
    err_cli = np.linalg.norm(result["joints"] - truth, axis=2).mean()
    err_ours = np.linalg.norm(ours - truth, axis=2).mean()
    diff = np.linalg.norm(ours - result["joints"], axis=2).mean()
    # Baking loses nothing: the action's joints are the tracker's (the operator initialises
    # from the rig's keys, float32, so the two runs are not bit-identical).
    assert diff < 0.5 * err_cli + 0.005, (diff, err_cli)
    assert err_ours < 1.5 * err_cli + 0.01, (err_ours, err_cli)
    # The confidence curve: one key per frame, the particles' spread in metres.
    curves = [fc for fc in baked.layers[0].strips[0].channelbags[0].fcurves if fc.data_path == f'["{SPREAD_PROP}"]']
    assert len(curves) == 1 and len(curves[0].keyframe_points) == FRAMES
    assert all(0 <= k.co[1] < 1.0 for k in curves[0].keyframe_points)


def test_cancelled_run_keeps_a_partial_action(footage_scene):
    arm, strip = footage_scene
    source = arm.animation_data.action
    state = {}
    steps = track_steps(bpy.context, bpy.context.scene.cyclic_motion_track, state)
    for _ in range(6):  # reading + 5 frames
        next(steps)
    steps.close()  # what ESC does
    assert arm.animation_data.action == source  # nothing baked yet
    result = state["tracker"].result()
    assert len(result["spread"]) == 5 and bool(result["partial"])
    action = bake_result(bpy.context, state, result, partial=True)
    assert action.name.endswith("(partial)") and source.name in bpy.data.actions
    seq, frames = action_to_sequence(arm, 30.0)
    assert len(frames) == 5


def test_track_settings_are_the_tracker_options(footage_scene):
    # One source of defaults: every flag field of TrackerOptions is a property with its default,
    # and the settings build the options the tracker runs with.
    import dataclasses

    from cyclic_motion.blender.tracking import tracker_options
    from cyclic_motion.tracking.options import TrackerOptions, cli_fields, field_default

    s = bpy.context.scene.cyclic_motion_track
    fresh = bpy.context.scene.bl_rna.properties["cyclic_motion_track"].fixed_type
    for f in cli_fields(TrackerOptions):
        prop = fresh.properties[f.name]
        if f.name != "baseline":
            assert prop.default == pytest.approx(field_default(f), rel=1e-7), f.name   # floats are single there
    assert tracker_options(s) == dataclasses.replace(TrackerOptions(), particles=s.particles, seed=s.seed)
    keep = (s.silhouette, s.baseline)
    s.silhouette, s.baseline = False, "PRIOR_ONLY"
    try:
        opts = tracker_options(s)
        assert opts.silhouette is False and opts.baseline == "prior-only" and opts.particles == s.particles
        assert dataclasses.replace(opts, silhouette=True, baseline=None, particles=TrackerOptions().particles,
                                   seed=0, threads=TrackerOptions().threads) == TrackerOptions()
    finally:
        s.silhouette, s.baseline = keep


def test_the_estimated_size_scales_the_armature(footage_scene):
    # With the scale in the state, the armature object shows the person's size (the median estimate),
    # and the baked root, in the scaled object's space, lands where the tracker put it.
    arm, strip = footage_scene
    s = bpy.context.scene.cyclic_motion_track
    s.scale, s.overlay = True, False
    state = {}
    for _ in track_steps(bpy.context, s, state):
        pass
    result = state["tracker"].result()
    size = float(np.median(result["scale"]))
    assert 0.95 < size < 1.05 and size != 1.0               # the sample walker is the skeleton's size
    assert tuple(arm.scale) == pytest.approx((size,) * 3)
    assert arm.animation_data.action["cyclic_motion_tracking"]["scale"] == pytest.approx(size)
    bpy.context.scene.frame_set(strip_start(strip) + 5)
    hips = arm.matrix_world @ arm.pose.bones["Hips"].head
    from cyclic_motion.core.retarget import BVH_TO_BLENDER
    np.testing.assert_allclose(np.array(hips), BVH_TO_BLENDER @ result["root_position"][5], atol=2e-3)


def test_undo_removes_the_tracked_action(footage_scene):
    arm, _ = footage_scene
    bpy.context.scene.cyclic_motion_track.overlay = False
    before = (len(bpy.data.actions), arm.animation_data.action.name)
    bpy.ops.ed.undo_push(message="before track")
    assert bpy.ops.cyclic_motion.track() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="after track")
    name = arm.name
    bpy.ops.ed.undo()
    arm = bpy.data.objects[name]
    assert (len(bpy.data.actions), arm.animation_data.action.name) == before


def test_bad_settings_report_and_change_nothing(footage_scene, tmp_path):
    arm, strip = footage_scene
    s = bpy.context.scene.cyclic_motion_track
    ed = bpy.context.scene.sequence_editor

    def refused(match):
        before = (len(bpy.data.actions), len(ed.strips_all), arm.animation_data.action.name)
        with pytest.raises(RuntimeError, match=match):
            bpy.ops.cyclic_motion.track()
        assert (len(bpy.data.actions), len(ed.strips_all), arm.animation_data.action.name) == before

    s.strip = ""
    refused("choose the movie or image-sequence strip")
    try:
        colour = ed.strips.new_effect(name="Colour", type="COLOR", channel=5, frame_start=1, frame_end=10)
    except TypeError:  # Blender 5.x names the end by length
        colour = ed.strips.new_effect(name="Colour", type="COLOR", channel=5, frame_start=1, length=10)
    s.strip = colour.name
    refused("is a color strip")
    missing = ed.strips.new_movie(name="Gone", filepath=str(FOOTAGE / "footage.mp4"), channel=6, frame_start=1)
    missing.filepath = str(tmp_path / "gone.mp4")
    s.strip = missing.name
    refused("is missing")
    s.strip = strip.name
    s.frames = 10_000
    refused("frame range")
    s.frames = FRAMES
    cam = bpy.context.scene.camera
    bpy.context.scene.camera = None
    refused("no camera")
    bpy.context.scene.camera = cam
    del arm["cyclic_motion_models"]
    refused("holds no cyclic motion model")
