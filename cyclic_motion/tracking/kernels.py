"""Compiled per-point loops of the filter's weighing (numba, no GIL).

The weighing of a block of particles is element-wise work on millions of
surface points per frame. As numpy passes it was some thirty calls of 3-9 µs
each per block: most of the time was Python and temporaries, and the Python
part held the GIL, so the second core gained almost nothing (measured: 0.121
against 0.113 s per frame with one and two threads). These loops do the same
arithmetic in one pass per limb, without the GIL, on the filter's block
threads.

:func:`surface_samples` places every limb's surface points with the camera's
``K`` folded in, tests which face the camera, projects them, reads the frame
bilinearly at the visible ones (exact weights, where :func:`cv2.remap` rounds
them to 1/32 pixel: OpenCV has no call that samples, compares and sums in one
pass), compares with the previous frame's samples, and sums the silhouette's
body side on the way. The numpy functions it
stands for (:meth:`.pose_batch.SurfacePlacer.place`,
:meth:`.likelihood.ImageLikelihood.sample` and ``residual``,
:meth:`.terms.silhouette.SilhouetteTerm.body_cost`,
:meth:`.geometry.BodyGeometry.heights`) stay as the readable definition for
analysis on a few poses; the tests compare the two.

:func:`rim_extremes` places the feet's and the head's rims (the extreme
points of the rendered limbs, which the surface samples stop short of) for
the ground term, the feet row and the head row. These two run a block's
particles in tiles (:data:`SURFACE_TILE`) whose arrays stay in the
first-level cache; each particle's sums keep their order, so the tiles change
no number.

:func:`pose_chain` is the forward kinematics of
:class:`~cyclic_motion.core.kinematics.Kinematics` (its numpy loop's arithmetic, bit for bit),
one pass per joint instead of some twenty numpy calls per tree level.

:func:`outline_distances` (the silhouette's outline side) and
:func:`occluded_limbs` (the likelihood's occlusion test) are the only
implementations of theirs: loops with the particles innermost, which
vectorise.

:func:`difference_shadow` is the foreground's per-pixel tests (the
difference from the background, the shadow colour) in one pass over a frame,
:func:`table_angles` the model's angles from a phase table; each does its
numpy definition's float32 operations in order (the same numbers).
"""

import numba
import numpy as np

_jit = numba.njit(nogil=True, cache=True, error_model="numpy")

#: Particles per tile of :func:`surface_samples` and :func:`rim_extremes` (their per-tile arrays stay in
#: the first-level cache).
SURFACE_TILE = RIM_TILE = 256


@_jit
def _bilinear_clamped_flat(flat, h, w, u, v):
    """Bilinear sample of the (h, w) image whose flat buffer is ``flat`` at (u, v), the edge pixels repeated outside.

    As cv2.BORDER_REPLICATE. Unsigned indices: numba's negative-index fix-up is spared on each read.
    """
    u = min(max(u, np.float32(0)), np.float32(w - 1))
    v = min(max(v, np.float32(0)), np.float32(h - 1))
    x0, y0 = np.uintp(int(u)), np.uintp(int(v))
    x1, y1 = min(x0 + np.uintp(1), np.uintp(w - 1)), min(y0 + np.uintp(1), np.uintp(h - 1))
    fx, fy = u - np.float32(x0), v - np.float32(y0)
    r0, r1 = y0 * np.uintp(w), y1 * np.uintp(w)
    top = flat[r0 + x0] + fx * (flat[r0 + x1] - flat[r0 + x0])
    return top + fy * (flat[r1 + x0] + fx * (flat[r1 + x1] - flat[r1 + x0]) - top)


@_jit
def _bilinear_flat(flat, w, u, v):
    """:func:`_bilinear_clamped_flat` where the four pixels are inside (0 <= u < W - 1, 0 <= v < H - 1): no clamps.

    ``w``: the row length, unsigned.
    """
    x0, y0 = int(u), int(v)
    fx, fy = u - np.float32(x0), v - np.float32(y0)
    p = np.uintp(y0) * w + np.uintp(x0)
    a, b = flat[p], flat[p + np.uintp(1)]
    c, d = flat[p + w], flat[p + w + np.uintp(1)]
    top = a + fx * (b - a)
    return top + fy * (c + fx * (d - c) - top)


@_jit
def pose_chain(linear, origin, cos, sin, slots, parents, n_axes, axes, rows, offsets):
    """Forward kinematics of the joints below the root, in place (:meth:`.core.kinematics.Kinematics.chain`).

    The numpy loop's arithmetic, operation for operation (the results are
    bit-identical): a joint's head is its parent's head plus the parent's
    columns times the offset, added in column order; its linear map is the
    parent's, each channel turning two columns, ``(m_j, m_k) <- (m_j c + m_k
    s, m_k c - m_j s)`` for the axis' pair (j, k) = (1, 2), (2, 0), (0, 1).
    Here every joint is one pass over the particles instead of some twenty
    numpy calls of a few microseconds per level.

    Parameters
    ----------
    linear : ndarray, shape (K, 3, 3, N)
        Slot 0 given; the chain's slots written.
    origin : ndarray, shape (K, 3, N)
        Likewise.
    cos, sin : ndarray, shape (R, N)
        Of the channels' angles (:meth:`~.core.kinematics.Kinematics.prepare`).
    slots, parents, n_axes, axes, rows, offsets
        The chain (:meth:`~.core.kinematics.Kinematics.chain`).
    """
    n = linear.shape[-1]
    for g in range(slots.shape[0]):
        k, p = slots[g], parents[g]
        d0, d1, d2 = offsets[g, 0], offsets[g, 1], offsets[g, 2]
        for r in range(3):
            for i in range(n):
                origin[k, r, i] = origin[p, r, i] + linear[p, r, 0, i] * d0 + linear[p, r, 1, i] * d1 \
                    + linear[p, r, 2, i] * d2
            for c in range(3):
                for i in range(n):
                    linear[k, r, c, i] = linear[p, r, c, i]
        for q in range(n_axes[g]):
            a, row = axes[g, q], rows[g, q]
            j, m = (1, 2) if a == 0 else (2, 0) if a == 1 else (0, 1)
            for r in range(3):
                for i in range(n):
                    c, s = cos[row, i], sin[row, i]
                    mj, mk = linear[k, r, j, i], linear[k, r, m, i]
                    linear[k, r, j, i] = mj * c + mk * s
                    linear[k, r, m, i] = mk * c - mj * s


