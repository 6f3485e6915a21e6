"""The 15 evaluation joints (HumanEva's set) named on a skeleton, and their positions.

Each evaluation joint is a point fixed in one bone: a fraction of the way from
the bone's head (its joint) to its rest tail. On a CMU skeleton (canonical,
MotionBuilder names; 3dsMax-named files resolve through the bone-map presets):

=============  ===========================================
pelvis         head of ``Hips`` (the root)
thorax         head of ``Neck`` (where neck and clavicles branch)
head           middle of ``Head`` (halfway to its End Site)
shoulders      heads of ``LeftArm`` / ``RightArm``
elbows         heads of ``LeftForeArm`` / ``RightForeArm``
wrists         heads of ``LeftHand`` / ``RightHand``
hips           heads of ``LeftUpLeg`` / ``RightUpLeg``
knees          heads of ``LeftLeg`` / ``RightLeg``
ankles         heads of ``LeftFoot`` / ``RightFoot``
=============  ===========================================
"""

from dataclasses import dataclass

import numpy as np

from .bone_maps import detect_bone_map
from .errors import RetargetError

#: (evaluation name, canonical joint, fraction along that joint's bone).
EVALUATION_JOINTS = (
    ("pelvis", "Hips", 0.0),
    ("thorax", "Neck", 0.0),
    ("head", "Head", 0.5),
    ("left_shoulder", "LeftArm", 0.0),
    ("left_elbow", "LeftForeArm", 0.0),
    ("left_wrist", "LeftHand", 0.0),
    ("right_shoulder", "RightArm", 0.0),
    ("right_elbow", "RightForeArm", 0.0),
    ("right_wrist", "RightHand", 0.0),
    ("left_hip", "LeftUpLeg", 0.0),
    ("left_knee", "LeftLeg", 0.0),
    ("left_ankle", "LeftFoot", 0.0),
    ("right_hip", "RightUpLeg", 0.0),
    ("right_knee", "RightLeg", 0.0),
    ("right_ankle", "RightFoot", 0.0),
)

#: The evaluation joint names, in the order of every ``joints`` array.
JOINT_NAMES = tuple(name for name, _, _ in EVALUATION_JOINTS)


def canonical_names(skeleton, bone_map=None):
    """Canonical (CMU MotionBuilder) joint name -> the skeleton's own joint name.

    Parameters
    ----------
    skeleton : Skeleton
    bone_map : BoneMap, optional
        Detected from the joint names when omitted; names that match a
        canonical name exactly always count.

    Returns
    -------
    dict of str to str
    """
    if bone_map is None:
        bone_map = detect_bone_map(skeleton.names)[1]
    found = {n: n for n in skeleton.names}
    if bone_map is not None:
        found.update(bone_map.resolve(skeleton.names))
    return found


def resolve_joint(skeleton, names, canonical, what):
    """Index of a canonical joint on ``skeleton``; RetargetError naming ``what`` if absent."""
    if canonical not in names:
        raise RetargetError(f"skeleton has no joint for {canonical!r} (needed by {what}); "
                            f"joints start {list(skeleton.names[:5])}")
    return skeleton.index(names[canonical])


def bone_point(skeleton, joint, fraction):
    """Offset from a joint's head of the point ``fraction`` of the way to its rest tail.

    Parameters
    ----------
    skeleton : Skeleton
    joint : int
    fraction : float

    Returns
    -------
    ndarray, shape (3,)
        File axes, in the joint's rest frame (BVH rest frames are the file's axes).
    """
    head = skeleton.rest_positions()[joint]
    tail = skeleton.rest_tails()[joint]
    return fraction * (tail - head)


@dataclass(frozen=True, eq=False)
class EvaluationJoints:
    """The evaluation joints of one skeleton.

    Parameters
    ----------
    names : tuple of str, length 15
    joints : ndarray of int, shape (15,)
        Skeleton joint each point moves with.
    local : ndarray, shape (15, 3)
        Offset from that joint's head in its rest frame (file axes), metres.
    """

    names: tuple
    joints: np.ndarray
    local: np.ndarray

    def positions(self, pose):
        """World positions of the joints.

        Parameters
        ----------
        pose : PoseBatch
            From a :class:`~cyclic_motion.core.kinematics.Kinematics` that
            evaluated :attr:`joints`.

        Returns
        -------
        ndarray, shape (N, 15, 3)
        """
        slots = np.array([pose.slot(int(j)) for j in self.joints])
        return pose.place(slots, self.local[:, None, :])[:, :, 0, :]


def evaluation_joints(skeleton, bone_map=None):
    """Name the 15 evaluation joints on a skeleton.

    Parameters
    ----------
    skeleton : Skeleton
    bone_map : BoneMap, optional
        See :func:`canonical_names`.

    Returns
    -------
    EvaluationJoints

    Raises
    ------
    RetargetError
        If the skeleton lacks one of the joints.
    """
    names = canonical_names(skeleton, bone_map)
    joints, local = [], []
    for name, canonical, fraction in EVALUATION_JOINTS:
        j = resolve_joint(skeleton, names, canonical, f"evaluation joint {name!r}")
        joints.append(j)
        local.append(bone_point(skeleton, j, fraction))
    return EvaluationJoints(JOINT_NAMES, np.array(joints), np.array(local))
