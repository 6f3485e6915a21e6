"""Import a motion file onto a new or an existing armature (the logic of the Import Mocap operator)."""

import os

import bpy
import numpy as np

from ..core.bone_maps import correspondence
from ..core.errors import CyclicMotionError, RetargetError
from ..core.foot_lock import legs_of
from ..core.mocap_io import read_sequence
from ..core.resample import resample
from ..core.pose_channels import basis_to_channels
from ..core.retarget import (
    BVH_TO_BLENDER,
    missing_mask,
    nan_as_rest,
    retarget,
    root_scales,
    skeleton_from_rig,
    source_world_pose,
)
from .actions import bone_path, new_action, write_curves
from .rig import build_armature, rig_rest

MAX_BONE_NAME = 63


def scene_fps(scene):
    """float: the scene's frame rate."""
    return scene.render.fps / scene.render.fps_base


def import_mocap(context, filepath, target="NEW", source_map=None, target_map=None, frame_start=1,
                 fps_mode="KEEP", trim=True, scale=None, align_rest=True, scale_root=True, update_scene=True,
                 rotation_mode="NATIVE", transform=None):
    """Read a BVH/NPZ file and key it onto an armature.

    Parameters
    ----------
    context : bpy.types.Context
    filepath : str
    target : {"NEW", "ACTIVE"}
        A new armature built from the file's skeleton, or the active armature
        (retargeted by bone names, with rest-pose compensation).
    source_map, target_map : BoneMap, optional
        Bone maps of the file and the target; detected when None.
    frame_start : int
        Scene frame of the file's first (kept) frame.
    fps_mode : {"KEEP", "SCENE", "RESAMPLE"}
        One key per file frame; the same and set the scene's fps to the file's;
        or resample the motion to the scene's fps.
    trim : bool
        Drop calibration frames (T-pose, all-zero) at the ends.
    scale : float, optional
        Metres per file unit, detected when None.
    align_rest, scale_root : bool
        Retargeting options, see :func:`cyclic_motion.core.retarget.retarget`.
    update_scene : bool
        Extend the scene's frame range to cover the motion.
    rotation_mode : str
        Rotation mode of a new armature's bones: ``"NATIVE"`` (the file's Euler
        order per joint) or a Blender mode. An existing armature keeps its modes.

    Returns
    -------
    obj : bpy.types.Object
    action : bpy.types.Action
    summary : str

    Raises
    ------
    CyclicMotionError
        Nothing is created or changed in that case.
    """
    scene = context.scene
    seq = read_sequence(filepath, scale=scale, trim=trim)
    if fps_mode == "RESAMPLE":
        seq = resample(seq, scene_fps(scene))
    if transform is not None:
        seq = transform(seq)
    obj = None
    if target == "ACTIVE":
        obj = context.view_layer.objects.active
        if obj is None or obj.type != "ARMATURE":
            raise RetargetError("target 'active armature': the active object is not an armature")
    stem = os.path.splitext(os.path.basename(filepath))[0]
    obj, action, n_keyed, n_bones = key_sequence(
        context, seq, obj, stem, source_map=source_map, target_map=target_map, frame_start=frame_start,
        align_rest=align_rest, scale_root=scale_root, rotation_mode=rotation_mode)
    if fps_mode == "SCENE":
        fps = seq.fps
        scene.render.fps = max(1, int(round(fps)))
        scene.render.fps_base = scene.render.fps / fps
    if update_scene:
        scene.frame_end = max(scene.frame_end, frame_start + seq.n_frames - 1)
    obj["cyclic_motion_source"] = {"file": os.path.basename(filepath), "fps": float(seq.fps),
                                   "unit_scale": float(seq.skeleton.unit_scale), "frames": int(seq.n_frames)}
    summary = (f"Imported {os.path.basename(filepath)}: {seq.n_frames} frames at {seq.fps:g} fps, "
               f"{n_keyed} of {n_bones} bones keyed, action '{action.name}' on '{obj.name}'")
    if seq.notes:
        summary += " (" + "; ".join(seq.notes) + ")"
    return obj, action, summary