@_jit
def sincos(angles, cos, sin):
    """Cosines and sines of float32 angles (R, N), written into ``cos`` and ``sin`` (the kinematics' tables).

    Cephes' ``sinf``/``cosf``: the angle reduced by multiples of pi/2 (pi/2 in
    three parts, exact products for the joint angles' range), minimax
    polynomials on [-pi/4, pi/4], the quadrant's swap and signs as selects.
    Within 1e-7 of the exact values for |angle| < 10^3 (numpy's float32 calls:
    7e-8); one loop over both, where numpy makes a pass for each.
    """
    two_over_pi = np.float32(0.6366197723675814)
    d1, d2, d3 = np.float32(1.5703125), np.float32(4.837512969970703125e-4), np.float32(7.54978995489188216e-8)
    s1, s2, s3 = np.float32(-1.6666654611e-1), np.float32(8.3321608736e-3), np.float32(-1.9515295891e-4)
    c1, c2, c3 = np.float32(4.166664568298827e-2), np.float32(-1.388731625493765e-3), np.float32(2.443315711809948e-5)
    half, one = np.float32(0.5), np.float32(1)
    for r in range(angles.shape[0]):
        a, co, si = angles[r], cos[r], sin[r]
        for i in range(a.shape[0]):
            x = a[i]
            j = np.floor(x * two_over_pi + half)
            y = ((x - j * d1) - j * d2) - j * d3
            z = y * y
            sp = y + y * z * (s1 + z * (s2 + z * s3))
            cp = one - half * z + z * z * (c1 + z * (c2 + z * c3))
            q = np.int32(j) & 3
            swap = (q & 1) == 1
            sv = cp if swap else sp
            cv = sp if swap else cp
            si[i] = -sv if (q & 2) == 2 else sv
            co[i] = -cv if ((q + 1) & 2) == 2 else cv


@_jit
def _camera_maps(linear, origin, k, KR, Kt, M, start, count):
    """Fill M[:, :count] (12, >= count) with ``K R A`` (column-major 3 x 3) and ``K R o + K t`` of bone slot
    ``k``'s poses ``start`` to ``start + count``."""
    for j in range(count):
        i = start + j
        for r in range(3):
            for c in range(3):
                M[3 * c + r, j] = KR[r, 0] * linear[k, 0, c, i] + KR[r, 1] * linear[k, 1, c, i] \
                    + KR[r, 2] * linear[k, 2, c, i]
            M[9 + r, j] = KR[r, 0] * origin[k, 0, i] + KR[r, 1] * origin[k, 1, i] \
                + KR[r, 2] * origin[k, 2, i] + Kt[r]


@_jit
def rim_extremes(linear, origin, slots, points, KR, Kt, up, low, row, top):
    """The lowest height and the lowest and highest image rows over points fixed in bones (the rims).

    Parameters
    ----------
    linear, origin, KR, Kt
        As :func:`surface_samples`.
    slots : ndarray of int, shape (F,)
        Slot in ``linear`` of each group's joint.
    points : ndarray, shape (F, P, 3), float32
        Offsets in the joints' rest frames (:meth:`~cyclic_motion.core.body.BodyModel.rings`).
    up : ndarray, shape (3,), float32
        Height direction for ``K p`` (world Z is ``up . K p`` plus a constant).
    low : ndarray, shape (n,), float64
        Written: the least ``up . K p`` over the points.
    row : ndarray, shape (n,), float64
        Written: the largest image row v over the points (the lowest in the image).
    top : ndarray, shape (n,), float64
        Written: the smallest image row v over the points (the highest in the image).
    """
    n = linear.shape[-1]
    # In tiles of RIM_TILE particles (their maps stay in the first-level cache, as in surface_samples).
    T = min(RIM_TILE, n)
    M = np.empty((12, T), np.float32)
    # float32 accumulators: the particle loop vectorises (with the float64 outputs in it, it did not).
    acc = np.empty((3, T), np.float32)
    for a in range(0, n, T):
        m = min(T, n - a)
        acc[0] = np.inf
        acc[1] = -np.inf
        acc[2] = np.inf
        for f in range(points.shape[0]):
            _camera_maps(linear, origin, slots[f], KR, Kt, M, a, m)
            for q in range(points.shape[1]):
                px, py, pz = points[f, q, 0], points[f, q, 1], points[f, q, 2]
                for j in range(m):
                    X = M[0, j] * px + M[3, j] * py + M[6, j] * pz + M[9, j]
                    Y = M[1, j] * px + M[4, j] * py + M[7, j] * pz + M[10, j]
                    Z = M[2, j] * px + M[5, j] * py + M[8, j] * pz + M[11, j]
                    hgt = up[0] * X + up[1] * Y + up[2] * Z
                    r = Y / Z
                    a0, a1, a2 = acc[0, j], acc[1, j], acc[2, j]
                    # Python's min and max (the first unless the second is strictly beyond it) written
                    # as selects: with the builtins the loop ran at half the speed.
                    acc[0, j] = hgt if hgt < a0 else a0
                    acc[1, j] = r if r > a1 else a1
                    acc[2, j] = r if r < a2 else a2
        low[a:a + m] = acc[0, :m]
        row[a:a + m] = acc[1, :m]
        top[a:a + m] = acc[2, :m]


