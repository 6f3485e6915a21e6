"""Forward kinematics of many poses at once (particles), in float32.

:func:`cyclic_motion.core.skeleton.forward_kinematics` is the reference: clear,
float64, one (N, 3, 3) matrix product per joint. A particle filter evaluates
10^4 poses per frame, where that costs tens of milliseconds, mostly in numpy's
small-matrix products. :class:`Kinematics` precomputes, for one skeleton and one
channel list, which joints are needed (only the chains up to the joints asked
for) and stores rotations as ``(K, 3, 3, N)``: each Euler channel then turns two
columns of the parent's matrix as elementwise operations on contiguous
N-vectors, and 10^4 CMU poses take about 10 ms.

Output axes: the skeleton's file axes (BVH: Y up) are mapped to world axes by
``axes`` (default :data:`~cyclic_motion.core.retarget.BVH_TO_BLENDER`, Blender's
BVH importer convention with the armature object at identity), so positions
are where Blender puts the bone heads.
"""

from dataclasses import dataclass

import numpy as np

from .errors import SequenceError
from .retarget import BVH_TO_BLENDER
from .sequence import split_channel

# The columns (j, k) of M that ``M @ R_axis`` mixes, and the same two swapped,
# as slices of the column axis (views, no copies): (j, k) = (1, 2), (2, 0), (0, 1).
_PAIRS = {"X": (slice(1, 3), slice(2, 0, -1)),
          "Y": (slice(2, None, -2), slice(0, 3, 2)),
          "Z": (slice(0, 2), slice(1, None, -1))}


def _turn(M, axis, c, s_pm):
    """``M @ R_axis(angle)`` in place, for matrices M of shape (..., 3, 3, N).

    Parameters
    ----------
    M : ndarray, shape (..., 3, 3, N)
        Turned in place.
    axis : str
        ``"X"``, ``"Y"`` or ``"Z"``.
    c : ndarray, shape (..., N)
        Cosines of the angles, one row per matrix of M.
    s_pm : ndarray, shape (..., 2, N)
        Their sines and the sines negated (:func:`_signed_sines`).

    Returns
    -------
    ndarray
        M.

    Right-multiplying by an axis rotation only mixes two columns j, k of M,
    ``(m_j, m_k) <- (m_j c + m_k s, m_k c - m_j s)``; doing that on N-vectors
    is several times faster than a general 3x3 product. Both columns are
    updated by the same four numpy calls, on the pair and on the pair swapped
    times ``(s, -s)``: at these sizes the calls' overhead is much of the cost.
    """
    pair, swapped = _PAIRS[axis]
    P = M[..., :, pair, :]
    new = P * c[..., None, None, :]
    new += M[..., :, swapped, :] * s_pm[..., None, :, :]
    P[...] = new
    return M


def _signed_sines(s):
    """``(s, -s)`` stacked: shape (..., N) -> (..., 2, N), the form :func:`_turn` takes."""
    return np.stack((s, -s), axis=-2)


def _apply(A, local):
    """Linear maps A (L, 3, 3, N) applied to local vectors (L, S, 3): (N, L, S, 3)."""
    # One batched matmul over contiguous (N, L) blocks is ~4x faster than einsum here.
    At = np.ascontiguousarray(A.transpose(3, 0, 2, 1))
    return np.matmul(np.asarray(local, dtype=A.dtype)[None], At)


