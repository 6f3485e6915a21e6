"""What synthetic footage will show, computed before Blender builds anything.

From a motion sequence and the footage options: the frames to render (the
mocap resampled to the footage fps, levelled by
:mod:`~cyclic_motion.core.walk_level`), the body model, the ground-truth
joints and body surface, and the camera framing. Everything here is numpy, so bad
options fail before a scene exists, and the truth does not depend on Blender.

The person rendered may be another size than the file's skeleton
(:mod:`~cyclic_motion.core.subject`): the plan's motion and joints are that
person's, and it keeps the nominal skeleton for the truth. A clothed body's
extent is only known once Blender has built it; :func:`reframe` then plans the
camera and the floor again from its vertices.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np

from .body import BodyModel
from .camera import frame_trajectory
from .errors import CyclicMotionError, SequenceError
from .joints import evaluation_joints
from .kinematics import Kinematics
from .resample import resample
from .retarget import BVH_TO_BLENDER, nan_as_rest
from .subject import root_scale, subject_sequence
from .walk_level import level_sequence, levelling, rigid_about


@dataclass(frozen=True, eq=False)
class FootagePlan:
    """The content of a piece of synthetic footage.

    Parameters
    ----------
    sequence : MotionSequence
        The F footage frames (resampled to the footage fps), with the skeleton
        of the person rendered (the subject's).
    start : int
        Index of the first footage frame in the resampled mocap.
    source_times : ndarray, shape (F,)
        Seconds since the mocap's first kept frame.
    body : BodyModel
    joint_names : tuple of str, length 15
    joints : ndarray, shape (F, 15, 3)
        World positions (Blender axes, Z up), metres.
    surface : ndarray, shape (F, L, S, 3)
        World positions of the body's surface samples.
    framing : Framing
    floor : float
        Height of the floor (the body's lowest point over the frames, a vertex of
        a limb's rims), metres.
    levelling_transform : ndarray, shape (4, 4)
        The rigid world transform that levelled the walk (a rotation about its
        mean root position, :mod:`~cyclic_motion.core.walk_level`); the scene
        puts it on the armature object.
    tilt_deg : float
        The capture floor's tilt it removed, degrees.
    levelling : str
        What levelling did, for the user.
    nominal_skeleton : Skeleton, optional
        The file's skeleton, which the truth gives a tracker (``sequence.skeleton``
        when None: the subject is the file's own size).
    scale : float
        Subject scale S.
    proportions : ndarray, shape (J,), optional
        Per-joint length factors on top of S (ones when None).
    root_scale : float
        The factor on the root's translation (S times the legs' length ratio).
    facing : ndarray, shape (3,), optional
        The walker's facing direction, as the framing used it.
    lowest : ndarray, shape (F,), optional
        World height of the body model's lowest point (a vertex of its rims) in
        each frame: the cylinder body's floor is their minimum, and their mean
        above it is the clearance the tracker's ground term expects
        (``TrackerOptions.ground_clearance``; ``benchmarks/ground_clearance.py``).
        :func:`reframe` keeps them: for a clothed body they stay the cylinders'
        while ``floor`` becomes the person's.
    """

    sequence: object
    start: int
    source_times: np.ndarray
    body: BodyModel
    joint_names: tuple
    joints: np.ndarray
    surface: np.ndarray
    framing: object
    floor: float
    levelling_transform: np.ndarray = None
    tilt_deg: float = 0.0
    levelling: str = ""
    nominal_skeleton: object = None
    scale: float = 1.0
    proportions: np.ndarray = None
    root_scale: float = 1.0
    facing: np.ndarray = None
    lowest: np.ndarray = None

    @property
    def n_frames(self):
        """int: F."""
        return self.sequence.n_frames

    @property
    def camera(self):
        """PinholeCamera: the planned camera."""
        return self.framing.camera


def footage_frames(sequence, fps, frames=None, start=0):
    """The resampled frames footage shows.

    Parameters
    ----------
    sequence : MotionSequence
    fps : float
    frames : int, optional
        Number of frames; all from ``start`` when omitted.
    start : int
        First frame, counted in the resampled sequence (0-based).

    Returns
    -------
    sub : MotionSequence
    source_times : ndarray, shape (F,)

    Raises
    ------
    SequenceError
        For a start or frame count outside the motion.
    """
    name = sequence.source or "mocap"
    if not (np.isfinite(fps) and fps > 0):
        raise SequenceError(f"fps must be positive, got {fps}")
    res = resample(sequence, fps)
    n = res.n_frames
    if start < 0 or start >= n:
        raise SequenceError(f"{name}: --start {start} is outside the motion's {n} frames at {fps:g} fps")
    if frames is None:
        frames = n - start
    if frames < 1:
        raise SequenceError(f"{name}: the number of frames must be at least 1, got {frames}")
    if start + frames > n:
        raise SequenceError(f"{name}: {frames} frames from frame {start} need {start + frames}, "
                            f"the motion has {n} at {fps:g} fps")
    return res.frames(start, start + frames), (start + np.arange(frames)) / fps


def plan_footage(sequence, fps=30.0, frames=None, start=0, resolution=(640, 480), azimuth=None, distance=None,
                 n_points=40, scale=1.0, proportions=None):
    """Plan footage of a motion: frames, truth and camera.

    Parameters
    ----------
    sequence : MotionSequence
        With its skeleton (a BVH file, or an NPZ that stores one).
    fps, frames, start
        See :func:`footage_frames`.
    resolution : tuple of int
        (width, height).
    azimuth, distance : float, optional
        Camera placement, see :func:`~cyclic_motion.core.camera.frame_trajectory`.
    n_points : int
        Surface samples per limb.
    scale : float
        Subject scale S (:func:`~cyclic_motion.core.subject.subject_sequence`).
    proportions : ndarray, shape (J,), optional
        Per-joint length factors (:func:`~cyclic_motion.core.subject.subject_proportions`).

    Returns
    -------
    FootagePlan

    Raises
    ------
    CyclicMotionError
        For a sequence without skeleton or root motion, bad options, a
        skeleton without the body's joints.
    """
    name = sequence.source or "mocap"
    if sequence.skeleton is None:
        raise SequenceError(f"{name}: has no skeleton, footage needs one (a BVH file)")
    w, h = resolution
    if w < 16 or h < 16:
        raise CyclicMotionError(f"resolution {w}x{h} is too small (at least 16x16)")
    sub, times = footage_frames(sequence, fps, frames, start)
    if sub.root_position is None:
        raise SequenceError(f"{name}: has no root translation")
    nominal = sub.skeleton
    proportions = np.ones(nominal.n_joints) if proportions is None else np.asarray(proportions, dtype=np.float64)
    sub = subject_sequence(sub, scale, proportions)
    r = root_scale(nominal, scale, proportions)
    # Missing values would render as a rest pose; the truth says so too.
    posed = nan_as_rest(sub)
    body = BodyModel(sub.skeleton, n_points=n_points)
    ev = evaluation_joints(sub.skeleton)
    kin = Kinematics(sub.skeleton, sub.channels, sub.rotation_order,
                     joints=list(body.joints) + list(ev.joints), axes=BVH_TO_BLENDER, dtype=np.float64)
    pose = kin.sequence(posed)
    surface, _ = body.place(pose)
    flat = surface.reshape(sub.n_frames, -1, 3)
    rotation, tilt, note = levelling(flat[np.arange(sub.n_frames), flat[..., 2].argmin(axis=1)])
    pivot = np.nanmean(sub.root_position, axis=0)
    transform = rigid_about(rotation, BVH_TO_BLENDER @ pivot)
    if tilt > 0.0:
        sub = level_sequence(sub, rotation, BVH_TO_BLENDER, pivot)
        posed = nan_as_rest(sub)
        pose = kin.sequence(posed)
        surface, _ = body.place(pose)
    joints = ev.positions(pose)
    facing = _facing(joints, ev.names)
    framing = frame_trajectory(surface.reshape(sub.n_frames, -1, 3), (w, h), azimuth=azimuth, distance=distance,
                               facing=facing)
    # The feet touch the floor at their lowest: the lowest vertex of the limbs' rims (the
    # rendered meshes' extreme points; the surface samples stop short of them).
    lowest = body.lowest_height(pose)
    return FootagePlan(sub, int(start), times, body, ev.names, joints, surface, framing, float(lowest.min()), transform,
                       tilt, note, nominal, float(scale), proportions, r, facing, lowest)


def _facing(joints, names):
    """The walker faces (left hip - right hip) x up, on average."""
    left = joints[:, names.index("left_hip")] - joints[:, names.index("right_hip")]
    return np.cross(left.mean(axis=0), (0.0, 0.0, 1.0))


def reframe(plan, points, azimuth=None, distance=None):
    """The plan with its camera and floor from the rendered body's own points.

    For a body that is not the body model (clothes, hair, shoes), the framing
    rule and the floor (the lowest point over the frames) must see the
    rendered surface, not the cylinders.

    Parameters
    ----------
    plan : FootagePlan
    points : ndarray, shape (F, P, 3)
        World positions of the rendered body's vertices at every footage frame.
    azimuth, distance : float, optional
        As :func:`plan_footage`.

    Returns
    -------
    FootagePlan
    """
    points = np.asarray(points, dtype=np.float64)
    framing = frame_trajectory(points, plan.camera.resolution, azimuth=azimuth, distance=distance,
                               facing=plan.facing)
    return dataclasses.replace(plan, framing=framing, floor=float(points[..., 2].min()))