@_jit
def surface_samples(linear, origin, slots, lp, ln, n_used, KR, Kt, centre, image, values, visible, start,
                    prev_values, prev_visible, cols, sq_sum, counts,
                    dist, cap, stride, body, inv_s2):
    """Place, test, project and sample every limb's surface points of a block of particles.

    Parameters
    ----------
    linear : ndarray, shape (J, 3, 3, n), float32
        The bones' linear maps (world) of the block's poses (:class:`~cyclic_motion.core.kinematics.PoseBatch`).
    origin : ndarray, shape (J, 3, n), float32
        The bones' origins (world).
    slots : ndarray of int, shape (L,)
        Slot in ``linear`` of each limb's joint.
    lp, ln : ndarray, shape (L, S, 4), float32
        Local points extended by 1, local normals extended by ``n . p``
        (:class:`~cyclic_motion.tracking.pose_batch.SurfacePlacer`).
    n_used : ndarray of int, shape (L,)
        Points of each limb in use, its first ``n_used[l]`` (at most S): the
        others are written as not visible and are not read.
    KR : ndarray, shape (3, 3), float32
        Intrinsics times the world-to-camera rotation.
    Kt : ndarray, shape (3,), float32
        Intrinsics times the world-to-camera translation.
    centre : ndarray, shape (3,), float32
        Camera centre, world.
    image : ndarray, shape (H, W), float32
        The frame; shape (0, 0) to skip sampling (prior-only).
    values : ndarray, shape (L, S, N_all), float32
        Written at columns ``start`` to ``start + n``: the frame at each
        visible point, 0 at the others.
    visible : ndarray of bool, shape (L, S, N_all)
        Written at the same columns: in front of the camera (z > 1 mm), inside
        the image (all four pixels of the bilinear sample) and facing the camera.
    start : int
        Column of ``values`` and ``visible`` of the block's first particle: the
        kernel writes into the whole frame's arrays, whose rows are contiguous
        (a block's column slice is not, and its stores did not vectorise:
        ~10 % of the kernel's time).
    prev_values, prev_visible : ndarray, shape (L, S, N_prev)
        The previous frame's samples; N_prev = 0 to skip the comparison.
    cols : ndarray of int, shape (n,)
        Column of ``prev_*`` of each particle (its parent's after a resampling).
    sq_sum : ndarray, shape (L, n), float64
        Written: sum of squared differences over the points visible in both.
    counts : ndarray of int, shape (L, n)
        Written: the number of those points.
    dist : ndarray, shape (H, W), float32
        Distance to the foreground; shape (0, 0) for none (no silhouette, or
        no foreground in the frame).
    cap : float
        Truncation of the distance, pixels.
    stride : int
        Every ``stride``-th point of a limb counts for the body side.
    body : ndarray, shape (n,), float64
        Written: sum of the squared truncated distances of the counted points.
    inv_s2 : ndarray, shape (n,), float32
        ``1 / S^2`` of each pose scaled by S about its root (its linear maps are
        S times a rotation; the facing test divides by it), or shape (0,) for
        unscaled poses.
    """
    L, S = lp.shape[0], lp.shape[1]
    n = linear.shape[-1]
    has_image = image.shape[0] > 0
    compare = prev_values.shape[-1] > 0
    has_dist = dist.shape[0] > 0
    scaled = inv_s2.shape[0] > 0
    h, w = image.shape
    flat, wu = image.ravel(), np.uintp(w)
    dflat = dist.ravel()
    dh, dw = dist.shape
    # The particles in tiles of SURFACE_TILE: a tile's maps and projections (~20 kB) stay in the first-level
    # cache across its points (a block's were ~75 kB per point). Each particle's sums still run over
    # the limbs, then the points, in order: the same numbers.
    T = min(SURFACE_TILE, n)
    M = np.empty((12, T), np.float32)      # rows: K A (column-major 3 x 3), then K o + K t
    B = np.empty((3, T), np.float32)       # A^T (o - c)
    U = np.empty(T, np.float32)
    V = np.empty(T, np.float32)
    Zs = np.empty(T, np.float32)
    body[:] = 0.0
    sq_sum[:] = 0.0
    counts[:] = 0
    if not (has_image or has_dist):
        return
    for limb in range(L):
        for s in range(n_used[limb], S):
            for i in range(start, start + n):
                visible[limb, s, i] = False
                values[limb, s, i] = np.float32(0)
    for limb in range(L):
        k = slots[limb]
        for a in range(0, n, T):
            m = min(T, n - a)
            _camera_maps(linear, origin, k, KR, Kt, M, a, m)
            for j in range(m):
                i = a + j
                for c in range(3):
                    B[c, j] = linear[k, 0, c, i] * (origin[k, 0, i] - centre[0]) \
                        + linear[k, 1, c, i] * (origin[k, 1, i] - centre[1]) \
                        + linear[k, 2, c, i] * (origin[k, 2, i] - centre[2])
                    if scaled:
                        B[c, j] *= inv_s2[i]
            for s in range(n_used[limb]):
                px, py, pz = lp[limb, s, 0], lp[limb, s, 1], lp[limb, s, 2]
                nx, ny, nz, nw = ln[limb, s, 0], ln[limb, s, 1], ln[limb, s, 2], ln[limb, s, 3]
                # Separate loops over the particles: the placement vectorises (the image reads do not).
                for j in range(m):
                    X = M[0, j] * px + M[3, j] * py + M[6, j] * pz + M[9, j]
                    Y = M[1, j] * px + M[4, j] * py + M[7, j] * pz + M[10, j]
                    Z = M[2, j] * px + M[5, j] * py + M[8, j] * pz + M[11, j]
                    U[j] = X / Z
                    V[j] = Y / Z
                    Zs[j] = Z
                if has_image:
                    vals = values[limb, s, start + a:start + a + m]
                    vis = visible[limb, s, start + a:start + a + m]
                    sq = sq_sum[limb, a:a + m]
                    cn = counts[limb, a:a + m]
                    # The visibility test over the particles first: it vectorises, the reads do not.
                    for j in range(m):
                        u, v = U[j], V[j]
                        vis[j] = (u >= 0) & (v >= 0) & (u < w - 1) & (v < h - 1) & (Zs[j] > np.float32(1e-3)) \
                            & (nx * B[0, j] + ny * B[1, j] + nz * B[2, j] + nw < 0)           # False for NaN
                    pvis = prev_visible[limb, s] if compare else visible[limb, s]
                    pval = prev_values[limb, s] if compare else values[limb, s]
                    for j in range(m):
                        # Only the visible points are read (about half face away).
                        if not vis[j]:
                            vals[j] = np.float32(0)
                            continue
                        val = _bilinear_flat(flat, wu, U[j], V[j])
                        vals[j] = val
                        if compare:
                            q = np.uintp(cols[a + j])
                            if pvis[q]:
                                d = val - pval[q]
                                sq[j] += d * d
                                cn[j] += 1
                if has_dist and s % stride == 0:
                    for j in range(m):
                        u, v = U[j], V[j]
                        d = min(_bilinear_clamped_flat(dflat, dh, dw, u, v), cap) if (u == u) & (v == v) else cap
                        body[a + j] += d * d