@dataclass(frozen=True, eq=False)
class PoseBatch:
    """Posed bones of N poses, for the joints a :class:`Kinematics` evaluates.

    Parameters
    ----------
    joints : tuple of int, length K
        Skeleton joint indices, parents before children.
    linear : ndarray, shape (K, 3, 3, N)
        Maps a vector given in the joint's rest frame (file axes) to world axes:
        ``axes @ G_j`` with ``G_j`` the joint's world rotation in file axes.
    origin : ndarray, shape (K, 3, N)
        World position of each joint (its bone head).
    axes : ndarray, shape (3, 3)
        File axes to world axes.
    """

    joints: tuple
    linear: np.ndarray
    origin: np.ndarray
    axes: np.ndarray

    @property
    def n_poses(self):
        """int: N."""
        return self.linear.shape[-1]

    def slot(self, joint):
        """Position of skeleton joint ``joint`` in :attr:`joints`."""
        return self.joints.index(joint)

    def rotations(self):
        """World rotations relative to rest, in world axes.

        Returns
        -------
        ndarray, shape (N, K, 3, 3)
            ``axes @ G_j @ axes.T``, the rotation Blender's pose bone has relative
            to its rest matrix (``pose.bones[b].matrix = R @ bone.matrix_local``).
        """
        R = np.einsum("kijn,jl->nkil", self.linear, self.axes.T.astype(self.linear.dtype))
        return R

    def positions(self):
        """ndarray, shape (N, K, 3): world joint positions."""
        return np.moveaxis(self.origin, -1, 0)

    def transforms(self):
        """Homogeneous world transforms relative to rest.

        Returns
        -------
        ndarray, shape (N, K, 4, 4)
            Rotation :meth:`rotations`, translation the joint position.
        """
        N, K = self.n_poses, len(self.joints)
        M = np.zeros((N, K, 4, 4), dtype=self.linear.dtype)
        M[..., :3, :3] = self.rotations()
        M[..., :3, 3] = self.positions()
        M[..., 3, 3] = 1.0
        return M

    def place(self, joint_slots, local, camera_R=None, camera_t=None):
        """Points rigidly attached to joints, in world (or camera) coordinates.

        Parameters
        ----------
        joint_slots : ndarray of int, shape (L,)
            Slot in :attr:`joints` of the joint each group of points moves with.
        local : ndarray, shape (L, S, 3)
            Point offsets from each joint's head, in its rest frame (file axes).
        camera_R : ndarray, shape (3, 3), optional
            World-to-camera rotation; with ``camera_t`` the result is in camera
            coordinates (cheaper than transforming world points afterwards).
        camera_t : ndarray, shape (3,), optional

        Returns
        -------
        ndarray, shape (N, L, S, 3)
        """
        A = self.linear[joint_slots]
        o = self.origin[joint_slots]
        if camera_R is not None:
            Rc = np.asarray(camera_R, dtype=A.dtype)
            A = np.einsum("ij,ljkn->likn", Rc, A)
            o = np.einsum("ij,ljn->lin", Rc, o) + np.asarray(camera_t, dtype=A.dtype)[None, :, None]
        out = _apply(A, local)
        out += np.moveaxis(o, -1, 0)[:, :, None, :]
        return out

    def directions(self, joint_slots, local, camera_R=None):
        """Like :meth:`place` for direction vectors (normals): rotation only.

        Returns
        -------
        ndarray, shape (N, L, S, 3)
        """
        A = self.linear[joint_slots]
        if camera_R is not None:
            A = np.einsum("ij,ljkn->likn", np.asarray(camera_R, dtype=A.dtype), A)
        return _apply(A, local)


@dataclass(frozen=True, eq=False)
class _Level:
    """Joints at one tree depth with the same channel axes, posed together by :class:`Kinematics`.

    Parameters
    ----------
    slots, parents : ndarray of int, shape (G,)
        Slots of the joints and of their parents in :attr:`Kinematics.joints`.
    axes : str
        The joints' channel axes in composition order, e.g. ``"ZYX"``.
    row : int
        First row of the group's channels in the cosine and sine tables: axis
        ``q`` of joint ``g`` is row ``row + q * G + g``.
    offsets : ndarray, shape (G, 3, 1, 1)
        Rest offsets from the parents (file axes), shaped to broadcast against
        the parents' (G, 3, N) matrix columns.
    """

    slots: np.ndarray
    parents: np.ndarray
    axes: str
    row: int
    offsets: np.ndarray