def key_sequence(context, seq, obj, name, source_map=None, target_map=None, frame_start=1, align_rest=True,
                 scale_root=True, rotation_mode="NATIVE", keyframe_type=None, in_place=False):
    """Key a motion sequence onto an armature as a new action.

    Parameters
    ----------
    context : bpy.types.Context
    seq : MotionSequence
    obj : bpy.types.Object or None
        Target armature (retargeted by bone names), or None for a new armature
        built from ``seq.skeleton``.
    name : str
        Name of the new action (and of a new armature).
    source_map, target_map, frame_start, align_rest, scale_root, rotation_mode
        As :func:`import_mocap`.
    keyframe_type : ndarray of str, shape (T, m), optional
        Keyframe type per frame and channel (e.g. ``'GENERATED'`` for filled
        values); a bone's keys at a frame take the first non-'KEYFRAME' type of
        its channels.
    in_place : bool
        Key no root translation.

    Returns
    -------
    obj : bpy.types.Object
    action : bpy.types.Action
    n_keyed : int
        Bones that got keys.
    n_bones : int

    Raises
    ------
    CyclicMotionError
        Nothing is created or changed in that case.
    """
    created = []
    if obj is not None:
        rig = rig_rest(obj)
        if seq.skeleton is None:
            # A sequence without skeleton (an NPZ) is taken to be in this rig's own terms.
            seq.skeleton = skeleton_from_rig(rig, [obj.pose.bones[n].rotation_mode for n in rig.names])
        names = correspondence(seq.skeleton.names, rig.names, source_map, target_map)
    else:
        if seq.skeleton is None:
            raise RetargetError(f"{seq.source or name}: has no skeleton; import it onto an existing armature (target 'active armature')")
        long = [n for n in seq.skeleton.names if len(n.encode()) > MAX_BONE_NAME]
        if long:
            raise RetargetError(f"{seq.source or name}: joint name {long[0][:20]!r}... longer than Blender's {MAX_BONE_NAME} bytes")
    target_is_new = obj is None
    try:
        if obj is None:
            obj = build_armature(context, seq.skeleton, name, rotation_mode=rotation_mode)
            created.append(obj.data)
            created.append(obj)
            rig = rig_rest(obj)
            names = {n: n for n in seq.skeleton.names}
            # Built from this skeleton: its rest directions are the source's up to
            # float32 rounding, which an alignment would only turn into noise.
            align_rest = False
        channels = pose_channels(seq, obj, rig, names, align_rest=align_rest,
                                 scale_root=scale_root and not target_is_new, in_place=in_place,
                                 keyframe_type=keyframe_type)
        action, bag = new_action(obj, name)
        created.append(action)
        frames = frame_start + np.arange(seq.n_frames, dtype=np.float64)
        for bone, prop, values, types in channels:
            write_curves(bag, bone_path(bone, prop), frames, values, group=bone, keyframe_type=types)
        # The keys' own rate: with one key per file frame it is the file's, not the scene's.
        action["cyclic_motion_fps"] = float(seq.fps)
    except BaseException:
        for idb in reversed(created):
            collection = bpy.data.actions if isinstance(idb, bpy.types.Action) else (
                bpy.data.objects if isinstance(idb, bpy.types.Object) else bpy.data.armatures)
            collection.remove(idb)
        raise
    return obj, action, len(names), len(rig.names)


def pose_channels(seq, obj, rig, names, align_rest=True, scale_root=True, in_place=False, keyframe_type=None):
    """The F-curve values that make ``obj`` perform ``seq``.

    Parameters
    ----------
    seq : MotionSequence
        With a skeleton.
    obj : bpy.types.Object
        The armature (for its bones' rotation modes).
    rig : RigRest
        ``obj``'s rest pose.
    names : dict of str to str
        Target bone -> source joint.
    align_rest, scale_root, in_place, keyframe_type
        As :func:`key_sequence`.

    Returns
    -------
    list of (str, str, ndarray, ndarray or None)
        (bone, property, values (T, k) with NaN where missing, keyframe types (T,) or None).
    """
    skel = seq.skeleton
    G, P, rest = source_world_pose(skel, nan_as_rest(seq))
    tails = skel.rest_tails() @ BVH_TO_BLENDER.T
    mapping = {rig.names.index(t): skel.index(s) for t, s in names.items()}
    root_scale = 1.0
    if scale_root:
        try:
            legs = legs_of(skel)
        except CyclicMotionError:
            legs = None  # no legs to measure: the root scales by the hips' height alone
        root_scale = root_scales(rig, mapping, rest, skel.parents, tails, legs)
    basis, _ = retarget(rig, mapping, G, P[:, 0], rest, skel.parents, tails, align_rest=align_rest,
                        root_scale=root_scale)
    missing = missing_mask(skel, seq, rig, mapping)
    bone_types = None
    if keyframe_type is not None:
        bone_types = _bone_keyframe_types(seq, skel, rig, mapping, np.asarray(keyframe_type))
    root_bone = next((b for b, j in mapping.items() if j == 0), None)
    out = []
    for b in sorted(mapping):
        bone = rig.names[b]
        prop, values = basis_to_channels(basis[:, b, :3, :3], obj.pose.bones[bone].rotation_mode)
        values[missing[:, b]] = np.nan
        kt = None if bone_types is None else bone_types[:, b]
        out.append((bone, prop, values, kt))
        if b == root_bone and seq.root_position is not None and not in_place:
            loc = basis[:, b, :3, 3].copy()
            loc[missing[:, b]] = np.nan
            out.append((bone, "location", loc, kt))
    return out


def _bone_keyframe_types(seq, skel, rig, mapping, channel_types):
    """(T, B) keyframe type per target bone from per-channel types."""
    from ..core.sequence import split_channel

    T = seq.n_frames
    out = np.full((T, len(rig.names)), "KEYFRAME", dtype=object)
    by_joint = {}
    for i, c in enumerate(seq.channels):
        by_joint.setdefault(skel.index(split_channel(c)[0]), []).append(i)
    for b, j in mapping.items():
        cols = by_joint.get(j, [])
        for i in cols:
            special = channel_types[:, i] != "KEYFRAME"
            out[special, b] = channel_types[special, i]
    return out