@_jit
def outline_distances(samples, au, av, az, radii, fx, cap):
    """Mean over outline samples of the squared distance outside the body, per particle.

    A sample's distance to limb l is its distance to the limb's projected
    axis segment less the projected radius there,
    ``|p - a - s d| - (r_0 + s (r_1 - r_0))`` with ``s`` the clipped segment
    parameter of the nearest point; the sample's distance is the least over
    limbs, clipped to [0, cap].

    Parameters
    ----------
    samples : ndarray, shape (2, K), float32
        Outline pixels (x, y).
    au, av, az : ndarray, shape (L, 2, n), float32
        Projected axis ends (pixels, depth).
    radii : ndarray, shape (L, 2), float32
        Metres.
    fx : float
        Focal length, pixels.
    cap : float

    Returns
    -------
    ndarray, shape (n,), float64
    """
    L, n = au.shape[0], au.shape[-1]
    K = samples.shape[1]
    zero, unit = np.float32(0), np.float32(1)
    best = np.full((K, n), np.inf, np.float32)
    ax, ay = np.empty(n, np.float32), np.empty(n, np.float32)
    dx, dy = np.empty(n, np.float32), np.empty(n, np.float32)
    inv, r0, dr = np.empty(n, np.float32), np.empty(n, np.float32), np.empty(n, np.float32)
    for limb in range(L):
        for i in range(n):
            ax[i], ay[i] = au[limb, 0, i], av[limb, 0, i]
            dx[i], dy[i] = au[limb, 1, i] - ax[i], av[limb, 1, i] - ay[i]
            inv[i] = unit / max(dx[i] * dx[i] + dy[i] * dy[i], np.float32(1e-6))
            r0[i] = fx * radii[limb, 0] / max(az[limb, 0, i], np.float32(1e-3))
            dr[i] = fx * radii[limb, 1] / max(az[limb, 1, i], np.float32(1e-3)) - r0[i]
        for k in range(K):
            x, y = samples[0, k], samples[1, k]
            b = best[k]
            for i in range(n):   # vectorises over the particles
                ex, ey = x - ax[i], y - ay[i]
                s = min(max((ex * dx[i] + ey * dy[i]) * inv[i], zero), unit)
                ex -= s * dx[i]
                ey -= s * dy[i]
                b[i] = min(b[i], np.sqrt(ex * ex + ey * ey) - (r0[i] + s * dr[i]))
    out = np.zeros(n)
    for k in range(K):
        for i in range(n):
            g = min(max(best[k, i], zero), cap)
            out[i] += g * g
    return out / K


