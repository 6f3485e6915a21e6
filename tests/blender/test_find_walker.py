"""Find Walker on the shipped rendered clip: the armature posed where the footage's truth has the walker,
undoable; Track with Find Walker on runs from the rest pose."""

import pathlib

import bpy
import numpy as np
import pytest

from cyclic_motion.blender.action_io import action_to_sequence
from cyclic_motion.blender.model_store import store_model
from cyclic_motion.blender.strips import strip_start
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel
from cyclic_motion.core.retarget import BVH_TO_BLENDER
from cyclic_motion.core.rotations import euler_to_matrix
from cyclic_motion.tracking.walker_search import heading_of

ROOT = pathlib.Path(__file__).resolve().parents[2]
FOOTAGE = ROOT / "sample_scenes" / "footage"


@pytest.fixture
def scene(tmp_path):
    bpy.ops.wm.open_mainfile(filepath=str(FOOTAGE / "scene.blend"))
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"), relative_remap=True)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    files = sorted((ROOT / "sample_scenes" / "mocap").glob("07_0*.bvh"))
    store_model(arm, CyclicMotionModel().fit([read_sequence(f) for f in files]))
    s = bpy.context.scene.cyclic_motion_track
    strip = next(st for st in bpy.context.scene.sequence_editor.strips_all if st.type == "MOVIE")
    with np.load(FOOTAGE / "truth.npz") as z:
        floor = float(z["floor"])       # the scene's floor, as a user states it (the pose is not read)
    s.strip, s.armature, s.particles, s.frames, s.overlay, s.floor = strip.name, arm, 200, 40, False, floor
    return arm, strip


def _truth():
    with np.load(FOOTAGE / "truth.npz") as z:
        return (heading_of(euler_to_matrix(z["root_rotation"][0], str(z["rotation_order"]))),
                BVH_TO_BLENDER @ z["root_position"][0])


def test_find_walker_poses_the_armature_where_the_walker_is(scene):
    arm, strip = scene
    # From the rest pose: nothing of the armature's pose is read.
    arm.animation_data.action = None
    for b in arm.pose.bones:
        b.rotation_mode = "XYZ"
        b.location, b.rotation_euler = (0, 0, 0), (0, 0, 0)
    before = len(bpy.data.actions)
    bpy.ops.ed.undo_push(message="before find")
    assert bpy.ops.cyclic_motion.find_walker() == {"FINISHED"}
    action = arm.animation_data.action
    assert action is not None and action.name.startswith("Found walker") and len(bpy.data.actions) == before + 1
    seq, frames = action_to_sequence(arm, 30.0)
    assert list(frames) == [strip_start(strip)]
    heading, root = _truth()
    # The action is in the armature object's space (the scene levels it by about a degree): to the world.
    M, C = np.array(arm.matrix_world), BVH_TO_BLENDER
    found = heading_of(C.T @ M[:3, :3] @ C @ euler_to_matrix(seq.root_rotation[0], seq.rotation_order))
    assert abs((found - heading + 180) % 360 - 180) <= 20, (found, heading)
    assert np.hypot(*(M[:3, :3] @ (C @ seq.root_position[0]) + M[:3, 3] - root)[:2]) < 0.4
    bpy.ops.ed.undo_push(message="after find")
    name = arm.name
    bpy.ops.ed.undo()
    assert len(bpy.data.actions) == before and bpy.data.objects[name].animation_data.action is None


def test_track_with_find_walker_runs_from_the_rest_pose(scene):
    arm, strip = scene
    s = bpy.context.scene.cyclic_motion_track
    assert s.find_walker                         # on by default
    arm.animation_data.action = None
    s.frames = 40
    assert bpy.ops.cyclic_motion.track() == {"FINISHED"}
    seq, frames = action_to_sequence(arm, 30.0)
    assert len(frames) == 40
    with np.load(FOOTAGE / "truth.npz") as z:
        truth_root = z["root_position"][:40] @ BVH_TO_BLENDER.T
    hips = []
    for f in (0, 20, 39):
        bpy.context.scene.frame_set(strip_start(strip) + f)
        hips.append(np.array(arm.matrix_world @ arm.pose.bones["Hips"].head))
    assert np.linalg.norm(np.array(hips)[:, :2] - truth_root[[0, 20, 39], :2], axis=1).max() < 0.5
