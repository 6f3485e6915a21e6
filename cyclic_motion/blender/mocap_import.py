"""Import a motion file onto a new or an existing armature (the logic of the Import Mocap operator)."""

import os

import bpy
import numpy as np

from ..core.bone_maps import correspondence
from ..core.errors import RetargetError
from ..core.mocap_io import read_sequence
from ..core.resample import resample
from ..core.pose_channels import basis_to_channels
from ..core.retarget import (
    BVH_TO_BLENDER,
    leg_height,
    missing_mask,
    nan_as_rest,
    retarget,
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
                 rotation_mode="NATIVE"):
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
    created = []
    if target == "ACTIVE":
        obj = context.view_layer.objects.active
        if obj is None or obj.type != "ARMATURE":
            raise RetargetError("target 'active armature': the active object is not an armature")
        rig = rig_rest(obj)
        if seq.skeleton is None:
            # An NPZ without skeleton is taken to be in this rig's own terms.
            seq.skeleton = skeleton_from_rig(rig, [obj.pose.bones[n].rotation_mode for n in rig.names])
        names = correspondence(seq.skeleton.names, rig.names, source_map, target_map)
    else:
        if seq.skeleton is None:
            raise RetargetError(f"{os.path.basename(filepath)}: has no skeleton; import it onto an existing armature (target 'active armature')")
        long = [n for n in seq.skeleton.names if len(n.encode()) > MAX_BONE_NAME]
        if long:
            raise RetargetError(f"{os.path.basename(filepath)}: joint name {long[0][:20]!r}... longer than Blender's {MAX_BONE_NAME} bytes")
        obj = None
    skel = seq.skeleton
    G, P, rest = source_world_pose(skel, nan_as_rest(seq))
    tails = skel.rest_tails() @ BVH_TO_BLENDER.T
    stem = os.path.splitext(os.path.basename(filepath))[0]
    try:
        if obj is None:
            obj = build_armature(context, skel, stem, rotation_mode=rotation_mode)
            created.append(obj.data)
            created.append(obj)
            rig = rig_rest(obj)
            names = {n: n for n in skel.names}
            # Built from this skeleton: its rest directions are the source's up to
            # float32 rounding, which an alignment would only turn into noise.
            align_rest = False
        mapping = {rig.names.index(t): skel.index(s) for t, s in names.items()}
        root_scale = 1.0
        if target == "ACTIVE" and scale_root:
            src_h = leg_height(rest, skel.parents, tails)
            tgt_h = leg_height(rig.matrices[:, :3, 3], rig.parents, rig.tails)
            if src_h > 1e-6 and tgt_h > 1e-6:
                root_scale = tgt_h / src_h
        root_pos = P[:, 0]
        basis, _ = retarget(rig, mapping, G, root_pos, rest, skel.parents, tails, align_rest=align_rest,
                            root_scale=root_scale)
        missing = missing_mask(skel, seq, rig, mapping)
        action, bag = new_action(obj, stem)
        created.append(action)
        frames = frame_start + np.arange(seq.n_frames, dtype=np.float64)
        root_bone = next((b for b, j in mapping.items() if j == 0), None)
        for b in sorted(mapping):
            name = rig.names[b]
            pb = obj.pose.bones[name]
            prop, values = basis_to_channels(basis[:, b, :3, :3], pb.rotation_mode)
            values[missing[:, b]] = np.nan
            write_curves(bag, bone_path(name, prop), frames, values, group=name)
            if b == root_bone and seq.root_position is not None:
                loc = basis[:, b, :3, 3].copy()
                loc[missing[:, b]] = np.nan
                write_curves(bag, bone_path(name, "location"), frames, loc, group=name)
    except BaseException:
        for idb in reversed(created):
            collection = bpy.data.actions if isinstance(idb, bpy.types.Action) else (
                bpy.data.objects if isinstance(idb, bpy.types.Object) else bpy.data.armatures)
            collection.remove(idb)
        raise
    if fps_mode == "SCENE":
        fps = seq.fps
        scene.render.fps = max(1, int(round(fps)))
        scene.render.fps_base = scene.render.fps / fps
    if update_scene:
        scene.frame_end = max(scene.frame_end, int(frames[-1]))
    obj["cyclic_motion_source"] = {"file": os.path.basename(filepath), "fps": float(seq.fps),
                                   "unit_scale": float(skel.unit_scale), "frames": int(seq.n_frames)}
    summary = (f"Imported {os.path.basename(filepath)}: {seq.n_frames} frames at {seq.fps:g} fps, "
               f"{len(mapping)} of {len(rig.names)} bones keyed, action '{action.name}' on '{obj.name}'")
    if seq.notes:
        summary += " (" + "; ".join(seq.notes) + ")"
    return obj, action, summary