@_jit
def occluded_limbs(axes, au, av, az, fx, fy, cx, cy, radii, hidden_limb, hider, tests, out):
    """Limbs hidden behind other limbs, by the depth order of their axes (:meth:`.likelihood.ImageLikelihood.occluded`).

    Point ``t`` of limb j's axis (``A + t (B - A)``, camera coordinates) is
    covered by limb k when its pixel lies within k's projected radius of k's
    projected axis segment, at a segment parameter in [0, 1] where k's axis is
    nearer the camera. Limb j is occluded when most of its test points are
    covered by some k.

    Parameters
    ----------
    axes : ndarray, shape (L, 2, 3, n), float32
        Axis start and end, camera coordinates.
    au, av, az : ndarray, shape (L, 2, n), float32
        Their pixels and depths.
    fx, fy, cx, cy : float32
        Focal lengths and principal point, pixels (``K[0, 0]``, ``K[1, 1]``, ``K[0, 2]``, ``K[1, 2]``).
    radii : ndarray, shape (L, 2), float32
        Lateral radii at the axis ends, metres.
    hidden_limb, hider : ndarray of int, shape (P,)
        The pairs (j, k) for which k may hide j.
    tests : ndarray, shape (T,), float32
        Fractions along the axis tested.
    out : ndarray of bool, shape (L, n)
        Written.
    """
    L, n = au.shape[0], au.shape[-1]
    T = tests.shape[0]
    covered = np.zeros((L, T, n), np.bool_)
    # The test points of limb j, placed once for all its pairs (the pairs come grouped by j).
    QU, QV, QZ = np.empty((T, n), np.float32), np.empty((T, n), np.float32), np.empty((T, n), np.float32)
    placed = -1
    for p in range(hidden_limb.shape[0]):
        j, k = hidden_limb[p], hider[p]
        r0, dr = radii[k, 0], radii[k, 1] - radii[k, 0]
        if j != placed:
            placed = j
            for a in range(T):
                t = tests[a]
                qu, qv, qz = QU[a], QV[a], QZ[a]
                for i in range(n):
                    x = axes[j, 0, 0, i] + t * (axes[j, 1, 0, i] - axes[j, 0, 0, i])
                    y = axes[j, 0, 1, i] + t * (axes[j, 1, 1, i] - axes[j, 0, 1, i])
                    qz[i] = axes[j, 0, 2, i] + t * (axes[j, 1, 2, i] - axes[j, 0, 2, i])
                    qu[i] = fx * x / qz[i] + cx
                    qv[i] = fy * y / qz[i] + cy
        for a in range(T):
            qu, qv, qz = QU[a], QV[a], QZ[a]
            hit = covered[j, a]
            for i in range(n):   # vectorises over the particles
                du, dv, dz = au[k, 1, i] - au[k, 0, i], av[k, 1, i] - av[k, 0, i], az[k, 1, i] - az[k, 0, i]
                pu, pv = qu[i] - au[k, 0, i], qv[i] - av[k, 0, i]
                s = (pu * du + pv * dv) / max(du * du + dv * dv, np.float32(1e-6))
                eu, ev = pu - s * du, pv - s * dv
                zk = az[k, 0, i] + s * dz
                rk = fx * (r0 + s * dr) / max(zk, np.float32(1e-3))
                hit[i] |= (eu * eu + ev * ev < rk * rk) & (s >= 0) & (s <= 1) & (zk < qz[i])
    for j in range(L):
        for i in range(n):
            c = 0
            for a in range(T):
                c += covered[j, a, i]
            out[j, i] = 2 * c > T



@_jit
def place_small(linear, origin, slots, local, translate, out):
    """Points fixed in bones, world coordinates, a few per group (:func:`~cyclic_motion.core.kinematics.place_points`).

    Its numpy arithmetic (the three columns times the offsets added in order,
    then the origin), bit for bit, without its temporaries.

    Parameters
    ----------
    linear : ndarray, shape (K, 3, 3, n)
    origin : ndarray, shape (K, 3, n)
    slots : ndarray of int, shape (G,)
    local : ndarray, shape (G, P, 3)
        Offsets in the joints' rest frames, the dtype of ``linear``.
    translate : bool
        Add the origins (points; False for directions).
    out : ndarray, shape (G, P, 3, n)
        Written.
    """
    n = linear.shape[-1]
    for g in range(slots.shape[0]):
        k = slots[g]
        for q in range(local.shape[1]):
            l0, l1, l2 = local[g, q, 0], local[g, q, 1], local[g, q, 2]
            for r in range(3):
                if translate:
                    for i in range(n):
                        out[g, q, r, i] = linear[k, r, 0, i] * l0 + linear[k, r, 1, i] * l1 \
                            + linear[k, r, 2, i] * l2 + origin[k, r, i]
                else:
                    for i in range(n):
                        out[g, q, r, i] = linear[k, r, 0, i] * l0 + linear[k, r, 1, i] * l1 \
                            + linear[k, r, 2, i] * l2


@_jit
def scale_about_root(linear, origin, root, scale):
    """Poses scaled by S about the root joint's head, in place: ``A <- S A``, ``o <- S (o - o_root) + o_root``.

    Parameters
    ----------
    linear : ndarray, shape (K, 3, 3, n)
    origin : ndarray, shape (K, 3, n)
    root : int
        Slot of the root.
    scale : ndarray, shape (n,), the dtype of ``linear``
    """
    K, n = linear.shape[0], linear.shape[-1]
    base = origin[root].copy()
    for k in range(K):
        for r in range(3):
            for c in range(3):
                for i in range(n):
                    linear[k, r, c, i] *= scale[i]
            for i in range(n):
                origin[k, r, i] = (origin[k, r, i] - base[r, i]) * scale[i] + base[r, i]


