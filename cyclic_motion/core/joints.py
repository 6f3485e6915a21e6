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

from .bone_maps import BoneMap, detect_bone_map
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


#: Canonical joints the body model and the evaluation joints need (``Neck1`` and
#: ``*HandIndex1`` have stand-ins, :data:`STAND_INS`).
ANATOMY = tuple(dict.fromkeys(
    [c for _, c, _ in EVALUATION_JOINTS] + ["LowerBack", "LeftToeBase", "RightToeBase"]))

#: A point on a canonical joint that a skeleton may lack -> the point used instead,
#: (joint, fraction along its bone): the upper neck -> halfway along the neck; the
#: knuckles -> the hand bone's end (its fingers' mean, or its End Site).
STAND_INS = {("Neck1", 0.0): ("Neck", 0.5), ("LeftHandIndex1", 0.0): ("LeftHand", 1.0),
             ("RightHandIndex1", 0.0): ("RightHand", 1.0)}


def _resolved(skeleton, bone_map):
    found = {n: n for n in skeleton.names}
    if bone_map is not None:
        found.update(bone_map.resolve(skeleton.names))
    return found


def canonical_names(skeleton, bone_map=None):
    """Canonical (CMU MotionBuilder) joint name -> the skeleton's own joint name.

    Parameters
    ----------
    skeleton : Skeleton
    bone_map : BoneMap, optional
        A map to use. Without one, the skeleton's own map (``skeleton.canonical``,
        a user's map given to ``learn`` or ``render``) if it has one, else the
        better of the best-matching preset (:func:`detect_bone_map`) and the
        name-pattern map (:func:`~cyclic_motion.core.name_patterns.pattern_bone_map`):
        the one that resolves more of :data:`ANATOMY`, then more canonical
        joints in all (the preset on a tie).
        Names that equal a canonical name count unless the map says otherwise.

    Returns
    -------
    dict of str to str
    """
    if bone_map is None and skeleton.canonical:
        bone_map = BoneMap("the skeleton's bone map", dict(skeleton.canonical))
    if bone_map is not None:
        return _resolved(skeleton, bone_map)
    from .name_patterns import pattern_bone_map

    candidates = [_resolved(skeleton, detect_bone_map(skeleton.names)[1]),
                  _resolved(skeleton, pattern_bone_map(skeleton.names, skeleton.parents))]
    return max(candidates, key=lambda found: (sum(c in found for c in ANATOMY), len(found)))


def require_canonical(skeleton, names, needed, what):
    """Check that every canonical joint in ``needed`` resolved; one error listing all that did not.

    Raises
    ------
    RetargetError
        Naming the missing canonical joints, the skeleton's joints, and how
        to give a bone map.
    """
    missing = [c for c in dict.fromkeys(needed) if c not in names]
    if missing:
        shown = ", ".join(skeleton.names[:8]) + (", ..." if skeleton.n_joints > 8 else "")
        raise RetargetError(
            f"cannot find the canonical joint(s) {', '.join(missing)} (needed by {what}) on a skeleton with "
            f"joints {shown}. Give a bone map as JSON, {{\"bones\": {{\"{missing[0]}\": \"<its joint>\", ...}}}} "
            "with the CMU names as keys (docs/DATA.md), to learn or render with --bone-map FILE")


def resolve_joint(skeleton, names, canonical, what):
    """Index of a canonical joint on ``skeleton``; RetargetError naming ``what`` if absent."""
    require_canonical(skeleton, names, [canonical], what)
    return skeleton.index(names[canonical])


def with_bone_map(skeleton, bone_map, source=""):
    """The skeleton carrying a user's bone map (``Skeleton.canonical``), resolved on its joints.

    Parameters
    ----------
    skeleton : Skeleton or None
    bone_map : BoneMap
    source : str
        File name for the error message.

    Returns
    -------
    Skeleton

    Raises
    ------
    RetargetError
        No skeleton, or none of the map's joints on it.
    """
    if skeleton is None:
        raise RetargetError(f"{source or 'sequence'}: has no skeleton, so a bone map cannot apply")
    resolved = bone_map.resolve(skeleton.names)
    if not resolved:
        raise RetargetError(f"{bone_map.path or bone_map.name}: names none of the joints of {source or 'the skeleton'} "
                            f"(joints start {list(skeleton.names[:5])})")
    return skeleton.with_canonical(resolved)


def stand_in(names, joint, fraction):
    """(joint, fraction) of a point, or its stand-in (:data:`STAND_INS`) if the skeleton lacks the joint."""
    if joint not in names and (joint, fraction) in STAND_INS:
        return STAND_INS[(joint, fraction)]
    return joint, fraction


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
    require_canonical(skeleton, names, [c for _, c, _ in EVALUATION_JOINTS], "the evaluation joints")
    joints, local = [], []
    for name, canonical, fraction in EVALUATION_JOINTS:
        j = resolve_joint(skeleton, names, canonical, f"evaluation joint {name!r}")
        joints.append(j)
        local.append(bone_point(skeleton, j, fraction))
    return EvaluationJoints(JOINT_NAMES, np.array(joints), np.array(local))
