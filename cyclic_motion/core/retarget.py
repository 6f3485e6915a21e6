"""Retargeting with rest-pose compensation, in Blender's pose semantics, without bpy.

A rig (armature) is given by its rest matrices in armature space (Blender's
``bone.matrix_local``) and parents. A pose bone's armature-space matrix is
``P_b = P_parent @ inv(A_parent) @ A_b @ B_b`` with ``B_b`` the pose basis (what
keyframes hold). The source is a BVH-style skeleton, whose rest frames are all
aligned with its world axes, so its pose is a world rotation ``S_j`` relative
to rest per joint.

A mapped target bone takes the source's world rotation, composed with the
smallest rotation ``Q_b`` that turns the target's rest segment direction onto
the source's (``W_b = S_j @ Q_b @ A_b``): world-space bone directions then match
even when the target's rest orientations (rolls, or an A-pose) differ.
"""

from dataclasses import dataclass

import numpy as np

from .errors import RetargetError
from .rotations import rotation_between
from .skeleton import Skeleton, forward_kinematics, local_rotations

#: BVH axes (Y up, -Z forward) to Blender's (Z up, Y forward), as Blender's BVH importer converts.
BVH_TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class RigRest:
    """A target rig in rest pose.

    Parameters
    ----------
    names : tuple of str, length B
        Bone names, parents before children.
    parents : ndarray of int, shape (B,)
        -1 for bones without a parent.
    matrices : ndarray, shape (B, 4, 4)
        Rest matrix of each bone in armature space (translation = head).
    tails : ndarray, shape (B, 3)
        Rest tail of each bone in armature space.
    """

    names: tuple
    parents: np.ndarray
    matrices: np.ndarray
    tails: np.ndarray


def rigid_inverse(M):
    """Inverse of rigid 4x4 transforms, shape (..., 4, 4)."""
    R = np.swapaxes(M[..., :3, :3], -1, -2)
    out = np.zeros_like(M)
    out[..., :3, :3] = R
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", R, M[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def source_world_pose(skeleton, sequence, axes=BVH_TO_BLENDER):
    """World rotations (relative to rest) and joint positions of a sequence, in target axes.

    Parameters
    ----------
    skeleton : Skeleton
    sequence : MotionSequence
    axes : ndarray, shape (3, 3)
        Source axes to target axes.

    Returns
    -------
    rotations : ndarray, shape (T, J, 3, 3)
        ``axes @ G_j @ axes.T``.
    positions : ndarray, shape (T, J, 3)
    rest_positions : ndarray, shape (J, 3)
    """
    R = local_rotations(skeleton, sequence)
    root = sequence.root_position
    G, P = forward_kinematics(skeleton, R, root)
    G = axes @ G @ axes.T
    P = P @ axes.T
    return G, P, skeleton.rest_positions() @ axes.T


def pose_from_basis(rig, basis):
    """Armature-space pose matrices from pose-basis matrices (Blender's evaluation).

    Parameters
    ----------
    rig : RigRest
    basis : ndarray, shape (T, B, 4, 4)

    Returns
    -------
    ndarray, shape (T, B, 4, 4)
    """
    T, B = basis.shape[:2]
    P = np.empty_like(basis)
    A = rig.matrices
    for b in range(B):
        p = rig.parents[b]
        if p < 0:
            P[:, b] = A[b] @ basis[:, b]
        else:
            P[:, b] = P[:, p] @ (rigid_inverse(A[p]) @ A[b]) @ basis[:, b]
    return P


def toward(parents, positions, j, k):
    """The first joint after ``j`` on the path from ``j`` down to its descendant ``k``
    that is not at ``j``'s position: the end of ``j``'s own segment in that direction.

    Parameters
    ----------
    parents : ndarray of int, shape (J,)
    positions : ndarray, shape (J, 3)
        Rest positions.
    j, k : int

    Returns
    -------
    int
        ``k`` itself if ``k`` does not descend from ``j``.
    """
    path = [k]
    while path[-1] >= 0 and path[-1] != j:
        path.append(parents[path[-1]])
    if path[-1] != j:
        return k
    for n in reversed(path[:-1]):
        if np.linalg.norm(positions[n] - positions[j]) > 1e-6:
            return n
    return k


def _rest_alignment(rig, b, j, mapping, src_rest, src_tails, src_parents):
    """Q_b: the rotation turning the target's rest segment of bone b onto the source's.

    The source segment is joint j's own bone in the direction of the joint that
    b's main mapped child takes, so that a joint the target lacks (CMU's Neck1 on
    a Mixamo rig) does not bend the target's bone away from the source's.
    """
    A = rig.matrices
    kids = [c for c in np.nonzero(rig.parents == b)[0] if c in mapping]
    if kids:
        axis = A[b, :3, 1]
        c = max(kids, key=lambda k: float(np.dot(A[k, :3, 3] - A[b, :3, 3], axis) / (np.linalg.norm(A[k, :3, 3] - A[b, :3, 3]) + 1e-12)))
        d_tgt = A[c, :3, 3] - A[b, :3, 3]
        d_src = src_rest[toward(src_parents, src_rest, j, mapping[c])] - src_rest[j]
    else:
        d_tgt = rig.tails[b] - A[b, :3, 3]
        d_src = src_tails[j] - src_rest[j]
    if np.linalg.norm(d_tgt) < 1e-9 or np.linalg.norm(d_src) < 1e-9:
        return np.eye(3)
    return rotation_between(d_tgt, d_src)


