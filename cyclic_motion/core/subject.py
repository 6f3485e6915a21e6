"""The person rendered in synthetic footage: the mocap skeleton at a scale, with jittered proportions.

A tracker is given a nominal skeleton (a user's armature); the person in a
real video is of another size and build. :func:`subject_proportions` draws
per-segment length factors (left and right alike, as people are nearly
symmetric), :func:`subject_skeleton` applies them and a global scale S to the
rest offsets, and :func:`subject_sequence` gives the motion of that person:
the same joint angles, and the root's translation scaled with the leg length
(a longer leg takes a longer step and carries the pelvis higher), so that the
feet stay on the floor and do not slide. docs/FOOTAGE.md has the decisions.
"""

import dataclasses

import numpy as np

from .errors import CyclicMotionError
from .joints import canonical_names
from .skeleton import Skeleton

#: Range of the subject scale S.
SCALE_RANGE = (0.9, 1.1)
#: Largest proportion jitter: each segment's length factor is drawn in [1 - j, 1 + j].
MAX_JITTER = 0.15

#: Segments whose length is jittered, by the canonical joints whose rest offsets
#: (the parent bone) they scale; a segment's factor is the same on both sides.
SEGMENTS = (
    ("spine", ("Spine", "Spine1")),
    ("neck", ("Neck1", "Head")),
    ("shoulders", ("LeftArm", "RightArm")),
    ("upper_arm", ("LeftForeArm", "RightForeArm")),
    ("forearm", ("LeftHand", "RightHand")),
    ("hips", ("LeftUpLeg", "RightUpLeg")),
    ("thigh", ("LeftLeg", "RightLeg")),
    ("shin", ("LeftFoot", "RightFoot")),
)
_LEG = (("LeftLeg", "LeftFoot"), ("RightLeg", "RightFoot"))


def check_subject(scale, jitter):
    """Raise CyclicMotionError for a scale outside :data:`SCALE_RANGE` or a jitter outside [0, MAX_JITTER]."""
    lo, hi = SCALE_RANGE
    if not (np.isfinite(scale) and lo <= scale <= hi):
        raise CyclicMotionError(f"scale must be in [{lo:g}, {hi:g}], got {scale:g}")
    if not (np.isfinite(jitter) and 0.0 <= jitter <= MAX_JITTER):
        raise CyclicMotionError(f"proportion jitter must be in [0, {MAX_JITTER:g}], got {jitter:g}")


def subject_proportions(skeleton, jitter, rng, bone_map=None):
    """Per-joint length factors of a jittered build.

    Parameters
    ----------
    skeleton : Skeleton
    jitter : float
        Each segment of :data:`SEGMENTS` gets a factor uniform in [1 - jitter, 1 + jitter].
    rng : numpy.random.Generator
    bone_map : BoneMap, optional
        For skeletons without canonical names.

    Returns
    -------
    ndarray, shape (J,)
        Factor on each joint's rest offset (and End Site), 1 outside the segments.
    """
    names = canonical_names(skeleton, bone_map)
    factors = np.ones(skeleton.n_joints)
    # Draw every segment even when it is absent, so that a skeleton's factors do
    # not depend on which other joints it has.
    draws = rng.uniform(1.0 - jitter, 1.0 + jitter, size=len(SEGMENTS))
    for (_, joints), f in zip(SEGMENTS, draws):
        for joint in joints:
            if joint in names:
                factors[skeleton.index(names[joint])] = f
    return factors


def subject_skeleton(skeleton, scale, factors):
    """The skeleton of a person ``scale`` times the size, with per-joint length factors.

    Parameters
    ----------
    skeleton : Skeleton
    scale : float
    factors : ndarray, shape (J,)
        From :func:`subject_proportions`; a joint's End Site offset takes the joint's own factor.

    Returns
    -------
    Skeleton
    """
    f = scale * np.asarray(factors, dtype=np.float64)[:, None]
    return Skeleton(skeleton.names, skeleton.parents, skeleton.offsets * f, skeleton.orders,
                    skeleton.end_offsets * f, skeleton.unit_scale)


def root_scale(skeleton, scale, factors, bone_map=None):
    """The factor on the root's translation: S times the legs' length ratio (thigh + shin, both legs).

    Returns
    -------
    float
    """
    names = canonical_names(skeleton, bone_map)
    idx = [skeleton.index(names[j]) for leg in _LEG for j in leg if j in names]
    if not idx:
        return float(scale)
    lengths = np.linalg.norm(skeleton.offsets[idx], axis=1)
    if lengths.sum() <= 0:
        return float(scale)
    return float(scale * (lengths * np.asarray(factors)[idx]).sum() / lengths.sum())


def subject_sequence(sequence, scale=1.0, factors=None, bone_map=None):
    """The motion of the subject: same angles, its skeleton, the root translation scaled.

    Parameters
    ----------
    sequence : MotionSequence
        With a skeleton.
    scale : float
    factors : ndarray, shape (J,), optional
        All ones when omitted.
    bone_map : BoneMap, optional

    Returns
    -------
    MotionSequence
        ``sequence`` itself for scale 1 and unit factors (the footage is then
        exactly that of the file).
    """
    skel = sequence.skeleton
    factors = np.ones(skel.n_joints) if factors is None else np.asarray(factors, dtype=np.float64)
    if scale == 1.0 and np.all(factors == 1.0):
        return sequence
    r = root_scale(skel, scale, factors, bone_map)
    root = None if sequence.root_position is None else sequence.root_position * r
    return dataclasses.replace(sequence, skeleton=subject_skeleton(skel, scale, factors), root_position=root,
                               notes=list(sequence.notes))
