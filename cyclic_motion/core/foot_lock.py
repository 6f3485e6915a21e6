"""Foot locking: a hip-knee-ankle IK that pins the stance foot where angles alone can't.

Joint angles carried onto a rig with other leg proportions (or a root whose
travel is not the legs') make the stance foot slide. The stance foot and its
slip are found with the tracker's contact logic
(:class:`~.foot_contact.FootContact`): at each frame the planted foot's
contact sample should be where it was at the frame before; what it moved
horizontally is slip. Over each stance the slip adds up, and the ankle is
moved back by that sum: the foot stays where it landed. Over the swing that
follows, the correction fades linearly to zero, so the foot lands where the
angles put it. The thigh and shin are turned (two-bone IK in the plane the
knee bends in) so the ankle reaches its target; the foot keeps its world
orientation, the hip its place, and nothing else changes.

On a cyclic motion (the last frame is the first one cycle on) the corrections
are worked out on three copies of the cycle and the middle one is used, so a
stance across the seam is one stance and the cycle still closes.
"""

from dataclasses import dataclass, replace

import numpy as np

from .body import BodyModel
from .errors import CyclicMotionError, SequenceError
from .foot_contact import FOOT_SPECS, FootContact
from .joints import canonical_names, resolve_joint
from .kinematics import Kinematics
from .rotations import euler_near, euler_to_matrix

#: The leg chains, (thigh, shin, foot), in canonical names: left, right.
LEGS = (("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg", "RightFoot"))
#: Corrections below this (metres) change no key.
MIN_CORRECTION = 1e-4
#: At most this many passes of the lock (:func:`lock_feet`).
LOCK_PASSES = 4


@dataclass
class FootLock:
    """The result of :func:`lock_feet`.

    Attributes
    ----------
    sequence : MotionSequence
        The motion with the stance feet pinned.
    changed : ndarray of bool, shape (T, m)
        The angle values the IK changed (to mark as generated keys).
    correction : ndarray, shape (T, 2, 3)
        Ankle offsets applied, left and right foot (file axes, metres).
    """

    sequence: object
    changed: np.ndarray
    correction: np.ndarray