def retarget(rig, mapping, source_rotations, source_root, source_rest, source_parents, source_tails=None,
             root_bone=None, align_rest=True, root_scale=1.0):
    """Pose bases of a rig that reproduce a source motion.

    Parameters
    ----------
    rig : RigRest
    mapping : dict of int to int
        Target bone index -> source joint index.
    source_rotations : ndarray, shape (T, J, 3, 3)
        Source world rotations relative to rest, in the rig's armature axes.
    source_root : ndarray, shape (T, 3)
        Source root position, armature axes.
    source_rest : ndarray, shape (J, 3)
        Source rest joint positions, armature axes.
    source_parents : ndarray of int, shape (J,)
        Source hierarchy.
    source_tails : ndarray, shape (J, 3), optional
        Source rest bone ends (for aligning leaf bones); leaves keep their rest
        orientation offset if omitted.
    root_bone : int, optional
        Target bone that takes the root translation (the one mapped to joint 0
        by default); None and no bone mapped to joint 0 means no translation.
    align_rest : bool
        Compensate different rest directions (A-pose vs T-pose), not only rolls.
    root_scale : float or ndarray, shape (3,)
        Multiplies the root translation, per armature axis (:func:`root_scales`).

    Returns
    -------
    basis : ndarray, shape (T, B, 4, 4)
        Pose-basis matrices; unmapped bones get the identity.
    pose : ndarray, shape (T, B, 4, 4)
        The resulting armature-space pose matrices.
    """
    if not mapping:
        raise RetargetError("no bone of the target is mapped to the source")
    T = source_rotations.shape[0]
    B = len(rig.names)
    A = rig.matrices
    if root_bone is None:
        root_bone = next((b for b, j in mapping.items() if j == 0), None)
    if source_tails is None:
        source_tails = source_rest
    eye = np.broadcast_to(np.eye(4), (T, 4, 4))
    basis = np.tile(np.eye(4), (T, B, 1, 1))
    pose = np.empty((T, B, 4, 4))
    for b in range(B):
        p = rig.parents[b]
        P_p = pose[:, p] if p >= 0 else eye
        L = rigid_inverse(A[p]) @ A[b] if p >= 0 else A[b]
        if b not in mapping:
            pose[:, b] = P_p @ L
            continue
        j = mapping[b]
        Q = (_rest_alignment(rig, b, j, mapping, source_rest, source_tails, source_parents)
             if align_rest else np.eye(3))
        P_b = np.empty((T, 4, 4))
        P_b[:, :3, :3] = source_rotations[:, j] @ (Q @ A[b, :3, :3])
        P_b[:, 3] = (0.0, 0.0, 0.0, 1.0)
        if b == root_bone:
            P_b[:, :3, 3] = root_scale * source_root
        else:
            P_b[:, :3, 3] = (P_p @ L)[:, :3, 3]
        basis[:, b] = rigid_inverse(L) @ rigid_inverse(P_p) @ P_b
        if b != root_bone:
            basis[:, b, :3, 3] = 0.0  # exactly zero, not round-off: bones stay attached
        pose[:, b] = P_b
    return basis, pose


def leg_height(heads, parents, tails=None):
    """Height of the root above the lowest rest point (the length the root translation scales by).

    Parameters
    ----------
    heads : ndarray, shape (J, 3)
        Rest positions, Z up.
    parents : ndarray, shape (J,)
    tails : ndarray, shape (J, 3), optional

    Returns
    -------
    float
    """
    pts = heads if tails is None else np.vstack([heads, tails])
    root = int(np.nonzero(np.asarray(parents) < 0)[0][0])
    return float(heads[root, 2] - pts[:, 2].min())


