"""Poses of all particles at once: model angles, forward kinematics, limb points.

Per frame the tracker needs, for N particles, the joint angles of the bones on
the limbs' chains, those bones posed, and every limb's surface samples in
camera coordinates. Following the feasibility prototype (docs/OVERVIEW.md):

* the angles of all particles are ONE matrix product of the features
  ``[b(psi), c (x) b(psi)]`` (N, (q+1) n_f) against the model's coefficient
  tensors restricted to the tracked channels;
* forward kinematics runs only over the chains the limbs and the evaluation
  joints hang on (:class:`~cyclic_motion.core.kinematics.Kinematics`), in float32;
* points go straight to camera coordinates.
"""

import numpy as np

from ..core import fourier
from ..core.errors import TrackingError
from ..core.sequence import split_channel
from .kernels import table_angles


def tracked_channels(skeleton, model_channels, joints):
    """The model channels that move the given joints, and a check that none is missing.

    Parameters
    ----------
    skeleton : Skeleton
    model_channels : sequence of str
    joints : iterable of int
        Joints whose world pose is needed (their ancestors count too).

    Returns
    -------
    tuple of str
        In model channel order.

    Raises
    ------
    TrackingError
        If a model channel names a bone the skeleton lacks, or a joint on the
        chains has a rotation channel in the skeleton that the model lacks.
    """
    names = set(skeleton.names)
    unknown = [c for c in model_channels if split_channel(c)[0] not in names]
    if unknown:
        raise TrackingError(f"model channels do not match the skeleton: it has no bone for {unknown[:5]}"
                            + (f" and {len(unknown) - 5} more" if len(unknown) > 5 else ""))
    chain = set()
    for j in joints:
        while j > 0 and j not in chain:
            chain.add(int(j))
            j = int(skeleton.parents[j])
    bones = {skeleton.names[j] for j in chain}
    needed = [f"{skeleton.names[j]}:{a}rotation" for j in sorted(chain) for a in skeleton.orders[j]]
    have = set(model_channels)
    missing = [c for c in needed if c not in have]
    if missing:
        raise TrackingError(f"model channels do not match the skeleton: the model lacks {missing[:5]}"
                            + (f" and {len(missing) - 5} more" if len(missing) > 5 else ""))
    return tuple(c for c in model_channels if split_channel(c)[0] in bones)


class ModelAngles:
    """theta(psi; c) of the tracked channels for N particles, from a table of the curves over phase.

    The model's angles are ``mu(psi) + sum_k c_k v_k(psi)``: q + 1 curves of
    the tracked channels, each a Fourier series in the phase. They are
    tabulated once on :data:`PHASES` grid phases (in float64) and each
    particle's angles are the linear interpolation of the q + 1 curves at its
    phase, weighed by its coefficients (:func:`~.kernels.table_angles`):
    (q + 1) m_s interpolations per particle where the features' matrix
    product (:meth:`exact`) costs (q + 1) n_f m_s multiply-adds, 20 times as
    many with the paper's n_f = 20 (measured at N = 10^4: ~1 against ~8 ms).
    The interpolation's error is at most ``max |theta''| / (8 G^2)``: 2 x 10^-6
    rad (10^-4 degrees) for the subject-07 model, the size of the float32
    rounding of the features' product it replaces (the tests bound both).

    Parameters
    ----------
    model : CyclicMotionModel
    channels : sequence of str
        Subset of ``model.channels_`` (e.g. from :func:`tracked_channels`).
    """

    #: Grid phases of the table per cycle.
    PHASES = 4096

    def __init__(self, model, channels):
        idx = [model.channels_.index(c) for c in channels]
        mean = model.mean_coef_[idx]                       # (m_s, nf)
        comp = model.components_coef_[:, idx]              # (q, m_s, nf)
        self.n_fourier = mean.shape[1]
        self.n_components = comp.shape[0]
        # Rows: [b_f] then [c_k b_f] in (k, f) order, so W = [mean.T; comp as (q nf, m_s)].
        weights = np.vstack([mean.T, comp.transpose(0, 2, 1).reshape(-1, len(idx))])
        self.weights = weights.astype(np.float32)
        self._curves = weights.reshape(self.n_components + 1, self.n_fourier, len(idx))   # float64
        self._table = None

    @property
    def table(self):
        """The curves on the grid, shape (G + 1, q + 1, m_s), float32 (row G is row 0: the wrap); made on first use."""
        if self._table is None:
            b = fourier.basis(np.arange(self.PHASES + 1) / self.PHASES, self.n_fourier)       # (G + 1, nf)
            # C order (einsum's output is not): the kernel's channel loops then read contiguous rows and
            # vectorise (measured at 5000 particles: 0.47 against 1.6 ms; the same numbers).
            self._table = np.ascontiguousarray(np.einsum("gf,kfm->gkm", b, self._curves), dtype=np.float32)
        return self._table

    def __call__(self, phase, coeffs):
        """Angles of N particles.

        Parameters
        ----------
        phase : ndarray, shape (N,)
        coeffs : ndarray, shape (N, q)

        Returns
        -------
        ndarray, shape (N, m_s), float32
        """
        phase = np.ascontiguousarray(phase, dtype=np.float64).reshape(-1)
        coeffs = np.ascontiguousarray(coeffs, dtype=np.float64).reshape(len(phase), self.n_components)
        out = np.empty((len(phase), self.weights.shape[1]), np.float32)
        table_angles(self.table, phase, coeffs, out)
        return out

    def exact(self, phase, coeffs):
        """The angles as one matrix product of the features ``[b(psi), c (x) b(psi)]`` (N, (q+1) n_f), float32.

        The definition :meth:`__call__` interpolates (the tests compare them).
        """
        b = fourier.basis(phase, self.n_fourier, dtype=np.float32)
        c = np.asarray(coeffs, dtype=np.float32)
        n = len(b)
        feats = np.empty((n, self.n_components + 1, self.n_fourier), np.float32)
        feats[:, 0] = b
        np.multiply(c[:, :, None], b[:, None, :], out=feats[:, 1:])
        return feats.reshape(n, -1) @ self.weights