def _rotations_between(a, b):
    """Smallest rotations taking directions ``a`` onto ``b``, batched: (N, 3), (N, 3) -> (N, 3, 3)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    v = np.cross(a, b)
    c = np.einsum("ni,ni->n", a, b)
    vx = np.zeros(a.shape[:-1] + (3, 3))
    vx[:, 0, 1], vx[:, 0, 2], vx[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    vx -= vx.transpose(0, 2, 1)
    # the corrections are small turns: c is near 1, never near -1
    return np.eye(3) + vx + vx @ vx / np.maximum(1.0 + c, 1e-9)[:, None, None]


def _stance_corrections(slip, planted, travel):
    """Ankle offsets that undo each stance's accumulated slip, faded out over the swing.

    Parameters
    ----------
    slip : ndarray, shape (T, 3)
        Horizontal slip of this foot's contact point from frame t - 1 to t (0 at t = 0).
    planted : ndarray of bool, shape (T,)
        This foot is the stance foot over the step into frame t.
    travel : ndarray, shape (T,)
        Horizontal distance the foot (its ankle, as the angles put it) moves from frame t - 1 to t.

    Returns
    -------
    ndarray, shape (T, 3)

    Notes
    -----
    The fade follows the distance the foot covers, not the frames: after its
    stance a foot still rests on the floor while the other takes the weight,
    and a correction fading in time would slide it there; fading by distance
    moves it back while it swings, where a few centimetres do not show.
    """
    T = len(slip)
    corr = np.zeros((T, 3))
    acc = np.zeros(3)
    for t in range(T):
        acc = acc - slip[t] if planted[t] else np.zeros(3)
        corr[t] = acc
    t = 0
    while t < T:
        if planted[t]:
            t += 1
            continue
        start = t
        while t < T and not planted[t]:
            t += 1
        before = corr[start - 1] if start > 0 else np.zeros(3)
        # the step into the next stance's first frame closes the swing
        covered = np.cumsum(travel[start:min(t + 1, T)])
        total = covered[-1] if t < T else covered[-1] + 1e-12
        left = 1.0 - covered[: t - start] / max(total, 1e-12)
        corr[start:t] = before * left[:, None]
    return corr


def _leg_ik(G_thigh, G_shin, hip, knee, ankle, target):
    """Two-bone IK: new world rotations of thigh and shin putting the ankle on ``target``.

    Parameters
    ----------
    G_thigh, G_shin : ndarray, shape (N, 3, 3)
        World rotations (file axes).
    hip, knee, ankle, target : ndarray, shape (N, 3)

    Returns
    -------
    G_thigh, G_shin : ndarray, shape (N, 3, 3)
    """
    l1 = np.linalg.norm(knee - hip, axis=1)
    l2 = np.linalg.norm(ankle - knee, axis=1)
    reach = target - hip
    d = np.clip(np.linalg.norm(reach, axis=1), np.abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
    u = reach / np.linalg.norm(reach, axis=1, keepdims=True)
    # the knee stays on its side of the hip-ankle line: the plane it bends in
    side = (knee - hip) - np.einsum("ni,ni->n", knee - hip, u)[:, None] * u
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-12)
    cos_a = np.clip((l1**2 + d**2 - l2**2) / (2 * l1 * d), -1.0, 1.0)
    new_knee = hip + l1[:, None] * (cos_a[:, None] * u + np.sqrt(1 - cos_a**2)[:, None] * side)
    new_ankle = hip + d[:, None] * u
    Q1 = _rotations_between(knee - hip, new_knee - hip)
    carried = np.einsum("nij,nj->ni", Q1, ankle - knee)
    Q2 = _rotations_between(carried, new_ankle - new_knee)
    return Q1 @ G_thigh, Q2 @ Q1 @ G_shin


def legs_of(skeleton, bone_map=None):
    """Joint indices of the two leg chains: array (2, 3) of (thigh, shin, foot)."""
    names = canonical_names(skeleton, bone_map)
    return np.array([[resolve_joint(skeleton, names, n, "foot locking") for n in leg] for leg in LEGS])


def scale_legs(skeleton, factor, bone_map=None):
    """A copy of a skeleton whose legs (thigh, shin, foot, toes) are ``factor`` times as long.

    Parameters
    ----------
    skeleton : Skeleton
    factor : float
    bone_map : BoneMap, optional

    Returns
    -------
    Skeleton
    """
    legs = legs_of(skeleton, bone_map)
    scaled = set()
    for leg in legs:
        # every offset from the thigh down to the foot (a Rigify thigh and shin are two segments each)
        j = int(leg[2])
        while j != int(leg[0]) and j >= 0:
            scaled.add(j)
            j = int(skeleton.parents[j])
        stack = [int(leg[2])]
        while stack:
            j = stack.pop()
            scaled.add(j)
            stack.extend(int(c) for c in skeleton.children(j))
    off, ends = skeleton.offsets.copy(), skeleton.end_offsets.copy()
    idx = sorted(scaled)
    off[idx] *= factor
    ends[idx] *= factor
    return replace(skeleton, offsets=off, end_offsets=ends)


#: Relative difference in leg length above which a rig's legs count as different.
LEG_TOLERANCE = 0.01


def leg_lengths(skeleton, bone_map=None):
    """Thigh plus shin length of each leg (m): ndarray (2,), NaN for a skeleton without legs.

    Hip to knee plus knee to ankle at rest, so that a limb split into twist segments (Rigify's
    DEF-thigh.L, DEF-thigh.L.001) measures as one.
    """
    try:
        legs = legs_of(skeleton, bone_map)
    except CyclicMotionError:
        return np.full(2, np.nan)
    P = skeleton.rest_positions()
    return np.linalg.norm(P[legs[:, 1]] - P[legs[:, 0]], axis=1) + np.linalg.norm(P[legs[:, 2]] - P[legs[:, 1]], axis=1)


def lockable(skeleton, bone_map=None):
    """Whether :func:`lock_feet` can work on a skeleton: both legs' thigh, shin, foot and toes named."""
    try:
        legs_of(skeleton, bone_map)
        BodyModel(skeleton, specs=FOOT_SPECS, bone_map=bone_map)
    except CyclicMotionError:
        return False
    return True


def legs_differ(skeleton, other, bone_map=None, other_map=None, tol=LEG_TOLERANCE):
    """Whether two skeletons' legs differ in length by more than ``tol`` (or either has none).

    The default of foot locking: angles carried onto legs of another length
    no longer plant the feet by themselves.
    """
    a, b = leg_lengths(skeleton, bone_map), leg_lengths(other, other_map)
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        return True
    return bool(np.any(np.abs(a / b - 1.0) > tol))


