"""Foot locking of a keyed action (Bake, Retarget): the action read back, the IK, keyed anew."""

import bpy
import numpy as np

from ..core.errors import CyclicMotionError
from ..core.foot_lock import legs_differ, lock_feet, lockable
from ..core.retarget import skeleton_from_rig
from .action_io import action_to_sequence
from .mocap_import import key_sequence
from .rig import rig_rest


def rig_skeleton(obj):
    """The skeleton of an armature's rest pose (file axes)."""
    rig = rig_rest(obj)
    return skeleton_from_rig(rig, [obj.pose.bones[n].rotation_mode for n in rig.names])


def wants_lock(mode, obj, skeleton):
    """bool: foot locking for ``mode`` ('AUTO', 'ON', 'OFF') on ``obj``, whose motion came from ``skeleton``.

    'AUTO' locks when the armature's legs differ in length from ``skeleton``'s
    (or ``skeleton``'s are unknown), and only on an armature whose legs and feet
    it can name (a rig without toes is left as it is); 'ON' always. Call it
    before keying anything: it raises for 'ON' on a rig it cannot lock.

    Raises
    ------
    CyclicMotionError
        'ON' on an armature without the leg and foot bones.
    """
    if mode == "OFF":
        return False
    rig = rig_skeleton(obj)
    if mode == "AUTO":
        return lockable(rig) and (skeleton is None or legs_differ(rig, skeleton))
    if not lockable(rig):
        raise CyclicMotionError(f"{obj.name!r}: foot locking needs both legs' thigh, shin, foot and toe bones")
    return True


def lock_action(context, obj, fps, cyclic):
    """Replace ``obj``'s freshly keyed action by one whose stance feet are pinned.

    The action is read back in the armature's own terms, its feet locked
    (:func:`~cyclic_motion.core.foot_lock.lock_feet`), and keyed as a new action
    of the same name whose changed keys are typed 'GENERATED' (as Fill Gaps
    marks its keys); the unlocked intermediate is removed, the armature's
    earlier action stays as it was (kept with a fake user).

    Returns
    -------
    action : bpy.types.Action
    n_changed : int
        Frames with a changed key.
    """
    keyed = obj.animation_data.action
    seq, frames = action_to_sequence(obj, fps)
    result = lock_feet(seq, cyclic=cyclic)
    types = np.where(result.changed, "GENERATED", "KEYFRAME")
    name = keyed.name
    _, action, _, _ = key_sequence(context, result.sequence, obj, name, frame_start=int(frames[0]),
                                   keyframe_type=types, scale_root=False, align_rest=False)
    action["cyclic_motion_fps"] = keyed.get("cyclic_motion_fps", fps)
    for key in keyed.keys():
        if key not in action.keys():
            action[key] = keyed[key]
    bpy.data.actions.remove(keyed)  # key_sequence gave it a fake user as the "previous" action
    action.name = name
    return action, int(result.changed.any(axis=1).sum())