@_jit
def table_angles(table, phase, coeffs, out):
    """theta(psi; c) of N particles from a phase table: linear interpolation of ``table`` at psi, then c.

    ``table[g, k]`` holds the channels' curves of the mean (k = 0) and of
    component k at phase ``g / G`` (:class:`~.pose_batch.ModelAngles`); the
    angles are ``T_0(psi) + sum_k c_k T_k(psi)``, each ``T_k(psi)`` the linear
    interpolation between the two grid phases around psi. One particle costs
    (q + 1) m_s interpolations instead of the (q + 1) n_f m_s multiply-adds of
    the feature GEMM.

    Parameters
    ----------
    table : ndarray, shape (G + 1, q + 1, m_s), float32
        Row G repeats row 0 (the wrap).
    phase : ndarray, shape (N,), float64
        Any real value (period 1).
    coeffs : ndarray, shape (N, q)
    out : ndarray, shape (N, m_s), float32
        Written.
    """
    G = table.shape[0] - 1
    q, m = coeffs.shape[1], table.shape[2]
    for i in range(phase.shape[0]):
        x = (phase[i] - np.floor(phase[i])) * G
        g = min(int(x), G - 1)
        f = np.float32(x - g)
        lo, hi = np.float32(1) - f, f
        # Row views: the channel loops are then contiguous and vectorise.
        o, t0, t1 = out[i], table[g, 0], table[g + 1, 0]
        for c in range(m):
            o[c] = lo * t0[c] + hi * t1[c]
        for k in range(q):
            ck = np.float32(coeffs[i, k])
            a, b = ck * lo, ck * hi
            t0, t1 = table[g, k + 1], table[g + 1, k + 1]
            for c in range(m):
                o[c] += a * t0[c] + b * t1[c]


@_jit
def limb_log_likelihood(axes, mse, counts, hidden, sigma0, slope, log_p_occluded, min_points, out, occluded):
    """Log of eq. (5) per particle and the occlusion flags (:meth:`.likelihood.ImageLikelihood.log_likelihood`).

    The numpy definition in one pass over the limbs, in its types (float32
    for the obliqueness and sigma, float64 from the residual on), where numpy
    made some twenty passes over (L, n) arrays, a call each. The density is
    summed as ``log(cos a / (sqrt(2 pi) sigma) exp(-mse / (2 sigma^2)) + (1 - cos a) p_occ)``
    (numpy's ``logaddexp`` of the two logs where the first underflows), the
    limbs' p_j multiplied and their product's logarithm taken once (p_j is at
    most 1 / (sqrt(2 pi) sigma_0), so a product of L stays far inside float64;
    it is folded into the sum before it could underflow): the results agree
    with the definition's to ~10^-7 of the total, not bit for bit.

    Parameters
    ----------
    axes : ndarray, shape (L, 2, 3, n), float32
        Axis start and end, camera coordinates.
    mse : ndarray, shape (L, n), float64
    counts : ndarray of int, shape (L, n)
        Points visible in both frames.
    hidden : ndarray of bool, shape (L, n)
        Occluded by depth order (:func:`occluded_limbs`).
    sigma0, slope : float32
    log_p_occluded : float
    min_points : int
        Fewer points visible in both: occluded.
    out : ndarray, shape (n,), float64
        Written: the sum over limbs.
    occluded : ndarray of bool, shape (L, n)
        Written: ``hidden`` or too few points.
    """
    L, n = mse.shape
    p_occluded = np.exp(log_p_occluded)
    one, half, tiny = np.float32(1), np.float32(0.5), np.float32(1e-9)
    root2pi = np.float32(np.sqrt(2.0 * np.pi))
    two = np.float32(2)
    out[:] = 0.0
    prod = np.ones(n)
    cos_all = np.empty(n, np.float32)
    for j in range(L):
        # The obliqueness in a loop of its own: without the branches below it vectorises.
        for i in range(n):
            dx = axes[j, 1, 0, i] - axes[j, 0, 0, i]
            dy = axes[j, 1, 1, i] - axes[j, 0, 1, i]
            dz = axes[j, 1, 2, i] - axes[j, 0, 2, i]
            mx = half * (axes[j, 0, 0, i] + axes[j, 1, 0, i])
            my = half * (axes[j, 0, 1, i] + axes[j, 1, 1, i])
            mz = half * (axes[j, 0, 2, i] + axes[j, 1, 2, i])
            dot = abs(dx * mx + dy * my + dz * mz)
            norms = np.sqrt(dx * dx + dy * dy + dz * dz) * np.sqrt(mx * mx + my * my + mz * mz)
            sin = dot / max(norms, tiny)
            cos_all[i] = np.sqrt(min(max(one - sin * sin, np.float32(0)), one))
        for i in range(n):
            cos_a = cos_all[i]
            occ = hidden[j, i] or counts[j, i] < min_points
            occluded[j, i] = occ
            if occ:
                out[i] += log_p_occluded
                continue
            sigma = sigma0 * (one + slope * (one - cos_a))
            # p_j itself, multiplied into the particle's product (one logarithm per particle,
            # not per limb); the log-space form (numpy's) only where p_j underflows.
            quad = mse[j, i] / np.float64(two * sigma * sigma)
            scale = np.float64(cos_a / (root2pi * sigma))
            rest = np.float64(one - cos_a) * p_occluded
            p_j = scale * np.exp(-quad) + rest if quad < 700.0 else 0.0
            if p_j > 1e-280:
                prod[i] *= p_j
                if prod[i] < 1e-200:
                    out[i] += np.log(prod[i])
                    prod[i] = 1.0
            else:
                seen = np.log(scale) - quad
                unseen = np.log(rest)
                top = max(seen, unseen)
                out[i] += top + np.log1p(np.exp(min(seen, unseen) - top))
    for i in range(n):
        out[i] += np.log(prod[i])


