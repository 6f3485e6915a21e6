"""Blender tier: the add-on registered once in this bpy process; each test starts from an empty scene."""

import bpy
import numpy as np
import pytest

from cyclic_motion.core.retarget import BVH_TO_BLENDER

import cyclic_motion


@pytest.fixture(scope="session", autouse=True)
def addon():
    registered = hasattr(bpy.types, "CYCLIC_MOTION_OT_import_mocap")
    if not registered:
        cyclic_motion.register()
    yield
    if not registered:
        cyclic_motion.unregister()


@pytest.fixture
def empty_scene():
    """An empty factory scene; returns bpy.context."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context


def _data_counts():
    return {k: len(getattr(bpy.data, k)) for k in ("objects", "armatures", "actions", "meshes", "images", "cameras")}


@pytest.fixture
def data_counts():
    """A function returning the numbers of the data-blocks an operator could leave behind."""
    return _data_counts


def _build_mixamo(context, skel, rolls, arm_down=0.0):
    """A Mixamo-named armature on the CMU skeleton's joints, with its own rolls (and A-pose arms)."""
    from cyclic_motion.core.bone_maps import presets
    from cyclic_motion.core.rotations import axis_rotation

    names = presets()["mixamo"].bones  # canonical -> mixamorig:...
    heads = skel.rest_positions() @ BVH_TO_BLENDER.T
    chain = {"mixamorig:Hips": None}
    arm = bpy.data.armatures.new("MixamoRig")
    obj = bpy.data.objects.new("MixamoRig", arm)
    context.collection.objects.link(obj)
    context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    canon_parent = {}
    for j, n in enumerate(skel.names):
        if n in names:
            p = skel.parents[j]
            while p >= 0 and skel.names[p] not in names:
                p = skel.parents[p]
            canon_parent[n] = skel.names[p] if p >= 0 else None
    child_of = {}
    for n, p in canon_parent.items():
        if p is not None:
            child_of.setdefault(p, []).append(n)
    pos = {n: heads[skel.index(n)].copy() for n in canon_parent}
    if arm_down:
        for side, sgn in (("Left", 1), ("Right", -1)):
            pivot = pos[side + "Arm"]
            R = axis_rotation("Y", sgn * arm_down)
            for n in (side + "ForeArm", side + "Hand"):
                pos[n] = pivot + R @ (pos[n] - pivot)
    ebs = {}
    for k, (n, p) in enumerate(canon_parent.items()):
        eb = arm.edit_bones.new(names[n])
        eb.head = pos[n]
        kids = child_of.get(n, [])
        main = {"Hips": "LowerBack", "Spine1": "Neck"}.get(n, kids[0] if kids else None)
        eb.tail = pos[main] if main else pos[n] + (pos[n] - pos[p]) * 0.5
        if (eb.tail - eb.head).length < 1e-3:  # Blender deletes zero-length bones
            eb.tail = eb.head + type(eb.head)((0.0, 0.0, 0.05))
        eb.roll = rolls[k]
        if p is not None:
            eb.parent = ebs[p]
        ebs[n] = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
    return obj, canon_parent, names


@pytest.fixture
def mixamo_rig():
    """Build a Mixamo-named armature on a CMU skeleton: ``mixamo_rig(context, skeleton, rolls, arm_down=0)``
    returns (object, canonical parent of each mapped joint, canonical -> Mixamo names)."""
    return _build_mixamo


def _direction_errors(rig, canon_parent, names, skel, sequence, rows, scene_frames):
    """Worst angle (degrees) between the rig's mapped bones and the source's, and how many
    bone-frames were compared.

    Each mapped bone with one mapped child is compared with the source joint's own segment
    (towards the next joint on the way to that child: CMU has Neck -> Neck1 -> Head where
    Mixamo has Neck -> Head); coincident source joints have no direction and are skipped.
    """
    from cyclic_motion.core.retarget import toward
    from cyclic_motion.core.skeleton import forward_kinematics, local_rotations

    _, P = forward_kinematics(skel, local_rotations(skel, sequence), sequence.root_position)
    P = P @ BVH_TO_BLENDER.T
    rest = skel.rest_positions()
    worst, checked = 0.0, 0
    for row, frame in zip(rows, scene_frames):
        bpy.context.scene.frame_set(int(frame))
        for canon in canon_parent:
            kids = [c for c, p in canon_parent.items() if p == canon]
            if len(kids) != 1:
                continue
            j = skel.index(canon)
            s = P[row, toward(skel.parents, rest, j, skel.index(kids[0]))] - P[row, j]
            if np.linalg.norm(s) < 0.01:
                continue
            t = np.array(rig.pose.bones[names[kids[0]]].head) - np.array(rig.pose.bones[names[canon]].head)
            worst = max(worst, np.degrees(np.arctan2(np.linalg.norm(np.cross(s, t)), s @ t)))
            checked += 1
    return worst, checked


@pytest.fixture
def direction_errors():
    """``direction_errors(rig, canon_parent, names, skeleton, sequence, rows, scene_frames)`` -> (worst deg, n)."""
    return _direction_errors


def _one_bone_armature(name):
    """An active armature with a single bone named "Bone" (matches no preset, no model)."""
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    arm.edit_bones.new("Bone").tail = (0, 0, 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


@pytest.fixture
def one_bone_armature():
    """``one_bone_armature(name)`` -> a new active armature with one bone."""
    return _one_bone_armature