class Kinematics:
    """Vectorised forward kinematics of one skeleton driven by one channel list.

    Parameters
    ----------
    skeleton : Skeleton
    channels : sequence of str, length m
        ``"<joint>:<axis>rotation"``; a joint's channels in composition order.
        Joints without channels keep their rest orientation.
    rotation_order : str
        Axis order of the root rotation (``MotionSequence.rotation_order``).
    joints : iterable of int or str, optional
        Joints whose poses are wanted; their ancestors are evaluated too.
        All joints when omitted.
    axes : ndarray, shape (3, 3)
        File axes to world axes.
    dtype : numpy dtype
        float32 for speed, float64 for reference comparisons.
    compiled : callable, optional
        ``compiled(linear, origin, cos, sin, *self.chain())`` poses the chain
        in place from :meth:`prepare`'s arrays with the same arithmetic as the
        numpy loop (the tracker's :func:`cyclic_motion.tracking.kernels.pose_chain`;
        core itself has no compiler). The numpy loop by default.
    trig : callable, optional
        ``trig(angles, cos, sin)`` fills the cosines and sines of float32
        angles (R, N) (the tracker's :func:`cyclic_motion.tracking.kernels.sincos`);
        numpy's by default and for other dtypes.

    Raises
    ------
    SequenceError
        If a channel names a joint the skeleton lacks.
    """

    def __init__(self, skeleton, channels, rotation_order="ZYX", joints=None, axes=BVH_TO_BLENDER,
                 dtype=np.float32, compiled=None, trig=None):
        self.skeleton = skeleton
        self.channels = tuple(channels)
        self.rotation_order = rotation_order
        self.axes = np.asarray(axes, dtype=np.float64)
        self.dtype = np.dtype(dtype)
        if joints is None:
            wanted = set(range(skeleton.n_joints))
        else:
            wanted = {skeleton.index(j) if isinstance(j, str) else int(j) for j in joints}
        needed = set()
        for j in wanted:
            while j >= 0 and j not in needed:
                needed.add(j)
                j = int(skeleton.parents[j])
        self.joints = tuple(sorted(needed))
        slot = {j: k for k, j in enumerate(self.joints)}
        parent_slot = [slot[int(skeleton.parents[j])] if j else -1 for j in self.joints]
        cols = {}
        for i, c in enumerate(self.channels):
            bone, axis = split_channel(c)
            skeleton.index(bone)  # raises for an unknown joint
            cols.setdefault(bone, []).append((i, axis))
        joint_cols = [cols.get(skeleton.names[j], []) if j else [] for j in self.joints]
        # Joints at the same depth only depend on shallower ones: those with the
        # same channel axes are turned together, one numpy call per channel for
        # the whole group rather than per joint (the calls' overhead dominates).
        depth = [0] * len(self.joints)
        groups = {}
        for k in range(1, len(self.joints)):
            depth[k] = depth[parent_slot[k]] + 1
            axes_seq = "".join(axis for _, axis in joint_cols[k])
            groups.setdefault((depth[k], axes_seq), []).append(k)
        rows = []  # channel of each row of the cos/sin tables, a level's channels contiguous
        self._levels = []
        for (_, axes_seq), slots in sorted(groups.items()):
            self._levels.append(_Level(np.array(slots), np.array([parent_slot[k] for k in slots]), axes_seq,
                                       len(rows), skeleton.offsets[[self.joints[k] for k in slots]]
                                       .astype(self.dtype)[:, :, None, None]))
            for q in range(len(axes_seq)):
                rows.extend(joint_cols[k][q][0] for k in slots)
        self._rows = np.array(rows, dtype=np.intp)
        self._compiled = compiled
        self._chain = self.chain() if compiled is not None else None
        self._trig = trig if self.dtype == np.float32 else None

    def __call__(self, angles, root_position=None, root_rotation=None, root_matrix=None):
        """Pose N angle vectors.

        Parameters
        ----------
        angles : ndarray, shape (N, m)
            Radians, columns as :attr:`channels`.
        root_position : ndarray, shape (N, 3), optional
            File axes, metres; the root's rest offset if omitted.
        root_rotation : ndarray, shape (N, 3), optional
            Radians in :attr:`rotation_order`; identity if omitted.
        root_matrix : ndarray, shape (N, 3, 3), optional
            The root rotation as matrices (file axes) instead of ``root_rotation``.

        Returns
        -------
        PoseBatch
        """
        cos, sin, lin, org = self.prepare(angles, root_position, root_rotation, root_matrix)
        if self._compiled is not None:
            self._compiled(lin, org, cos, sin, *self._chain)
            return PoseBatch(self.joints, lin, org, self.axes)
        sin = _signed_sines(sin)
        for lv in self._levels:
            M = lin[lv.parents]                                 # (G, 3, 3, N)
            o = org[lv.parents]                                 # (G, 3, N)
            for c in range(3):  # head = parent's head + parent's linear map @ offset
                o += M[:, :, c] * lv.offsets[:, c]
            org[lv.slots] = o
            G = len(lv.slots)
            for q, axis in enumerate(lv.axes):
                r = slice(lv.row + q * G, lv.row + (q + 1) * G)
                _turn(M, axis, cos[r], sin[r])
            lin[lv.slots] = M
        return PoseBatch(self.joints, lin, org, self.axes)

    def prepare(self, angles, root_position=None, root_rotation=None, root_matrix=None):
        """The root's pose and the channels' cosines and sines: what the chain's turns start from.

        Parameters are those of :meth:`__call__`.

        Returns
        -------
        cos, sin : ndarray, shape (R, N)
            Of the angle of each row of the chain's tables (:meth:`chain`).
        linear : ndarray, shape (K, 3, 3, N)
            Slot 0 (the root) filled, the others to be.
        origin : ndarray, shape (K, 3, N)
            Slot 0 filled.
        """
        angles = np.asarray(angles)
        if angles.ndim != 2 or angles.shape[1] != len(self.channels):
            raise SequenceError(f"angles must be (N, {len(self.channels)}), got shape {angles.shape}")
        if root_rotation is not None and root_matrix is not None:
            raise SequenceError("give the root rotation as Euler angles or as matrices, not both")
        N, dt = angles.shape[0], self.dtype
        # Gathered along the rows, then turned N-last: indexing the transposed (strided)
        # angles directly took 18 ms at N = 10^4, more than the whole chain.
        A = np.ascontiguousarray(angles[:, self._rows].astype(dt, copy=False).T)
        # All cosines and sines in two calls: the per-channel turns are short
        # N-vector operations whose cost is mostly numpy's call overhead.
        if self._trig is None:
            cos, sin = np.cos(A), np.sin(A)
        else:
            cos, sin = np.empty_like(A), np.empty_like(A)
            self._trig(A, cos, sin)
        K = len(self.joints)
        lin = np.empty((K, 3, 3, N), dtype=dt)
        org = np.empty((K, 3, N), dtype=dt)
        if root_matrix is not None:
            # axes @ R_n for all n as one (3, 3) x (3, 3N) GEMM: einsum's loop took ~180 us at N = 1024.
            Rt = np.ascontiguousarray(np.asarray(root_matrix, dtype=np.float64).transpose(1, 2, 0))  # (3, 3, N)
            lin[0] = (self.axes @ Rt.reshape(3, -1)).reshape(3, 3, N)
        else:
            lin[0] = self.axes.astype(dt)[:, :, None]
        if root_rotation is not None:
            rr = np.asarray(root_rotation).T.astype(dt)
            for k, axis in enumerate(self.rotation_order):
                _turn(lin[0], axis, np.cos(rr[k]), _signed_sines(np.sin(rr[k])))
        rp = self.skeleton.offsets[0][None] if root_position is None else np.asarray(root_position)
        org[0] = np.broadcast_to((rp @ self.axes.T).T.astype(dt), (3, N))
        return cos, sin, lin, org

    def chain(self):
        """The joints below the root as a flat program, parents first, for a compiled loop.

        Joint ``g`` is posed as :meth:`__call__` poses it: its head is its
        parent's head plus the parent's linear map times its offset (the three
        columns added in order), and its linear map is the parent's turned by
        each of its channel axes in turn (:func:`_turn`).

        Returns
        -------
        slots, parents : ndarray of int, shape (G,)
            Slot of the joint and of its parent.
        n_axes : ndarray of int, shape (G,)
            Its number of channels (0-3).
        axes : ndarray of int, shape (G, 3)
            Their axes in composition order, 0, 1, 2 for X, Y, Z.
        rows : ndarray of int, shape (G, 3)
            Their rows in :meth:`prepare`'s cosines and sines.
        offsets : ndarray, shape (G, 3), dtype of the kinematics
            Rest offsets from the parents (file axes).
        """
        slots, parents, n_axes, axes, rows, offsets = [], [], [], [], [], []
        for lv in self._levels:
            G = len(lv.slots)
            for g in range(G):
                slots.append(lv.slots[g])
                parents.append(lv.parents[g])
                n_axes.append(len(lv.axes))
                axes.append(["XYZ".index(a) for a in lv.axes] + [0] * (3 - len(lv.axes)))
                rows.append([lv.row + q * G + g for q in range(len(lv.axes))] + [0] * (3 - len(lv.axes)))
                offsets.append(lv.offsets[g, :, 0, 0])
        G = len(slots)
        return (np.array(slots, np.intp), np.array(parents, np.intp), np.array(n_axes, np.intp),
                np.array(axes, np.intp).reshape(G, 3), np.array(rows, np.intp).reshape(G, 3),
                np.array(offsets, self.dtype).reshape(G, 3))

    def sequence(self, sequence):
        """Pose every frame of a :class:`~cyclic_motion.core.sequence.MotionSequence`.

        Its channels must be :attr:`channels`, in order. NaN angles give NaN poses.

        Returns
        -------
        PoseBatch
        """
        if tuple(sequence.channels) != self.channels or sequence.rotation_order != self.rotation_order:
            raise SequenceError(f"{sequence.source or 'sequence'}: channels or root rotation order differ "
                                "from the kinematics'")
        return self(sequence.angles, sequence.root_position, sequence.root_rotation)


