"""The image likelihood of paper eqs. (4)-(5), vectorised over particles.

For limb j and particle i the n_s surface samples are placed twice: with the
particle's previous pose (read in I_{t-1}) and with its current pose (read in
I_t). Because a particle's previous pose is the pose it was sampled with one
frame earlier, the I_{t-1} readings are the ones taken then: the filter keeps
them with the particle (permuted on resampling), so each frame places and
samples the body once.

    E_j   = sum over points visible in both poses of (I_t(x) - I_{t-1}(x'))^2
    p_j   = q_j / (sqrt(2 pi) sigma(a_j)) exp(-E_j / (2 sigma(a_j)^2 n_j)) + (1 - q_j) p_occ
    log p = sum_j log p_j

with n_j the number of points visible in both poses (the paper's n_s; points
facing away from the camera or outside the image do not count),
``sigma(a) = sigma_0 (1 + slope (1 - cos a))`` growing as the limb axis turns
out of the image plane (a the angle between the axis and the image plane, seen
from the limb's centre), ``q = cos a`` for a visible limb and 0 for an occluded
one. A limb is occluded when most of the points :data:`OCCLUSION_TESTS` on its
axis (by default its midpoint only: the test costs L^2 N per point) project
inside the image-plane footprint of another limb whose axis is nearer the
camera there (limbs sharing a joint excepted: they meet at their
ends by construction; and a limb less than half as wide as another is not
taken to hide it: an arm across the torso leaves most of the torso in view).

Arrays are N-last: (L, S, N) for points, (L, N) per limb, (N,) per particle.
"""

import math

import cv2
import numpy as np

from .kernels import limb_log_likelihood, occluded_limbs, pixels

#: Points along each limb axis tested for occlusion (fractions of its length).
OCCLUSION_TESTS = (0.5,)
#: Limb-name pairs that share a joint (never occlude each other in the test).
ADJACENT = (("torso", "head"), ("upper_arm", "lower_arm"), ("thigh", "shin"), ("shin", "foot"))


def adjacency(names):
    """bool (L, L): limbs that share a joint, from the names of :data:`~cyclic_motion.core.body.LIMB_SPECS`."""
    L = len(names)
    adj = np.eye(L, dtype=bool)
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            sa, sb = a.split("_", 1), b.split("_", 1)
            side_a, part_a = (sa[0], sa[1]) if len(sa) == 2 and sa[0] in ("left", "right") else ("", a)
            side_b, part_b = (sb[0], sb[1]) if len(sb) == 2 and sb[0] in ("left", "right") else ("", b)
            if (part_a, part_b) in ADJACENT or (part_b, part_a) in ADJACENT:
                adj[i, j] = adj[j, i] = side_a == side_b or not side_a or not side_b
    return adj


def project(K, P):
    """Pixels of N-last camera points: P (..., 3, N) -> u, v, z each (..., N).

    ``u = (f_x x) / z + c_x`` is evaluated as ``(f_x x) (1 / z) + c_x`` in the
    dtype of P, in place (the temporaries of the tracker's per-point arrays
    are megabytes).
    """
    x, y, z = P[..., 0, :], P[..., 1, :], P[..., 2, :]
    if P.dtype == np.float32 and P.ndim >= 2 and P.flags.c_contiguous:
        # The tracker's case: compiled (kernels.pixels), the same float32 operations in one pass.
        flat = P.reshape((-1,) + P.shape[-2:])
        u, v = np.empty(flat[:, 0].shape, np.float32), np.empty(flat[:, 0].shape, np.float32)
        pixels(flat, np.float32(K[0, 0]), np.float32(K[0, 2]), np.float32(K[1, 1]), np.float32(K[1, 2]), u, v)
        return u.reshape(z.shape), v.reshape(z.shape), z
    with np.errstate(divide="ignore", invalid="ignore"):
        iz = 1.0 / z
    out = []
    for c, f, k in ((x, K[0, 0], K[0, 2]), (y, K[1, 1], K[1, 2])):
        w = np.multiply(np.float32(f), c)
        w *= iz
        w += np.float32(k)
        out.append(w)
    return out[0], out[1], z