def _contact_slip(contact, angles, root, R_root):
    """Each foot's contact slip and whether it is the planted foot, frame by frame.

    Parameters
    ----------
    contact : FootContact
        On a skeleton whose feet are left then right (:data:`LEGS`' order).
    angles : ndarray, shape (N, m)
    root : ndarray, shape (N, 3)
    R_root : ndarray, shape (N, 3, 3)

    Returns
    -------
    slip : ndarray, shape (N, 2, 3)
        Horizontal world displacement, from frame t - 1 to t, of each foot's
        lowest sample at t - 1 (0 at t = 0).
    planted : ndarray of bool, shape (N, 2)
        The foot :meth:`FootContact.stance` plants over the step into frame t.
    """
    pts = contact.points(angles, R_root).astype(np.float64)               # (2S, 3, N), root-relative
    foot, _ = contact.stance(pts[..., :-1], pts[..., 1:], R_root[1:])
    S, N = pts.shape[0] // 2, pts.shape[-1]
    world = pts + np.asarray(root, dtype=np.float64).T[None]
    k = np.arange(N - 1)
    slip = np.zeros((N, 2, 3))
    planted = np.zeros((N, 2), dtype=bool)
    for f in range(2):
        i = np.argmin(pts[f * S:(f + 1) * S, 1, :-1], axis=0) + f * S
        slip[1:, f] = world[i, :, k + 1] - world[i, :, k]
        planted[1:, f] = foot == f
    slip[..., 1] = 0.0
    return slip, planted


def contact_slip_speed(sequence, bone_map=None):
    """Mean horizontal speed (m/s) of the planted foot's contact point: what :func:`lock_feet` removes.

    Parameters
    ----------
    sequence : MotionSequence
        Complete, with skeleton and root position.
    bone_map : BoneMap, optional

    Returns
    -------
    float
    """
    if sequence.skeleton is None or sequence.root_position is None:
        raise SequenceError(f"{sequence.source or 'sequence'}: contact slip needs a skeleton and the root's position")
    R_root = euler_to_matrix(np.zeros((sequence.n_frames, 3)) if sequence.root_rotation is None
                             else sequence.root_rotation, sequence.rotation_order)
    contact = FootContact(BodyModel(sequence.skeleton, specs=FOOT_SPECS, bone_map=bone_map), sequence.channels,
                          sequence.rotation_order)
    slip, planted = _contact_slip(contact, sequence.angles, sequence.root_position, R_root)
    return float(np.linalg.norm(slip[1:], axis=2)[planted[1:]].mean() * sequence.fps)


def lock_feet(sequence, cyclic=False, bone_map=None):
    """Pin the stance feet of a motion with a hip-knee-ankle IK (see the module docstring).

    The corrections depend on which foot is planted, and moving the ankles can move the
    handover between the feet by a frame, where the foot that now counts as planted is
    still fading its correction. So the lock is repeated on its own result while the
    planted foot changes at any frame, at most :data:`LOCK_PASSES` times, and of the
    results the one whose planted contact point slips least is kept.

    Parameters
    ----------
    sequence : MotionSequence
        Complete (no NaN), with skeleton, root position and root rotation;
        every thigh, shin and foot joint with three rotation channels.
    cyclic : bool
        The last frame is the first one cycle on (a baked cycle).
    bone_map : BoneMap, optional
        For skeletons without canonical names (detected when omitted).

    Returns
    -------
    FootLock

    Raises
    ------
    SequenceError
        Missing skeleton, root, values or leg channels.
    """
    lock, planted, _ = _lock_pass(sequence, cyclic, bone_map)
    best, best_slip = lock, np.inf
    for _ in range(LOCK_PASSES):
        again, now, slip = _lock_pass(lock.sequence, cyclic, bone_map)
        if slip < best_slip:
            best, best_slip = lock, slip
        if np.array_equal(now, planted):
            break  # the stance the corrections were made for is the stance they give
        # where a straight leg cannot reach, another pass can add slip: the best pass is kept
        lock = FootLock(again.sequence, lock.changed | again.changed, lock.correction + again.correction)
        planted = now
    lock = best
    T = sequence.n_frames
    lock.sequence.notes = list(sequence.notes) + [f"feet locked: {int(lock.changed.any(axis=1).sum())} of {T} "
                                                  "frames changed"]
    return lock