@_jit
def difference_shadow(frame, background, threshold, shadows, darkening, distortion, differs, shadow):
    """The foreground's per-pixel tests in one pass (:meth:`.foreground.ForegroundModel.differs`).

    A pixel differs when its largest channel difference ``|I - B| / 255``
    exceeds ``threshold``; with ``shadows``, a differing pixel is
    shadow-coloured when its brightness along the background's colour, ``a =
    I . B / max(|B|^2, 1)``, lies in ``darkening`` and its colour distortion
    ``sqrt(max(|I|^2 - a^2 |B|^2, 0) / |B|^2) / max(a, 10^-3)`` is at most
    ``distortion``. numpy's float32 operations in their order
    (:meth:`~.foreground.ForegroundModel.difference` and
    :meth:`~.foreground.ForegroundModel.shadow` are the definition, and the
    tests compare them): the same booleans, in one pass where numpy made some
    twenty over the frame and the gathered foreground.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3), uint8
    background : ndarray, shape (H, W, 3), float32
    threshold : float32
    shadows : bool
    darkening : tuple of float32
        (lowest, highest) brightness of a shadow.
    distortion : float32
    differs, shadow : ndarray of bool, shape (H, W)
        Written (``shadow`` False where the pixel does not differ, and everywhere without ``shadows``).
    """
    H, W = differs.shape
    lo, hi = darkening
    scale, one, floor_a, zero = np.float32(255.0), np.float32(1.0), np.float32(1e-3), np.float32(0.0)
    for y in range(H):
        # The difference over a row first (it vectorises), then the shadow test at the pixels that differ.
        f, b, on = frame[y], background[y], differs[y]
        for x in range(W):
            d = max(max(abs(np.float32(f[x, 0]) - b[x, 0]), abs(np.float32(f[x, 1]) - b[x, 1])),
                    abs(np.float32(f[x, 2]) - b[x, 2])) / scale
            on[x] = d > threshold
        sh = shadow[y]
        for x in range(W):
            sh[x] = False
        if not shadows:
            continue
        for x in range(W):
            if not on[x]:
                continue
            i0, i1, i2 = np.float32(f[x, 0]), np.float32(f[x, 1]), np.float32(f[x, 2])
            b0, b1, b2 = b[x, 0], b[x, 1], b[x, 2]
            bb = max(b0 * b0 + b1 * b1 + b2 * b2, one)
            a = (i0 * b0 + i1 * b1 + i2 * b2) / bb
            dist = np.sqrt(max(i0 * i0 + i1 * i1 + i2 * i2 - a * a * bb, zero) / bb) / max(a, floor_a)
            sh[x] = (a >= lo) & (a <= hi) & (dist <= distortion)


@_jit
def lowest_samples(points, rows, lowest):
    """Each foot's lowest sample (:meth:`~cyclic_motion.core.foot_contact.FootContact.candidates`).

    np.argmin's choice (the first of equal heights, the first NaN if any) and
    the sample it picks, without the (2, S, N) view's strided reduction and
    the gathers' temporaries.

    Parameters
    ----------
    points : ndarray, shape (2 S, 3, N)
        The two feet's samples, foot by foot (heights in row 1, Y up).
    rows : ndarray of int, shape (2, N)
        Written: each foot's row of its lowest sample.
    lowest : ndarray, shape (2, N, 3), the dtype of ``points``
        Written: that sample.
    """
    S, n = points.shape[0] // 2, points.shape[-1]
    best = np.empty(n, points.dtype)
    for f in range(2):
        r = rows[f]
        base = f * S
        for i in range(n):
            best[i] = points[base, 1, i]
            r[i] = base
        for s in range(base + 1, base + S):
            for i in range(n):   # vectorises over the particles
                v = points[s, 1, i]
                take = (v < best[i]) | ((v != v) & (best[i] == best[i]))
                best[i] = v if take else best[i]
                r[i] = s if take else r[i]
        for i in range(n):
            for c in range(3):
                lowest[f, i, c] = points[r[i], c, i]


@_jit
def planted_step(rows, lowest, after, forward, clearance, out):
    """The root displacement that keeps the stance foot planted (:meth:`.FootContact.displacement_from`).

    Its numpy arithmetic in one pass: each foot's implied displacement, the
    candidate minus its sample now (float32, then float64, the vertical set
    to 0), its forward component ``d . forward`` (the sum in order; with the
    vertical 0 any order gives the same number), the feet more than
    ``clearance`` above the lower one excluded, the foot with the larger
    forward component (np.argmax: the first of equals, the first NaN).

    Parameters
    ----------
    rows : ndarray of int, shape (2, N)
    lowest : ndarray, shape (2, N, 3), float32
        The frame before's candidates (:func:`lowest_samples`).
    after : ndarray, shape (2 S, 3, N), float32
        The feet's samples now.
    forward : ndarray, shape (N, 3), float64
        The forward direction of each particle's root rotation now.
    clearance : float32
        :data:`~cyclic_motion.core.foot_contact.STANCE_CLEARANCE`.
    out : ndarray, shape (N, 3), float64
        Written: the displacement.
    """
    n = after.shape[-1]
    for i in range(n):
        h0, h1 = lowest[0, i, 1], lowest[1, i, 1]
        low = h0 if h0 <= h1 else h1
        if (h0 != h0) | (h1 != h1):
            low = np.float32(np.nan)
        limit = low + clearance
        d00 = np.float64(lowest[0, i, 0] - after[rows[0, i], 0, i])
        d02 = np.float64(lowest[0, i, 2] - after[rows[0, i], 2, i])
        d10 = np.float64(lowest[1, i, 0] - after[rows[1, i], 0, i])
        d12 = np.float64(lowest[1, i, 2] - after[rows[1, i], 2, i])
        a0 = d00 * forward[i, 0] + 0.0 * forward[i, 1] + d02 * forward[i, 2]
        a1 = d10 * forward[i, 0] + 0.0 * forward[i, 1] + d12 * forward[i, 2]
        if h0 > limit:
            a0 = -np.inf
        if h1 > limit:
            a1 = -np.inf
        second = (a0 == a0) & ((a1 != a1) | (a1 > a0))
        out[i, 0] = d10 if second else d00
        out[i, 1] = 0.0
        out[i, 2] = d12 if second else d02


