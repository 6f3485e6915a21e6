"""Read an armature's action back into a core motion sequence (any action: ours,
Blender's BVH or FBX importer's, hand-keyed).

A frame without a key on a bone's rotation curves is missing for that bone
(DESIGN: an animator deletes bad keys and they become missing). Rotations are
expressed BVH style, relative to world-aligned rest frames (``A_b B_b A_b^-1``
in armature space, then converted to the file's Y-up axes), so a sequence read
from an armature imported from a BVH file equals the file's angles.
"""

import numpy as np

from ..core.errors import SequenceError
from ..core.pose_channels import channels_to_basis, rotation_property
from ..core.retarget import BVH_TO_BLENDER, skeleton_from_rig
from ..core.rotations import matrix_to_euler, nan_unwrap
from ..core.sequence import MotionSequence, channel_name
from .actions import channelbag_of, pose_curves, read_curve
from .rig import rig_rest

_DEFAULTS = {"rotation_quaternion": (1.0, 0.0, 0.0, 0.0), "rotation_axis_angle": (0.0, 0.0, 1.0, 0.0),
             "rotation_euler": (0.0, 0.0, 0.0), "location": (0.0, 0.0, 0.0)}


def _sample(curves, prop, frames, evaluate=False):
    """(T, k) values of ``prop``'s curves at ``frames``: the keys (NaN where a present
    curve has none), or with ``evaluate`` the curves' interpolated values."""
    default = _DEFAULTS[prop]
    out = np.tile(np.asarray(default, dtype=np.float64), (len(frames), 1))
    for i in range(len(default)):
        fc = curves.get((prop, i))
        if fc is None:
            continue
        if evaluate:
            out[:, i] = [fc.evaluate(f) for f in frames]
            continue
        x, y = read_curve(fc)
        col = np.full(len(frames), np.nan)
        pos = np.searchsorted(frames, np.round(x, 3))
        ok = (pos < len(frames)) & (np.abs(frames[np.minimum(pos, len(frames) - 1)] - np.round(x, 3)) < 1e-6)
        col[pos[ok]] = y[ok]
        out[:, i] = col
    return out


def basis_to_sequence(rig, skel, basis, root_location, fps, source):
    """A sequence from pose-basis rotations of the skeleton's bones.

    Parameters
    ----------
    rig : RigRest
    skel : Skeleton
        ``skeleton_from_rig(rig, ...)``: its joints are bones of ``rig``.
    basis : ndarray, shape (T, J, 3, 3)
        Pose-basis rotation of each joint's bone, NaN where missing.
    root_location : ndarray, shape (T, 3)
        The root bone's pose location.
    fps : float
    source : str

    Returns
    -------
    MotionSequence
    """
    C = BVH_TO_BLENDER
    index = {n: i for i, n in enumerate(rig.names)}
    channels, columns = [], []
    root_rotation = root_position = None
    for j, name in enumerate(skel.names):
        b = index[name]
        A = rig.matrices[b, :3, :3]
        # BVH-style local rotation (world-aligned rest frames): A B A^-1, back in file axes.
        e = nan_unwrap(matrix_to_euler(C.T @ (A @ basis[:, j] @ A.T) @ C, skel.orders[j]))
        if j == 0:
            root_rotation = e
            root_position = ((A @ root_location.T).T + rig.matrices[b, :3, 3]) @ C
            continue
        for k, axis in enumerate(skel.orders[j]):
            channels.append(channel_name(name, axis))
            columns.append(e[:, k])
    angles = np.column_stack(columns) if columns else np.zeros((basis.shape[0], 0))
    return MotionSequence(angles=angles, channels=tuple(channels), fps=fps, root_position=root_position,
                          root_rotation=root_rotation, rotation_order=skel.orders[0], skeleton=skel, source=source)


def current_pose(obj, fps=30.0):
    """The armature's pose as Blender shows it now (after ``frame_set``), as a one-frame sequence.

    Parameters
    ----------
    obj : bpy.types.Object
        Armature.
    fps : float

    Returns
    -------
    MotionSequence
        One frame, in armature space.
    """
    rig = rig_rest(obj)
    modes = [obj.pose.bones[n].rotation_mode for n in rig.names]
    skel = skeleton_from_rig(rig, modes)
    basis = np.array([[np.array(obj.pose.bones[n].matrix_basis)[:3, :3] for n in skel.names]])
    loc = np.array([tuple(obj.pose.bones[skel.names[0]].location)])
    return basis_to_sequence(rig, skel, basis, loc, fps, f"{obj.name} pose")


def keys_fps(action, scene):
    """Frames per second of an action's keys: the rate it was keyed at by this add-on
    (one key per file frame keeps the file's rate), else the scene's."""
    fps = action.get("cyclic_motion_fps") if action is not None else None
    return float(fps) if fps else scene.render.fps / scene.render.fps_base


def action_to_sequence(obj, fps, gaps="missing", action=None):
    """The motion of an armature's assigned action as a sequence.

    Parameters
    ----------
    obj : bpy.types.Object
        An armature with an action.
    fps : float
        Frames per second of the keys (the scene's).
    gaps : {"missing", "evaluate"}
        ``"missing"``: a frame without a key on a bone is missing (NaN) for it, the
        convention for mocap whose bad keys were deleted. ``"evaluate"``: every
        whole frame from the first key to the last, read from the F-curves as
        Blender interpolates them (for sparse, hand-keyed or simplified actions,
        e.g. from FBX files).
    action : bpy.types.Action, optional
        Read this action (through the armature's rest pose) instead of the
        assigned one.

    Returns
    -------
    sequence : MotionSequence
        Channels ``"<bone>:<axis>rotation"`` of every bone but the root, in the
        bone's Euler order (``"ZYX"`` for quaternion bones); root position and
        rotation; skeleton of the rest pose.
    frames : ndarray, shape (T,)
        The scene frame of each row (every frame that has a key on any bone).

    Raises
    ------
    SequenceError
        If the object has no action or the action keys no bone.
    """
    bag = channelbag_of(obj, action)
    if bag is None:
        raise SequenceError(f"armature {obj.name!r} has no action" if action is None
                            else f"action {action.name!r} has no channels for an object")
    action = action or obj.animation_data.action
    rig = rig_rest(obj)
    modes = [obj.pose.bones[n].rotation_mode for n in rig.names]
    skel = skeleton_from_rig(rig, modes)
    curves = pose_curves(bag)
    keyed = [read_curve(fc)[0] for name in skel.names for fc in curves.get(name, {}).values()]
    if not keyed:
        raise SequenceError(f"action {action.name!r} keys no bone of {obj.name!r}")
    frames = np.unique(np.round(np.concatenate(keyed), 3))
    if gaps == "evaluate":
        frames = np.arange(np.floor(frames[0]), np.ceil(frames[-1]) + 1)
    elif gaps != "missing":
        raise SequenceError(f"gaps must be 'missing' or 'evaluate', got {gaps!r}")
    evaluate = gaps == "evaluate"
    index = {n: i for i, n in enumerate(rig.names)}
    basis = np.empty((len(frames), len(skel.names), 3, 3))
    for j, name in enumerate(skel.names):
        mode = modes[index[name]]
        basis[:, j] = channels_to_basis(_sample(curves.get(name, {}), rotation_property(mode), frames, evaluate), mode)
    root_loc = _sample(curves.get(skel.names[0], {}), "location", frames, evaluate)
    seq = basis_to_sequence(rig, skel, basis, root_loc, fps, action.name)
    return seq, frames