def _count(mask):
    """Number of True entries of a bool mask (..., S, N) along S, shape (..., N).

    Summed as bytes into the narrowest unsigned type that holds S: ~7x faster
    than ``mask.sum(axis=1)``, which converts every entry to int64 first.
    """
    mask = np.asarray(mask, dtype=bool)
    S = mask.shape[-2]
    dtype = np.uint8 if S <= np.iinfo(np.uint8).max else np.uint16 if S <= np.iinfo(np.uint16).max else np.int64
    return mask.view(np.uint8).sum(axis=-2, dtype=dtype)


def _map(a, rows):
    """``a`` as a (rows, W) float32 map for :func:`cv2.remap`, a view of it when possible.

    remap takes rows at any stride as long as each row is contiguous, so the
    u, v views of N-last (..., 3, N) points need no copy (a third of the
    cost of sampling the tracker's points was copying them).
    """
    a = np.asarray(a, dtype=np.float32).reshape(rows, -1)
    return a if a.strides[1] == a.itemsize and a.strides[0] > 0 else np.ascontiguousarray(a)


def bilinear(image, u, v, outside=None, out=None):
    """Bilinear samples of ``image`` at (u, v) of any shape, via :func:`cv2.remap`.

    Parameters
    ----------
    image : ndarray, shape (H, W), float32
    u, v : ndarray
        Pixel coordinates, the same shape.
    outside : float, optional
        The value of a sample any of whose four pixels lies outside the
        image (NaN marks them); by default the edge pixels are repeated.
    out : ndarray, float32, shape of ``u``, optional
        Written in place (it may be a strided view, e.g. a block's columns
        of a larger array, as long as its last axis is contiguous).

    Returns
    -------
    ndarray, float32, shape of ``u``
    """
    shape = u.shape
    n = u.size
    border = ({"borderMode": cv2.BORDER_REPLICATE} if outside is None
              else {"borderMode": cv2.BORDER_CONSTANT, "borderValue": float(outside)})
    limit = 32767  # remap wants maps smaller than SHRT_MAX in both dimensions
    if u.ndim >= 2 and shape[-1] < limit and n // shape[-1] < limit:
        rows = n // shape[-1]
        dst = None if out is None else out.reshape(rows, -1)
        if dst is not None and not np.may_share_memory(dst, out):   # reshape had to copy
            dst = None
        res = cv2.remap(image, _map(u, rows), _map(v, rows), cv2.INTER_LINEAR, dst=dst, **border)
        if out is None:
            return res.reshape(shape)
        if res is not dst:
            out[...] = res.reshape(shape)
        return out
    # Otherwise fold the flat points into rows of a fixed width.
    width = 4096
    rows = -(-n // width)
    mu = np.zeros(rows * width, np.float32)
    mv = np.zeros(rows * width, np.float32)
    mu[:n] = u.ravel()
    mv[:n] = v.ravel()
    res = cv2.remap(image, mu.reshape(rows, width), mv.reshape(rows, width), cv2.INTER_LINEAR, **border)
    res = res.ravel()[:n].reshape(shape)
    if out is None:
        return res
    out[...] = res
    return out


class ImageLikelihood:
    """Eqs. (4)-(5) with occlusion and an obliqueness-dependent sigma.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
        Intrinsics at the working (pyramid) resolution.
    size : tuple of int
        (width, height) of the working images.
    radii : ndarray, shape (L, 2)
        Mean lateral radius of each limb at its start and end, metres.
    adjacent : ndarray of bool, shape (L, L)
        Pairs excluded from the occlusion test (:func:`adjacency`).
    sigma0 : float
        Intensity noise of a limb seen face-on (intensities in [0, 1]); see
        :func:`calibrate_sigma`.
    sigma_slope : float
        ``sigma(a) = sigma0 (1 + sigma_slope (1 - cos a))``.
    p_occluded : float, optional
        Density of an occluded limb; default that of a face-on limb whose RMS
        residual is 2 sigma0 (``exp(-2) / (sqrt(2 pi) sigma0)``), i.e. hiding a
        limb is worse than a typical match and better than a bad one.
    min_points : int
        A limb with fewer points visible in both poses counts as occluded.
    """

    def __init__(self, K, size, radii, adjacent, sigma0, sigma_slope=1.0, p_occluded=None, min_points=3):
        self.K = np.asarray(K, dtype=np.float64)
        self.size = tuple(int(v) for v in size)
        self.radii = np.asarray(radii, dtype=np.float32)
        self.adjacent = np.asarray(adjacent, dtype=bool)
        # can_hide[j, k]: limb k may hide limb j. Not a neighbour on the chain, and
        # not much narrower: an arm across the torso leaves most of the torso in view.
        width = self.radii.mean(axis=1)
        self.can_hide = ~self.adjacent & (width[None, :] >= 0.5 * width[:, None])
        self.pairs = np.nonzero(self.can_hide)
        self.sigma0 = float(sigma0)
        self.sigma_slope = float(sigma_slope)
        if p_occluded is None:
            p_occluded = math.exp(-2.0) / (math.sqrt(2 * math.pi) * self.sigma0)
        self.log_p_occluded = math.log(p_occluded)
        self.min_points = int(min_points)

    def sample(self, image, points, facing, projected=None, out=None):
        """Read ``image`` at the projected surface points.

        Parameters
        ----------
        image : ndarray, shape (H, W), float32
            Non-negative (the frames are in [0, 1]).
        points : ndarray, shape (L, S, 3, N), or None
            Camera coordinates (unused, may be None, with ``projected``).
        facing : ndarray of bool, shape (L, S, N)
            Points whose normal faces the camera
            (:func:`~cyclic_motion.tracking.pose_batch.place_facing`).
        projected : tuple of ndarray, shape (L, S, N) each, optional
            ``project(self.K, points)`` if the caller has it already.
        out : tuple of ndarray, optional
            ``(values, visible)`` to write into (e.g. a block's columns of the
            frame's arrays).

        Returns
        -------
        values : ndarray, shape (L, S, N), float32
            0 where not inside the image.
        visible : ndarray of bool, shape (L, S, N)
            In front of the camera, inside the image (all four pixels of the
            bilinear sample) and facing it.
        """
        u, v, z = project(self.K, points) if projected is None else projected
        # Samples off the image come back NaN: one test instead of four bounds.
        values = bilinear(image, u, v, outside=np.nan, out=None if out is None else out[0])
        visible = np.empty(values.shape, bool) if out is None else out[1]
        np.equal(values, values, out=visible)
        np.fmax(values, 0, out=values)     # NaN -> 0 (finite for the masked products downstream)
        visible &= facing
        visible &= z > 1e-3
        return values, visible

    def cos_alpha(self, axes):
        """cos of the angle between each limb axis and the image plane, shape (L, N).

        Parameters
        ----------
        axes : ndarray, shape (L, 2, 3, N)
            Axis start and end, camera coordinates.
        """
        d = axes[:, 1] - axes[:, 0]
        mid = 0.5 * (axes[:, 0] + axes[:, 1])
        sin = np.abs((d * mid).sum(axis=1)) / np.maximum(np.linalg.norm(d, axis=1) * np.linalg.norm(mid, axis=1), 1e-9)
        return np.sqrt(np.clip(1.0 - sin**2, 0.0, 1.0))

    def occluded(self, axes, projected=None):
        """Limbs hidden behind other limbs, by depth order of their axes.

        Parameters
        ----------
        axes : ndarray, shape (L, 2, 3, N)
        projected : tuple of ndarray, shape (L, 2, N) each, optional
            ``project(self.K, axes)`` if the caller has it already.

        Returns
        -------
        ndarray of bool, shape (L, N)
        """
        u, v, z = project(self.K, axes) if projected is None else projected   # (L, 2, N)
        K = self.K.astype(np.float32)
        out = np.empty(u[:, 0].shape, dtype=bool)
        # z is a view of the axes (a stride of 3 rows): contiguous, the kernel's particle loop vectorises.
        occluded_limbs(axes, u, v, np.ascontiguousarray(z), K[0, 0], K[1, 1], K[0, 2], K[1, 2], self.radii,
                       self.pairs[0], self.pairs[1], np.asarray(OCCLUSION_TESTS, dtype=np.float32), out)
        return out

    def log_likelihood(self, now, now_visible, prev, prev_visible, axes, projected_axes=None, residual=None):
        """Log of eq. (5) per particle.

        Parameters
        ----------
        now, prev : ndarray, shape (L, S, N)
            Samples of I_t at the current pose and of I_{t-1} at the previous pose.
        now_visible, prev_visible : ndarray of bool, shape (L, S, N)
        axes : ndarray, shape (L, 2, 3, N)
            Current limb axes, camera coordinates.
        projected_axes : tuple of ndarray, shape (L, 2, N) each, optional
            ``project(self.K, axes)`` if the caller has it already.
        residual : tuple of ndarray, shape (L, N) each, optional
            ``self.residual(now, now_visible, prev, prev_visible)`` if the
            caller has it already (:func:`~cyclic_motion.tracking.kernels.surface_samples`);
            ``prev`` and ``prev_visible`` are then unused.

        Returns
        -------
        loglik : ndarray, shape (N,)
        occluded : ndarray of bool, shape (L, N)
            Limbs that counted as occluded (by depth order or too few points).
        """
        mse, n = self.residual(now, now_visible, prev, prev_visible) if residual is None else residual
        axes = np.ascontiguousarray(axes, dtype=np.float32)
        hidden = self.occluded(axes, projected_axes)
        loglik = np.empty(axes.shape[-1])
        occluded = np.empty(hidden.shape, dtype=bool)
        limb_log_likelihood(axes, np.ascontiguousarray(mse, dtype=np.float64), np.ascontiguousarray(n), hidden,
                            np.float32(self.sigma0), np.float32(self.sigma_slope), self.log_p_occluded,
                            self.min_points, loglik, occluded)
        return loglik, occluded

    def log_likelihood_reference(self, now, now_visible, prev, prev_visible, axes, projected_axes=None,
                                 residual=None):
        """:meth:`log_likelihood` as numpy passes: the definition the compiled pass is tested against."""
        mse, n = self.residual(now, now_visible, prev, prev_visible) if residual is None else residual
        cos_a = self.cos_alpha(axes)
        sigma = self.sigma0 * (1.0 + self.sigma_slope * (1.0 - cos_a))
        occluded = self.occluded(axes, projected_axes) | (n < self.min_points)
        with np.errstate(divide="ignore"):
            visible_term = np.log(cos_a) - np.log(math.sqrt(2 * math.pi) * sigma) - mse / (2 * sigma**2)
            hidden_term = np.log1p(-cos_a) + self.log_p_occluded
        per_limb = np.where(occluded, self.log_p_occluded, np.logaddexp(visible_term, hidden_term))
        return per_limb.sum(axis=0), occluded

    @staticmethod
    def residual(now, now_visible, prev, prev_visible):
        """Mean squared difference over the points visible in both, per limb.

        Parameters
        ----------
        now, prev : ndarray, shape (..., S, N)
            ``prev`` may be (..., S, 1) (one reference for every particle).
        now_visible, prev_visible : ndarray of bool, shapes as ``now``, ``prev``

        Returns
        -------
        mse : ndarray, shape (..., N), float64
        n : ndarray of unsigned int, shape (..., N)
            Points visible in both.
        """
        both = now_visible & prev_visible
        n = _count(both)
        # Masking by a product, not np.where: the same numbers (the samples are
        # finite) at a fraction of the cost on these random masks. The counts
        # divide as float64, the type the quotient always had.
        diff = (now - prev) * both
        mse = np.einsum("...sn,...sn->...n", diff, diff) / np.maximum(n, 1, dtype=np.float64)
        return mse, n


def calibrate_sigma(now, now_visible, prev, prev_visible):
    """sigma_0 from residuals of the initial state between the first two frames.

    The RMS of the frame-to-frame intensity differences of the initial pose's
    visible points (median over limbs, so that one badly placed limb does not
    set it): the noise level the image model actually shows at a good pose,
    which includes rendering, compression and model mismatch, and no truth.

    Parameters
    ----------
    now, prev : ndarray, shape (L, S) or (L, S, N)
    now_visible, prev_visible : ndarray of bool, same shape

    Returns
    -------
    float
    """
    d2 = ((now - prev) ** 2).reshape(len(now), -1)
    # Limbs with no visible point (outside the picture, at its border) do not vote; nor do points whose
    # image value is missing.
    both = (now_visible & prev_visible).reshape(d2.shape) & np.isfinite(d2)
    d2 = np.where(both, d2, 0.0)
    seen = both.sum(axis=1)
    per_limb = d2.sum(axis=1)[seen > 0] / seen[seen > 0]
    return float(max(np.sqrt(np.median(per_limb)) if per_limb.size else 0.05, 0.01))
