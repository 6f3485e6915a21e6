"""Foot skate: how fast a planted toe slides, from forward kinematics.

An animator judges a walk first by its feet: a toe on the floor should stay
where it is. The measure here is the median horizontal speed of each toe while
it is in stance, i.e. within :data:`STANCE_BAND` of its lowest height over the
sequence, averaged over both feet. Real walks are not zero on it: the toe
rolls and the heel-to-toe transfer moves the lowest toe point by a few
centimetres (CMU subject 07: about 0.1 m/s).

The toe is the head of each toe bone (the ball of the foot, the joint a walker
rolls over and pushes off from; every rig has it, unlike the toe tips). On the
subject-07 walks the toe tips give a higher and much wider spread (70-380 mm/s
against 53-164) because the tip lifts as the foot rolls. Positions come from
:class:`~cyclic_motion.core.kinematics.Kinematics` in float64, file axes (Y up).
"""

from dataclasses import dataclass

import numpy as np

from .errors import SequenceError
from .joints import canonical_names, resolve_joint
from .kinematics import Kinematics

#: Metres above its lowest height within which a toe counts as in stance.
STANCE_BAND = 0.02
#: Canonical names of the toe joints, left then right.
TOES = ("LeftToeBase", "RightToeBase")


@dataclass(frozen=True)
class SkateResult:
    """Stance toe speed of a sequence.

    Attributes
    ----------
    speed : float
        Mean over both feet of each toe's median stance speed, m/s.
    per_foot : tuple of float
        Left and right toe medians, m/s.
    stance_fraction : tuple of float
        Share of frames each toe is in stance.
    """

    speed: float
    per_foot: tuple
    stance_fraction: tuple


def toe_positions(sequence, bone_map=None):
    """World positions of the two toe joints at every frame (file axes, metres).

    Parameters
    ----------
    sequence : MotionSequence
        With a skeleton and a root position.
    bone_map : BoneMap, optional
        For skeletons without canonical joint names (detected when omitted).

    Returns
    -------
    ndarray, shape (T, 2, 3)

    Raises
    ------
    SequenceError
        No skeleton, no root position, or NaN in the motion.
    RetargetError
        The skeleton has no toe joints.
    """
    skel = sequence.skeleton
    name = sequence.source or "sequence"
    if skel is None:
        raise SequenceError(f"{name}: has no skeleton; foot skate needs one")
    if sequence.root_position is None:
        raise SequenceError(f"{name}: has no root position; foot skate needs the root's travel")
    names = canonical_names(skel, bone_map)
    toes = [resolve_joint(skel, names, t, "the skate measure") for t in TOES]
    kin = Kinematics(skel, sequence.channels, sequence.rotation_order, joints=toes, axes=np.eye(3),
                     dtype=np.float64)
    rr = sequence.root_rotation
    pose = kin(sequence.angles, sequence.root_position, None if rr is None else rr)
    pts = pose.positions()[:, [pose.slot(j) for j in toes]]
    if not np.isfinite(pts).all():
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=(1, 2)))[0])
        raise SequenceError(f"{name}: frame {bad} has missing values; foot skate needs a complete motion")
    return pts


def stance_speed(toes, fps, band=STANCE_BAND):
    """Median horizontal speed of each toe in stance, from positions.

    Parameters
    ----------
    toes : ndarray, shape (T, F, 3)
        Toe positions, Y up, metres.
    fps : float
    band : float
        Stance: within this height of the toe's lowest (metres).

    Returns
    -------
    SkateResult
    """
    toes = np.asarray(toes, dtype=np.float64)
    if toes.ndim != 3 or toes.shape[0] < 3 or toes.shape[2] != 3:
        raise SequenceError(f"toe positions must be (T >= 3, F, 3), got shape {toes.shape}")
    # central differences: the speed at a frame, not between two
    v = np.gradient(toes[:, :, [0, 2]], axis=0) * float(fps)
    speed = np.linalg.norm(v, axis=2)                                  # (T, F)
    height = toes[:, :, 1]
    stance = height <= height.min(axis=0) + band
    medians = tuple(float(np.median(speed[stance[:, f], f])) for f in range(toes.shape[1]))
    return SkateResult(float(np.mean(medians)), medians, tuple(float(s) for s in stance.mean(axis=0)))


def foot_skate(sequence, bone_map=None, band=STANCE_BAND):
    """Stance toe speed of a motion (see the module docstring).

    Parameters
    ----------
    sequence : MotionSequence
    bone_map : BoneMap, optional
    band : float

    Returns
    -------
    SkateResult
    """
    return stance_speed(toe_positions(sequence, bone_map), sequence.fps, band)
