"""Eigen-walks on an armature: the live preview while sliders move, and the cyclic bake."""

import bpy
import numpy as np

from ..core.bone_maps import correspondence
from ..core.eigenwalk import walk_cycle
from ..core.retarget import skeleton_from_rig
from .action_io import keys_fps
from .actions import bone_path, channelbag_of
from .foot_locking import lock_action, wants_lock
from .mocap_import import key_sequence, pose_channels, scene_fps
from .model_store import active_model_name, has_model, load_model, raw_model
from .rig import rig_rest

PREVIEW = "cyclic_motion_preview"  # object prop: name of the preview action
PREVIOUS = "cyclic_motion_preview_previous"  # object prop: the action to restore after the preview
_cache = {}


def cached_model(obj):
    """The object's active model, parsed once per change of the stored dict or of the choice."""
    raw = raw_model(obj)
    key = (obj.name, active_model_name(obj), tuple(raw["sigma"]), tuple(raw["mean"][:8]), int(raw["n_components"]))
    if _cache.get("key") != key:
        _cache["key"], _cache["model"] = key, load_model(obj)
    return _cache["model"]


def cycle_frames(obj, scene, model):
    """int: frames per cycle from the sliders (0 = the model's mean cycle at scene fps)."""
    n = obj.cyclic_motion_walk.cycle_frames
    return n if n > 0 else max(2, int(round(model.period_seconds_ * scene_fps(scene))))


def walk_sequence(obj, scene):
    """The cycle the sliders describe (model on ``obj``)."""
    model = cached_model(obj)
    w = obj.cyclic_motion_walk
    seq = walk_cycle(model, list(w.coeffs), cycle_frames(obj, scene, model), root_motion=w.root_motion)
    if seq.skeleton is None:
        rig = rig_rest(obj)
        seq.skeleton = skeleton_from_rig(rig, [obj.pose.bones[n].rotation_mode for n in rig.names])
    return seq


def add_cycles(action_bag, root_motion):
    """Cycles modifiers on every curve; the root's location repeats with offset when it walks."""
    for fc in action_bag.fcurves:
        mod = fc.modifiers.new("CYCLES")
        if root_motion and fc.data_path.endswith(".location"):
            mod.mode_before = mod.mode_after = "REPEAT_OFFSET"


def bake(context, obj):
    """Write the eigen-walk as a new cyclic action on ``obj``.

    One cycle of keys at scene frames ``frame_start .. frame_start + N`` (the last
    key equals the first) with a Cycles F-modifier on every curve; the scene's
    end frame is extended to show ``n_cycles`` cycles.

    Returns
    -------
    bpy.types.Action
    """
    stop_preview(obj)
    seq = walk_sequence(obj, context.scene)
    w = obj.cyclic_motion_walk
    start = context.scene.frame_start
    locked = w.root_motion and wants_lock(w.foot_lock, obj, seq.skeleton)  # may refuse: before any key
    # The root's travel scales by the rig's leg length, its height by its leg height, against the model's skeleton.
    _, action, _, _ = key_sequence(context, seq, obj, f"{obj.name} EigenWalk", frame_start=start,
                                   in_place=False, scale_root=True)
    if locked:
        action, _ = lock_action(context, obj, keys_fps(action, context.scene), cyclic=True)
    add_cycles(channelbag_of(obj), w.root_motion)
    n = seq.n_frames - 1
    context.scene.frame_end = max(context.scene.frame_end, start + w.n_cycles * n)
    action["cyclic_motion_eigenwalk"] = {"coeffs_sigma": list(w.coeffs), "cycle_frames": n,
                                         "root_motion": bool(w.root_motion), "feet_locked": bool(locked)}
    return action


def stop_preview(obj):
    """Remove the preview action and give the armature its own action back."""
    name = obj.get(PREVIEW)
    if name is None:
        return
    preview = bpy.data.actions.get(name)
    previous = bpy.data.actions.get(obj.get(PREVIOUS, "")) if obj.get(PREVIOUS) else None
    ad = obj.animation_data
    if ad is not None:
        ad.action = previous
        if previous is not None:
            slot = next((s for s in previous.slots if s.target_id_type == "OBJECT"), None)
            if slot is not None:
                ad.action_slot = slot
    if preview is not None:
        bpy.data.actions.remove(preview)
    del obj[PREVIEW]
    if PREVIOUS in obj.keys():
        del obj[PREVIOUS]


def _rewrite_keys(obj, seq, start):
    """Overwrite the preview action's key values in bulk; False if its curves do not fit ``seq``."""
    rig = rig_rest(obj)
    names = correspondence(seq.skeleton.names, rig.names)
    curves = {(fc.data_path, fc.array_index): fc for fc in channelbag_of(obj).fcurves}
    frames = start + np.arange(seq.n_frames, dtype=np.float64)
    updates = []
    for bone, prop, values, _ in pose_channels(seq, obj, rig, names, scale_root=False):
        for i in range(values.shape[1]):
            fc = curves.get((bone_path(bone, prop), i))
            if fc is None or len(fc.keyframe_points) != seq.n_frames:
                return False
            updates.append((fc, values[:, i]))
    co = np.empty(2 * seq.n_frames, dtype=np.float32)
    co[0::2] = frames
    for fc, v in updates:
        co[1::2] = v
        fc.keyframe_points.foreach_set("co", co)
        fc.update()
    return True


def update_preview(obj, context):
    """Slider callback: (re)write the preview action in place, in bulk."""
    if not has_model(obj):
        return
    w = obj.cyclic_motion_walk
    if not w.live_preview:
        stop_preview(obj)
        return
    seq = walk_sequence(obj, context.scene)
    preview = bpy.data.actions.get(obj.get(PREVIEW, "")) if obj.get(PREVIEW) else None
    start = context.scene.frame_start
    if preview is not None and obj.animation_data and obj.animation_data.action == preview:
        if _rewrite_keys(obj, seq, start):
            return
        stop_preview(obj)  # the cycle length changed: rebuild
    ad = obj.animation_data
    previous = ad.action if ad is not None else None
    _, action, _, _ = key_sequence(context, seq, obj, f"{obj.name} EigenWalk Preview", frame_start=start,
                                   scale_root=False)
    add_cycles(channelbag_of(obj), w.root_motion)
    obj[PREVIEW] = action.name
    if previous is not None:
        obj[PREVIOUS] = previous.name