@_jit
def flight_update(airborne, root_y, velocity, size, floor, before_low, after_low, step, fps, fall, lift,
                  take_off_speed, speed_blend, velocity_blend, up, height, new_velocity):
    """One frame of the flight phase with the velocity's update (:meth:`.state.ModelDynamics.propagate`).

    The stance heights ``floor - size * lowest`` before and now, then
    :func:`~cyclic_motion.core.foot_contact.flight_step` on the NaN-free
    velocity (``np.nan_to_num``), then on the ground the horizontal velocity
    blended towards the planted step (the step itself while it is unknown)
    and the vertical speed set: numpy's float64 operations in their order,
    one pass over the particles.

    Parameters
    ----------
    airborne : ndarray of bool, shape (N,)
    root_y : ndarray, shape (N,)
        Root heights at the frame before.
    velocity : ndarray, shape (N, 3)
        At the frame before (NaN: unknown).
    size : ndarray, shape (N,)
        The body's scale (ones without it).
    floor : float
    before_low, after_low : ndarray, shape (N,)
        The lowest foot sample's height relative to the root, the frame before and now.
    step : ndarray, shape (N, 3)
        The planted foot's displacement (scaled).
    fps, take_off_speed, speed_blend, velocity_blend : float
        As :func:`~cyclic_motion.core.foot_contact.flight_step` and
        :attr:`~.state.ModelDynamics.VELOCITY_BLEND`.
    fall, lift : float
        Gravity per frame squared and ``take_off_g`` times it, as flight_step computes them.
    up : ndarray of bool, shape (N,)
        Written: in the air now.
    height : ndarray, shape (N,)
        Written: the ballistic root height in the air (NaN on the ground).
    new_velocity : ndarray, shape (N, 3)
        Written.
    """
    big = np.finfo(np.float64).max
    for i in range(airborne.shape[0]):
        s0 = floor - size[i] * before_low[i]
        s1 = floor - size[i] * after_low[i]
        v = velocity[i, 1]
        v = 0.0 if v != v else (big if v > big else (-big if v < -big else v))        # np.nan_to_num
        air = airborne[i]
        take_off = (not air) & (v * fps > take_off_speed) & (s0 + v - lift > s1)
        v_air = v - fall
        ballistic = root_y[i] + v_air
        u = (take_off | air) & (ballistic > s1)
        up[i] = u
        height[i] = ballistic if u else np.nan
        ground = (1.0 - speed_blend) * v + speed_blend * (s1 - s0)
        vy = v_air if (u | air) else ground
        for c in range(3):
            pv = velocity[i, c]
            if u:
                new_velocity[i, c] = pv
            elif pv != pv:
                new_velocity[i, c] = step[i, c]
            else:
                new_velocity[i, c] = (1.0 - velocity_blend) * pv + velocity_blend * step[i, c]
        new_velocity[i, 1] = vy


@_jit
def label_flags(labels, flags, out):
    """``flags[labels]`` for a label image: the pixels of the flagged components, bool (H, W).

    numpy's gather converts the int32 labels to int64 first and took ~0.8 ms
    a 640x480 frame, three times a frame in the foreground.

    Parameters
    ----------
    labels : ndarray of int, shape (H, W)
        Component labels (:func:`cv2.connectedComponentsWithStats`), each < len(flags).
    flags : ndarray of bool, shape (n,)
    out : ndarray of bool, shape (H, W)
        Written.
    """
    H, W = labels.shape
    for y in range(H):
        for x in range(W):
            out[y, x] = flags[labels[y, x]]


@_jit
def pixels(points, fx, cx, fy, cy, u, v):
    """``u = (f_x x) (1 / z) + c_x`` and ``v`` likewise for points (G, 3, N), float32 (:func:`.likelihood.project`).

    numpy's float32 operations in its order (the reciprocal, then the
    products and the offset), one pass instead of seven calls.

    Parameters
    ----------
    points : ndarray, shape (G, 3, N), float32
    fx, cx, fy, cy : float32
    u, v : ndarray, shape (G, N), float32
        Written.
    """
    one = np.float32(1.0)
    for g in range(points.shape[0]):
        for i in range(points.shape[2]):
            iz = one / points[g, 2, i]
            u[g, i] = fx * points[g, 0, i] * iz + cx
            v[g, i] = fy * points[g, 1, i] * iz + cy


@_jit
def joint_spread_terms(joints, mean, out):
    """Each particle's mean squared joint distance from the mean pose, ``((J - m)^2).sum(axis=1).mean(axis=0)``.

    numpy's float64 operations and its reductions' order (the three axes,
    then the joints, added in turn, divided by their count).

    Parameters
    ----------
    joints : ndarray, shape (J, 3, N), float32
    mean : ndarray, shape (J, 3), float64
    out : ndarray, shape (N,), float64
        Written.
    """
    n_joints, n = joints.shape[0], joints.shape[2]
    for i in range(n):
        total = 0.0
        for j in range(n_joints):
            d0 = np.float64(joints[j, 0, i]) - mean[j, 0]
            d1 = np.float64(joints[j, 1, i]) - mean[j, 1]
            d2 = np.float64(joints[j, 2, i]) - mean[j, 2]
            r = d0 * d0 + d1 * d1 + d2 * d2
            total = r if j == 0 else total + r
        out[i] = total / n_joints