def _lock_pass(sequence, cyclic, bone_map):
    """One pass of :func:`lock_feet` (its parameters): the FootLock, the foot planted at each
    frame of the motion it was given, bool (T, 2), and that motion's mean planted contact slip
    (metres per frame)."""
    seq = sequence
    name = seq.source or "sequence"
    skel = seq.skeleton
    if skel is None or seq.root_position is None:
        raise SequenceError(f"{name}: foot locking needs a skeleton and the root's position")
    if np.isnan(seq.angles).any() or np.isnan(seq.root_position).any():
        raise SequenceError(f"{name}: foot locking needs a complete motion (fill the gaps first)")
    legs = legs_of(skel, bone_map)
    cols = []
    for j in legs.ravel():
        idx, axes = seq.bone_channels(skel.names[j])
        if len(idx) != 3:
            raise SequenceError(f"{name}: joint {skel.names[j]!r} has {len(idx)} rotation channels; "
                                "foot locking turns it about all three axes")
        cols.append((idx, axes))
    T = seq.n_frames
    root_rot = np.zeros((T, 3)) if seq.root_rotation is None else seq.root_rotation
    R_root = euler_to_matrix(root_rot, seq.rotation_order)
    angles, root = seq.angles, seq.root_position
    if cyclic:
        if T < 3:
            raise SequenceError(f"{name}: a cycle needs at least 3 frames to lock its feet")
        n = T - 1
        step = root[-1] - root[0]
        angles = np.concatenate([angles[:n]] * 3 + [angles[:1]])
        root = np.concatenate([root[:n] + k * step for k in range(3)] + [root[:1] + 3 * step])
        R_root = np.concatenate([R_root[:n]] * 3 + [R_root[:1]])
    body = BodyModel(skel, specs=FOOT_SPECS, bone_map=bone_map)
    if [int(j) for j, nm in zip(body.joints, body.names) if nm.endswith("foot")] != legs[:, 2].tolist():
        raise SequenceError(f"{name}: the body's feet are not on the legs' foot joints")  # the slips' order
    contact = FootContact(body, seq.channels, seq.rotation_order)
    slips, planted_feet = _contact_slip(contact, angles, root, R_root)
    N = len(angles)
    kin = Kinematics(skel, seq.channels, seq.rotation_order, joints=legs.ravel(), axes=np.eye(3), dtype=np.float64)
    pose = kin(angles, root, root_matrix=R_root)
    G = np.moveaxis(pose.linear, -1, 0)                                   # (N, K, 3, 3)
    P = pose.positions()                                                  # (N, K, 3)
    out_angles = angles.copy()
    changed = np.zeros(angles.shape, dtype=bool)
    corrections = np.zeros((N, 2, 3))
    for f in range(2):
        ankle = P[:, pose.slot(int(legs[f, 2]))]
        moved = np.concatenate([[0.0], np.hypot(*np.diff(ankle[:, [0, 2]], axis=0).T)])
        corr = _stance_corrections(slips[:, f], planted_feet[:, f], moved)
        corrections[:, f] = corr
        move = np.linalg.norm(corr, axis=1) > MIN_CORRECTION
        if not move.any():
            continue
        thigh, shin, ft = (pose.slot(int(j)) for j in legs[f])
        parent = pose.slot(int(skel.parents[legs[f, 0]]))
        Gt, Gs = _leg_ik(G[move, thigh], G[move, shin], P[move, thigh], P[move, shin], P[move, ft],
                         P[move, ft] + corr[move])
        locals_ = (np.einsum("nji,njk->nik", G[move, parent], Gt), np.einsum("nji,njk->nik", Gt, Gs),
                   np.einsum("nji,njk->nik", Gs, G[move, ft]))
        for (idx, axes), R in zip(cols[3 * f:3 * f + 3], locals_):
            out_angles[np.ix_(move, idx)] = euler_near(R, axes, angles[np.ix_(move, idx)])
            changed[np.ix_(move, idx)] = True
    if cyclic:
        n = T - 1
        out_angles = np.concatenate([out_angles[n:2 * n], out_angles[n:n + 1]])
        changed = np.concatenate([changed[n:2 * n], changed[n:n + 1]])
        corrections = np.concatenate([corrections[n:2 * n], corrections[n:n + 1]])
    result = seq.copy()
    result.angles = out_angles
    if cyclic:
        slips, planted_feet = slips[n:2 * n + 1], planted_feet[n:2 * n + 1]
    slip = float(np.linalg.norm(slips[1:], axis=2)[planted_feet[1:]].mean()) if planted_feet[1:].any() else 0.0
    return FootLock(result, changed, corrections), planted_feet, slip