class SurfacePlacer:
    """Limbs' surface points in camera coordinates, and whether each faces the camera.

    The bones' linear maps are rotations, so for a point ``p = A p_l + o``
    with normal ``n = A n_l`` the facing test ``n . p < 0`` is
    ``n_l . p_l + n_l . (A^T o) < 0``: three numbers per limb and particle
    instead of placing every normal. With ``A = R G`` and ``o = R o_w + t``,
    ``A^T o = G^T (o_w - c)`` for the camera centre ``c = -R^T t``.

    Each limb's points are one GEMM of its local points, extended by a 1,
    against the columns of ``[A | o]``: the translation costs no extra pass
    over the points, nor do the intrinsics ``K`` when given. The constant
    parts are prepared once, for every block of every frame.

    Parameters
    ----------
    slots : ndarray of int, shape (L,)
        Slot in a :class:`PoseBatch`'s joints of each limb's joint.
    local_points, local_normals : ndarray, shape (L, S, 3)
        In the joints' rest frames (file axes).
    R, t : ndarray
        World-to-camera rotation (3, 3) and translation (3,).
    K : ndarray, shape (3, 3), optional
        Intrinsics: the points come out as ``K p``, i.e.
        ``(f_x x + c_x z, f_y y + c_y z, z)``, whose pixels are two divisions
        by z (:func:`~cyclic_motion.tracking.kernels.surface_samples`).
    dtype : numpy dtype
        Of the poses to be placed (the kinematics' float32).
    """

    def __init__(self, slots, local_points, local_normals, R, t, K=None, dtype=np.float32):
        dt = np.dtype(dtype)
        self.slots = np.asarray(slots)
        L, S, _ = local_points.shape
        self.n_points = S
        R = np.asarray(R, dtype=np.float64)
        t = np.asarray(t, dtype=np.float64)
        KR, Kt = (R, t) if K is None else (np.asarray(K, np.float64) @ R, np.asarray(K, np.float64) @ t)
        self.KR, self.Kt = KR.astype(dt), Kt.astype(dt)[:, None]
        self.centre = (-R.T @ t).astype(dt)[:, None]
        ones = np.ones((L, S, 1), dtype=dt)
        self.lp = np.concatenate([np.asarray(local_points, dtype=dt), ones], axis=2)              # (L, S, 4)
        ln = np.asarray(local_normals, dtype=dt)
        self.ln = np.concatenate([ln, (ln * self.lp[..., :3]).sum(axis=2, keepdims=True)], axis=2)  # (L, S, 4)

    def place(self, pose):
        """Every limb's points and facing flags.

        Parameters
        ----------
        pose : PoseBatch

        Returns
        -------
        points : ndarray, shape (L, S, 3, N)
            Camera coordinates, or ``K`` times them.
        facing : ndarray of bool, shape (L, S, N)
        """
        dt = pose.linear.dtype
        L, S, N = len(self.slots), self.n_points, pose.n_poses
        points = np.empty((L, S, 3, N), dtype=dt)
        facing = np.empty((L, S, N), dtype=bool)
        cols = np.empty((4, 3, N), dtype=dt)    # rows: columns of K A, then K o
        back = np.empty((4, N), dtype=dt)       # A^T o, then 1
        back[3] = 1.0
        for i, k in enumerate(self.slots):
            G, o = pose.linear[k], pose.origin[k]                        # (3, 3, N), (3, N)
            np.einsum("ij,jcn->cin", self.KR, G, out=cols[:3])
            np.matmul(self.KR, o, out=cols[3])
            cols[3] += self.Kt
            np.matmul(self.lp[i], cols.reshape(4, 3 * N), out=points[i].reshape(S, 3 * N))
            np.einsum("rcn,rn->cn", G, o - self.centre, out=back[:3])
            np.less(self.ln[i] @ back, 0, out=facing[i])
        return points, facing


def place_facing(pose, slots, local_points, local_normals, R, t, K=None):
    """Every limb's surface points and facing flags at once (:meth:`SurfacePlacer.place`).

    Parameters
    ----------
    pose : PoseBatch
    slots : ndarray of int, shape (L,)
    local_points, local_normals : ndarray, shape (L, S, 3)
    R, t : ndarray
        World-to-camera rotation (3, 3) and translation (3,).
    K : ndarray, shape (3, 3), optional
        As for :class:`SurfacePlacer`.

    Returns
    -------
    points : ndarray, shape (L, S, 3, N), float32
        Camera coordinates, or ``K`` times them.
    facing : ndarray of bool, shape (L, S, N)
    """
    return SurfacePlacer(slots, local_points, local_normals, R, t, K, pose.linear.dtype).place(pose)