def root_scales(rig, mapping, source_rest, source_parents, source_tails=None, legs=None):
    """Multipliers of the root translation onto a rig, per armature axis (Z up): shape (3,).

    Vertically the ratio of :func:`leg_height` (the hips stand as high above the
    floor as the rig's legs hold them). Horizontally the ratio of the legs' hip
    to knee to ankle lengths, when both legs' thigh, shin and foot are mapped: the
    stride the same angles take grows with the legs, not with the height of the
    pelvis above them (a rig whose legs alone are 15 % longer stands 13 % higher
    and steps 15 % further). Otherwise the vertical ratio.

    Parameters
    ----------
    rig : RigRest
    mapping : dict of int to int
        Target bone -> source joint.
    source_rest : ndarray, shape (J, 3)
        Armature axes.
    source_parents : ndarray of int, shape (J,)
    source_tails : ndarray, shape (J, 3), optional
    legs : ndarray of int, shape (2, 3), optional
        Source joints of (thigh, shin, foot), left and right.

    Returns
    -------
    ndarray, shape (3,)
    """
    src_h = leg_height(source_rest, source_parents, source_tails)
    tgt_h = leg_height(rig.matrices[:, :3, 3], rig.parents, rig.tails)
    up = tgt_h / src_h if src_h > 1e-6 and tgt_h > 1e-6 else 1.0
    across = up
    bone_of = {j: b for b, j in mapping.items()}
    if legs is not None and all(int(j) in bone_of for j in np.ravel(legs)):
        heads = rig.matrices[:, :3, 3]

        def length(points, index):
            return sum(np.linalg.norm(points[index(leg[k + 1])] - points[index(leg[k])])
                       for leg in np.asarray(legs) for k in (0, 1))

        src_l = length(source_rest, int)
        tgt_l = length(heads, lambda j: bone_of[int(j)])
        if src_l > 1e-6 and tgt_l > 1e-6:
            across = tgt_l / src_l
    return np.array([across, across, up])


def missing_mask(skeleton, sequence, rig, mapping):
    """Frames at which each target bone's pose is unknown because source data is missing.

    A mapped bone's basis depends on the source joints between the joint its
    nearest mapped ancestor takes (exclusive) and its own joint (inclusive);
    it is missing where any of their channels is NaN. The root bone also
    depends on the root position.

    Parameters
    ----------
    skeleton : Skeleton
    sequence : MotionSequence
    rig : RigRest
    mapping : dict of int to int

    Returns
    -------
    ndarray of bool, shape (T, B)
    """
    T, J = sequence.n_frames, skeleton.n_joints
    joint_nan = np.zeros((T, J), dtype=bool)
    for i, c in enumerate(sequence.channels):
        joint_nan[:, skeleton.index(c.rpartition(":")[0])] |= np.isnan(sequence.angles[:, i])
    if sequence.root_rotation is not None:
        joint_nan[:, 0] |= np.isnan(sequence.root_rotation).any(axis=1)
    out = np.zeros((T, len(rig.names)), dtype=bool)
    for b, j in mapping.items():
        a = rig.parents[b]
        while a >= 0 and a not in mapping:
            a = rig.parents[a]
        stop = mapping[a] if a >= 0 else -1
        k = j
        while k != stop and k >= 0:
            out[:, b] |= joint_nan[:, k]
            k = skeleton.parents[k]
        if j == 0 and sequence.root_position is not None:
            out[:, b] |= np.isnan(sequence.root_position).any(axis=1)
    return out


def nan_as_rest(sequence):
    """A copy of a sequence with NaN replaced by 0 (rest), for kinematics; see :func:`missing_mask`."""
    s = sequence.copy()
    s.angles = np.nan_to_num(s.angles)
    if s.root_rotation is not None:
        s.root_rotation = np.nan_to_num(s.root_rotation)
    if s.root_position is not None:
        s.root_position = np.nan_to_num(s.root_position)
    return s


def skeleton_from_rig(rig, rotation_modes=None, axes=BVH_TO_BLENDER):
    """A BVH-style skeleton (file axes, metres) of a rig's rest pose.

    Bones become joints; a rig with several root bones keeps the tree with the
    most bones (IK targets and props are dropped).

    Parameters
    ----------
    rig : RigRest
    rotation_modes : sequence of str, optional
        Blender rotation modes of the bones: Euler modes give the joint's
        channel order; other modes (and None) give CMU's ``"ZYX"``.
    axes : ndarray, shape (3, 3)
        File axes to armature axes (its transpose is applied).

    Returns
    -------
    Skeleton
    """
    B = len(rig.names)
    parents = np.asarray(rig.parents)
    size = np.ones(B, dtype=int)
    for b in range(B - 1, -1, -1):
        if parents[b] >= 0:
            size[parents[b]] += size[b]
    roots = [b for b in range(B) if parents[b] < 0]
    root = max(roots, key=lambda b: size[b])
    keep = []
    inside = np.zeros(B, dtype=bool)
    for b in range(B):
        if b == root or (parents[b] >= 0 and inside[parents[b]]):
            inside[b] = True
            keep.append(b)
    new_index = {b: i for i, b in enumerate(keep)}
    heads = rig.matrices[:, :3, 3] @ axes  # armature -> file axes
    tails = rig.tails @ axes
    offsets, ends, orders, new_parents = [], [], [], []
    for b in keep:
        p = parents[b]
        new_parents.append(new_index[p] if b != root else -1)
        offsets.append(heads[b] - (heads[p] if b != root else 0.0))
        has_child = any(parents[c] == b for c in keep)
        ends.append(np.full(3, np.nan) if has_child else tails[b] - heads[b])
        mode = rotation_modes[b] if rotation_modes is not None else None
        orders.append(mode[::-1] if mode in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX") else "ZYX")
    return Skeleton(tuple(rig.names[b] for b in keep), np.array(new_parents), np.array(offsets),
                    tuple(orders), np.array(ends), 1.0)