#: Groups of at most this many points are placed all at once by :func:`place_points`.
SMALL_GROUP = 3


def place_points(pose, slots, local, R=None, t=None):
    """Points fixed in bones, N-last layout, optionally in camera coordinates.

    :meth:`PoseBatch.place` returns (N, L, S, 3) through many tiny matrix
    products; here each limb is one GEMM of its S points against the 3N
    columns of its bone's linear maps, and the result keeps N contiguous, so
    the likelihood's element-wise work runs over long vectors.

    Parameters
    ----------
    pose : PoseBatch
    slots : ndarray of int, shape (L,)
        Slot in ``pose.joints`` of each group's joint.
    local : ndarray, shape (L, S, 3)
        Offsets in the joints' rest frames (file axes).
    R : ndarray, shape (3, 3), optional
        World-to-camera rotation (with ``t``); world coordinates if omitted.
    t : ndarray, shape (3,), optional
        World-to-camera translation; None with ``R`` for directions (normals).

    Returns
    -------
    ndarray, shape (L, S, 3, N), float32
    """
    dt = pose.linear.dtype
    L, S, _ = local.shape
    N = pose.n_poses
    loc = np.asarray(local, dtype=dt)
    Rc = None if R is None else np.asarray(R, dtype=dt)
    translate = t is not None or R is None
    if S <= SMALL_GROUP:
        # A point or two per group (limb axes, joints): all groups in a few
        # calls; a GEMM per group is mostly call overhead at this size.
        A = pose.linear[slots]                                # (L, 3, 3, N)
        out = A[:, None, :, 0] * loc[:, :, None, 0, None]     # (L, S, 3, N)
        for c in (1, 2):
            out += A[:, None, :, c] * loc[:, :, None, c, None]
        if translate:
            out += pose.origin[slots][:, None]
        if Rc is not None:
            out = np.matmul(Rc, out)
            if t is not None:
                out += np.asarray(t, dtype=dt)[:, None]
        return out
    out = np.empty((L, S, 3, N), dtype=dt)
    for i, k in enumerate(slots):
        A = pose.linear[k]                                    # (3, 3, N)
        if Rc is not None:
            A = np.einsum("ij,jkn->ikn", Rc, A)
        out[i] = (loc[i] @ A.transpose(1, 0, 2).reshape(3, 3 * N)).reshape(S, 3, N)
        if translate:
            o = pose.origin[k] if R is None else Rc @ pose.origin[k] + np.asarray(t, dtype=dt)[:, None]
            out[i] += o[None]
    return out