"""Core forward kinematics equals Blender's pose evaluation; the pinhole camera projects where
bpy_extras.object_utils.world_to_camera_view does."""

import dataclasses
import os

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

from cyclic_motion.blender.camera_io import pinhole_from_blender, pinhole_to_blender
from cyclic_motion.blender.mocap_import import import_mocap
from cyclic_motion.core.errors import CyclicMotionError
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.mocap_io import read_sequence, write_sequence

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WALK = os.path.join(REPO, "sample_scenes", "mocap", "02_01.bvh")


def blender_pose(obj, names, frame):
    """(B, 4, 4) pose-bone matrices (armature space; the armature is at identity) at a scene frame."""
    bpy.context.scene.frame_set(frame)
    return np.array([np.array(obj.pose.bones[n].matrix) for n in names])


def check_against_blender(obj, seq, rows, frame_of_row, tol):
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, dtype=np.float64)
    pose = kin(seq.angles[rows], seq.root_position[rows], seq.root_rotation[rows])
    names = [seq.skeleton.names[j] for j in kin.joints]
    rest = np.array([np.array(obj.data.bones[n].matrix_local)[:3, :3] for n in names])
    T = pose.transforms()
    for i, row in enumerate(rows):
        M = blender_pose(obj, names, frame_of_row(row))
        np.testing.assert_allclose(T[i, :, :3, 3], M[:, :3, 3], atol=tol)
        np.testing.assert_allclose(T[i, :, :3, :3] @ rest, M[:, :3, :3], atol=tol)


def test_forward_kinematics_equals_pose_bones_matrix_on_mocap(empty_scene):
    obj, _, _ = import_mocap(empty_scene, WALK, frame_start=1)
    seq = read_sequence(WALK)
    check_against_blender(obj, seq, [0, 57, 200, seq.n_frames - 1], lambda r: r + 1, 2e-5)


def test_forward_kinematics_equals_pose_bones_matrix_on_random_angles(empty_scene, tmp_path):
    seq = read_sequence(WALK).frames(0, 6)
    rng = np.random.default_rng(7)
    seq = dataclasses.replace(seq, angles=rng.uniform(-1.2, 1.2, seq.angles.shape),
                              root_rotation=rng.uniform(-3, 3, (6, 3)), root_position=rng.normal(0, 2, (6, 3)))
    path = tmp_path / "random.bvh"
    write_sequence(seq, path)
    obj, _, _ = import_mocap(empty_scene, str(path), frame_start=1, trim=False, scale=1.0)
    check_against_blender(obj, read_sequence(path, scale=1.0, trim=False), list(range(6)), lambda r: r + 1, 2e-5)


def camera_scene(context):
    scene = context.scene
    cd = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cd)
    scene.collection.objects.link(cam)
    scene.camera = cam
    return scene, cam


@pytest.mark.parametrize("trial", range(6))
def test_projection_equals_world_to_camera_view(empty_scene, trial):
    scene, cam = camera_scene(empty_scene)
    rng = np.random.default_rng(trial)
    r = scene.render
    r.resolution_x, r.resolution_y = [(320, 240), (240, 320), (641, 479)][trial % 3]
    # Not 50 % of an odd size: the render rounds it down, world_to_camera_view keeps the exact aspect.
    r.resolution_percentage = 50 if trial % 3 < 2 and trial % 2 else 100
    r.pixel_aspect_x, r.pixel_aspect_y = [(1, 1), (1, 1.3), (1.4, 1)][trial % 3]
    cd = cam.data
    cd.sensor_fit = ("AUTO", "HORIZONTAL", "VERTICAL")[trial % 3]
    cd.sensor_height = 18 + trial
    cd.lens = 20 + 12 * trial
    cd.shift_x, cd.shift_y = rng.uniform(-0.3, 0.3, 2)
    cam.location = rng.normal(0, 3, 3)
    cam.rotation_euler = rng.uniform(-3, 3, 3)
    cam.scale = (1.3, 1.3, 1.3)  # object scale must not leak into R
    empty_scene.view_layer.update()
    pin = pinhole_from_blender(scene)
    w, h = pin.resolution
    # Points in front of the camera, spread over (and beyond) the view.
    rays = np.column_stack([rng.uniform(-1.2, 1.2, (200, 2)), np.ones(200)]) * rng.uniform(0.5, 30, (200, 1))
    world = (rays - pin.t) @ pin.R
    uv, depth = pin.project(world)
    ref = np.array([tuple(world_to_camera_view(scene, cam, Vector(p))) for p in world])
    np.testing.assert_allclose(uv[:, 0], ref[:, 0] * w - 0.5, atol=0.01)
    np.testing.assert_allclose(uv[:, 1], (1 - ref[:, 1]) * h - 0.5, atol=0.01)
    np.testing.assert_allclose(depth, ref[:, 2], atol=1e-4)


def test_pinhole_round_trips_through_a_blender_camera(empty_scene):
    scene, cam = camera_scene(empty_scene)
    from cyclic_motion.core.camera import look_at

    want = look_at((4, -6, 1.6), (0.5, 0.2, 0.9), 700.0, (640, 480), principal=(300.0, 250.0))
    pinhole_to_blender(want, scene, cam)
    empty_scene.view_layer.update()
    got = pinhole_from_blender(scene)
    np.testing.assert_allclose(got.K, want.K, atol=1e-3)
    np.testing.assert_allclose(got.R, want.R, atol=1e-6)
    np.testing.assert_allclose(got.t, want.t, atol=1e-5)
    assert got.resolution == (640, 480)


def test_camera_less_scene_is_a_clear_error(empty_scene):
    with pytest.raises(CyclicMotionError, match="has no camera"):
        pinhole_from_blender(empty_scene.scene)
    scene, cam = camera_scene(empty_scene)
    cam.data.type = "ORTHO"
    with pytest.raises(CyclicMotionError, match="perspective"):
        pinhole_from_blender(scene)
