"""Actions through the slotted-action API (layers, strips, channelbags) of Blender 4.4+.

The same calls work on 4.5, 5.0 and 5.2; ``Action.fcurves`` is gone in 5.x, so
nothing here uses it. Keys are written in bulk with ``keyframe_points.add`` and
``foreach_set``.
"""

import re

import bpy
import numpy as np

_INTERP = {
    name: item.value for name, item in bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items.items()
}
_KEYTYPE = {name: item.value for name, item in bpy.types.Keyframe.bl_rna.properties["type"].enum_items.items()}
_PATH = re.compile(r'^pose\.bones\["((?:[^"\\]|\\.)*)"\]\.(\w+)$')


def new_action(obj, name):
    """A new action with one slot, layer and keyframe strip, assigned to ``obj``.

    The object's previous action, if any, gets a fake user so it is kept when the
    file is saved: a new action never replaces a user's action silently.

    Returns
    -------
    action : bpy.types.Action
    channelbag : bpy.types.ActionChannelbag
    """
    action = bpy.data.actions.new(name)
    slot = action.slots.new(id_type="OBJECT", name=obj.name)
    layer = action.layers.new("Layer")
    strip = layer.strips.new(type="KEYFRAME")
    channelbag = strip.channelbag(slot, ensure=True)
    ad = obj.animation_data or obj.animation_data_create()
    if ad.action is not None and ad.action != action:
        ad.action.use_fake_user = True
    ad.action = action
    ad.action_slot = slot
    return action, channelbag


def channelbag_of(obj, action=None):
    """The channelbag of ``obj``'s assigned action and slot, or None.

    With ``action``, that action's channelbag for the slot ``obj`` would use: its
    assigned slot if the action has it, else the action's first object slot.
    """
    ad = obj.animation_data
    if action is None:
        if ad is None or ad.action is None or ad.action_slot is None:
            return None
        action, slot = ad.action, ad.action_slot
    else:
        slot = ad.action_slot if ad is not None and ad.action == action else None
        if slot is None:
            slot = next((s for s in action.slots if s.target_id_type == "OBJECT"), None)
        if slot is None:
            return None
    for layer in action.layers:
        for strip in layer.strips:
            cb = strip.channelbag(slot)
            if cb is not None:
                return cb
    return None


def write_curves(channelbag, data_path, frames, values, group=None, interpolation="LINEAR", keyframe_type=None):
    """Write one F-curve per column of ``values``; NaN entries get no key.

    Parameters
    ----------
    channelbag : bpy.types.ActionChannelbag
    data_path : str
    frames : ndarray, shape (T,)
        Frame numbers.
    values : ndarray, shape (T, k)
        Column i goes to array index i.
    group : str, optional
        Channel group name (the bone, for pose channels).
    interpolation : str
    keyframe_type : ndarray of str, shape (T,), optional
        Keyframe type per frame (e.g. ``'KEYFRAME'``, ``'GENERATED'``).

    Returns
    -------
    list of bpy.types.FCurve
    """
    grp = None
    if group is not None:
        grp = channelbag.groups.get(group) if hasattr(channelbag.groups, "get") else None
        if grp is None:
            grp = next((g for g in channelbag.groups if g.name == group), None) or channelbag.groups.new(group)
    curves = []
    frames = np.asarray(frames, dtype=np.float64)
    for i in range(values.shape[1]):
        ok = ~np.isnan(values[:, i])
        fc = channelbag.fcurves.new(data_path, index=i)
        if grp is not None:
            fc.group = grp
        n = int(ok.sum())
        if n:
            fc.keyframe_points.add(n)
            co = np.empty(2 * n, dtype=np.float32)
            co[0::2] = frames[ok]
            co[1::2] = values[ok, i]
            fc.keyframe_points.foreach_set("co", co)
            fc.keyframe_points.foreach_set("interpolation", np.full(n, _INTERP[interpolation], dtype=np.int32))
            if keyframe_type is not None:
                kt = np.array([_KEYTYPE[k] for k in np.asarray(keyframe_type)[ok]], dtype=np.int32)
                fc.keyframe_points.foreach_set("type", kt)
            fc.update()
        curves.append(fc)
    return curves


def read_curve(fc):
    """Keys of an F-curve.

    Returns
    -------
    frames : ndarray, shape (n,)
    values : ndarray, shape (n,)
    """
    n = len(fc.keyframe_points)
    co = np.empty(2 * n, dtype=np.float32)
    fc.keyframe_points.foreach_get("co", co)
    return co[0::2].astype(np.float64), co[1::2].astype(np.float64)


def pose_curves(channelbag):
    """Pose-bone F-curves of a channelbag by bone.

    Returns
    -------
    dict of str to dict of (str, int) to FCurve
        bone name -> {(property, array index): fcurve}.
    """
    out = {}
    if channelbag is None:
        return out
    for fc in channelbag.fcurves:
        m = _PATH.match(fc.data_path)
        if not m:
            continue
        bone = m.group(1).replace('\\"', '"').replace("\\\\", "\\")
        out.setdefault(bone, {})[(m.group(2), fc.array_index)] = fc
    return out


def bone_path(bone, prop):
    """The data path of a pose bone property."""
    return f'pose.bones["{bpy.utils.escape_identifier(bone)}"].{prop}'
