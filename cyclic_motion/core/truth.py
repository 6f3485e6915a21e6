"""Ground truth of synthetic footage: ``truth.npz``.

Keys (docs/OVERVIEW.md, "Command line", ``render``), F = number of footage frames;
row k belongs to image k of the footage (0-based):

* ``angles`` (F, m) radians, ``channels`` (m,): the joint angles that drove the
  armature (the mocap resampled to ``fps``), as a MotionSequence holds them.
* ``root_position`` (F, 3) metres and ``root_rotation`` (F, 3) radians, in the
  mocap file's axes (BVH: Y up), ``root_rotation`` in ``rotation_order``.
* ``joints`` (F, 15, 3) metres, ``joint_names`` (15,): the evaluation joints in
  the world of the scene and the camera (Blender's, Z up).
* ``K`` (3, 3), ``R`` (3, 3), ``t`` (3,), ``resolution`` (width, height): the
  camera, OpenCV convention (:mod:`cyclic_motion.core.camera`).
* ``fps``, ``source`` (the mocap file name).

Extra keys: ``rotation_order``; ``world_from_file`` (3, 3), the axes map with
``world = world_from_file @ file`` for root positions; ``frame_start``, the
Blender scene frame of image 0; ``source_times`` (F,), seconds since the
mocap's first kept frame; ``levelling`` (4, 4), the rigid world transform
that levelled the mocap's floor (:mod:`~cyclic_motion.core.walk_level`: the
motion keys are those of the levelled walk, and the scene's armature object
carries the transform); and the rendered
subject's nominal skeleton as ``skeleton_*`` arrays (:meth:`Skeleton.to_arrays`).

``floor``: the world Z of the floor the walker stands on (metres). The person
rendered (docs/FOOTAGE.md, "Bodies and subjects"): ``body``, the body's name;
``subject_scale`` S; ``subject_proportions`` (J,), the per-joint length factors
on top of S; ``subject_root_scale``, the factor on the root's translation;
``subject_skeleton_*``, the skeleton of the person rendered. ``joints`` and the
root translation are that person's; ``skeleton_*`` stays the nominal skeleton
(the one a tracker is given, as a user's armature would be).
"""

import dataclasses
import os

import numpy as np

from .atomic import atomic_write
from .errors import CyclicMotionError
from .npz_io import load_npz_arrays, sequence_arrays
from .sequence import MotionSequence
from .skeleton import Skeleton

#: The keys docs/OVERVIEW.md lists; every truth.npz has them.
TRUTH_KEYS = ("angles", "channels", "root_position", "root_rotation", "joints", "joint_names",
              "K", "R", "t", "resolution", "fps", "source")


def truth_arrays(sequence, joints, joint_names, camera, world_from_file, frame_start, source_times, levelling=None,
                 floor=None, subject=None):
    """The arrays of a truth.npz.

    Parameters
    ----------
    sequence : MotionSequence
        The F footage frames' motion, with its skeleton.
    joints : ndarray, shape (F, 15, 3)
        World positions of the evaluation joints.
    joint_names : sequence of str, length 15
    camera : PinholeCamera
    world_from_file : ndarray, shape (3, 3)
    frame_start : int
    source_times : ndarray, shape (F,)
    levelling : ndarray, shape (4, 4), optional
        Identity when omitted.
    floor : float, optional
        World Z of the floor.
    subject : dict, optional
        ``nominal_skeleton`` (Skeleton, or None when the subject is the
        sequence's own), ``scale``, ``proportions`` (J,) or None,
        ``root_scale``, ``body`` (str). The sequence is the subject's; the
        truth's ``skeleton_*`` are then the nominal skeleton's.

    Returns
    -------
    dict of str to ndarray
    """
    subject = subject or {}
    rendered = sequence.skeleton
    nominal = subject.get("nominal_skeleton") or rendered
    # The motion keys are those of an NPZ sequence file: read_npz reads truth.npz as the footage's
    # motion, on the nominal skeleton (the person's own is beside it).
    out = sequence_arrays(dataclasses.replace(sequence, skeleton=nominal))
    out.update({
        "joints": np.asarray(joints, dtype=np.float64),
        "joint_names": np.array(joint_names, dtype=str),
        **camera.to_arrays(),
        "source": np.array(os.path.basename(sequence.source)),
        "world_from_file": np.asarray(world_from_file, dtype=np.float64),
        "frame_start": np.int64(frame_start),
        "source_times": np.asarray(source_times, dtype=np.float64),
        "levelling": np.eye(4) if levelling is None else np.asarray(levelling, dtype=np.float64),
        "body": np.array(subject.get("body", "cylinders")),
        "subject_scale": np.float64(subject.get("scale", 1.0)),
        "subject_proportions": (np.ones(rendered.n_joints) if subject.get("proportions") is None
                                else np.asarray(subject["proportions"], dtype=np.float64)),
        "subject_root_scale": np.float64(subject.get("root_scale", 1.0)),
        **rendered.to_arrays(prefix="subject_skeleton_"),
    })
    if floor is not None:
        out["floor"] = np.float64(floor)
    return out


def write_truth(path, arrays):
    """Write truth arrays as a compressed NPZ, atomically."""
    with atomic_write(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def read_truth(path):
    """Read and check a truth.npz.

    Parameters
    ----------
    path : str or os.PathLike
        The file, or the footage directory holding ``truth.npz``.

    Returns
    -------
    dict of str to ndarray

    Raises
    ------
    CyclicMotionError
        If the file is missing, unreadable or lacks a key.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, "truth.npz")
    arrays = load_npz_arrays(path, what="truth")
    missing = [k for k in TRUTH_KEYS if k not in arrays]
    if missing:
        raise CyclicMotionError(f"{path}: not a footage truth file, keys missing: {missing}")
    return arrays


def truth_sequence(arrays):
    """The footage's motion as a MotionSequence (with the rendered skeleton).

    Parameters
    ----------
    arrays : dict
        From :func:`read_truth`.

    Returns
    -------
    MotionSequence
    """
    return MotionSequence(
        angles=arrays["angles"], channels=tuple(str(c) for c in arrays["channels"].tolist()),
        fps=float(arrays["fps"]), root_position=arrays["root_position"], root_rotation=arrays["root_rotation"],
        rotation_order=str(arrays.get("rotation_order", "ZYX")), skeleton=Skeleton.from_arrays(arrays),
        source=str(arrays["source"]))
