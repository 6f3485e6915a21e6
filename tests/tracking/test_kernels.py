"""The compiled weighing loops on hand-made points whose pixels, visibility and samples are known."""

import numpy as np

from cyclic_motion.tracking.kernels import rim_extremes, surface_samples


def _run(points, normals, image, prev=None, cols=None, dist=None, cap=2.0, stride=1, used=None):
    """surface_samples for one limb of one particle per point set: camera = world, K = identity.

    ``used``: the limb's points in use (all by default).
    """
    points = np.asarray(points, np.float32)            # (S, 3)
    normals = np.asarray(normals, np.float32)
    S, n = len(points), 2
    linear = np.repeat(np.eye(3, dtype=np.float32)[None, :, :, None], n, axis=3)    # (1, 3, 3, n)
    # Particle 1 is particle 0 moved by (0, 0, 1): farther, its pixels closer to the centre.
    origin = np.zeros((1, 3, n), np.float32)
    origin[0, 2, 1] = 1.0
    lp = np.concatenate([points, np.ones((S, 1), np.float32)], axis=1)[None]
    ln = np.concatenate([normals, (normals * points).sum(axis=1, keepdims=True)], axis=1)[None]
    values, visible = np.empty((1, S, n), np.float32), np.empty((1, S, n), bool)
    pv, pb = prev if prev is not None else (np.zeros((1, S, 0), np.float32), np.zeros((1, S, 0), bool))
    sq, cnt, body = np.empty((1, n)), np.empty((1, n), np.int64), np.empty(n)
    surface_samples(linear, origin, np.array([0]), lp, ln, np.array([S if used is None else used]),
                    np.eye(3, dtype=np.float32), np.zeros(3, np.float32),
                    np.zeros(3, np.float32), image, values, visible, 0, pv, pb,
                    np.arange(n) if cols is None else np.asarray(cols), sq, cnt,
                    np.zeros((0, 0), np.float32) if dist is None else dist, np.float32(cap), stride, body,
                    np.zeros(0, np.float32))
    return values, visible, sq, cnt, body


def test_pixels_visibility_and_exact_bilinear_samples():
    h, w = 4, 5
    image = (np.arange(w)[None, :] + 10 * np.arange(h)[:, None]).astype(np.float32)   # I(u, v) = u + 10 v
    u = np.array([-0.5, 0.0, 2.25, 3.9, 4.0, 2.0, 1.5, 1.0])
    v = np.array([1.0, 1.0, 2.5, 1.0, 1.0, 3.5, 0.5, 1.0])
    z = np.ones_like(u)
    z[7] = -1.0                                         # behind the camera: pixel (1, 1) again, never visible
    points = np.stack([u * z, v * z, z], axis=1)
    toward = np.tile([0.0, 0.0, -1.0], (len(u), 1))
    toward[6] = [0.0, 0.0, 1.0]                         # faces away
    toward[7] = [0.0, 0.0, 1.0]                         # faces the camera from behind it
    values, visible, *_ = _run(points, toward, image)
    # Inside means all four pixels of the bilinear sample are: 0 <= u < w - 1, 0 <= v < h - 1.
    assert visible[0, :, 0].tolist() == [False, True, True, True, False, False, False, False]
    np.testing.assert_allclose(values[0, visible[0, :, 0], 0], (u + 10 * v)[visible[0, :, 0]], rtol=1e-6)
    assert np.all(values[~visible] == 0)
    # Particle 1, one metre farther: (u, v) / 2 for the points at z = 1, so points 4 and 5 come
    # inside; point 7 is now in the camera's plane.
    assert visible[0, :, 1].tolist() == [False, True, True, True, True, True, False, False]
    np.testing.assert_allclose(values[0, :6, 1][visible[0, :6, 1]], ((u + 10 * v) / 2)[:6][visible[0, :6, 1]],
                               rtol=1e-6)


def test_residual_against_the_parents_samples_and_the_body_side():
    image = np.full((6, 8), 0.5, np.float32)
    points = [[1.0, 1.0, 1.0], [2.0, 3.0, 1.0], [7.5, 1.0, 1.0], [4.0, 2.0, 1.0]]
    normals = np.tile([0.0, 0.0, -1.0], (4, 1))
    # Previous samples of three particles; both of ours descend from particle 2.
    pv = np.array([[[0.0, 0.0, 0.1], [0.0, 0.0, 0.9], [0.0, 0.0, 0.5], [0.0, 0.0, 0.7]]], np.float32)
    pb = np.array([[[False, False, True], [False, False, True], [False, False, True], [False, False, False]]])
    dist = (np.arange(8)[None, :] * np.ones((6, 1))).astype(np.float32)     # distance = u
    values, visible, sq, cnt, body = _run(points, normals, image, (pv, pb), cols=[2, 2], dist=dist,
                                          cap=3.0, stride=2)
    # Particle 0: points 0, 1 visible in both (point 2 is off the image, point 3 was hidden).
    assert cnt[0, 0] == 2
    np.testing.assert_allclose(sq[0, 0], 0.4**2 + 0.4**2, rtol=1e-6)
    # Body side: points 0 and 2 (stride 2), distances u = 1 and 7.5, the second capped at 3.
    np.testing.assert_allclose(body[0], 1.0**2 + 3.0**2, rtol=1e-6)
    # Particle 1 (at z = 2): pixels halved, point 2 now inside and visible in both.
    assert cnt[0, 1] == 3
    np.testing.assert_allclose(sq[0, 1], 0.4**2 + 0.4**2 + 0.0, rtol=1e-5)
    np.testing.assert_allclose(body[1], 0.5**2 + 3.0**2, rtol=1e-6)

    # The limb's first two points in use only: the others not visible, not compared, not summed.
    values, visible, sq, cnt, body = _run(points, normals, image, (pv, pb), cols=[2, 2], dist=dist,
                                          cap=3.0, stride=2, used=2)
    assert not visible[0, 2:].any() and np.all(values[0, 2:] == 0) and visible[0, :2].all()
    assert cnt[0, 0] == 2 and cnt[0, 1] == 2
    np.testing.assert_allclose(sq[0], [0.4**2 + 0.4**2] * 2, rtol=1e-5)
    np.testing.assert_allclose(body, [1.0**2, 0.5**2], rtol=1e-6)            # point 0 only (stride 2)


def test_rim_extremes_are_the_lowest_height_and_the_image_rows_over_all_groups():
    """Two groups of points, camera = world, K = identity, height = -y (image rows grow downwards)."""
    n = 2
    linear = np.broadcast_to(np.eye(3, dtype=np.float32)[None, :, :, None], (2, 3, 3, n)).copy()
    origin = np.zeros((2, 3, n), np.float32)
    origin[:, 2, 1] = 1.0                           # particle 1 is one metre farther
    points = np.array([[[0.0, 1.0, 1.0], [1.0, 3.0, 1.0], [0.0, 4.0, 4.0]],
                       [[0.0, 10.0, 2.0], [0.0, 0.0, 1.0], [0.0, -2.0, 1.0]]], np.float32)
    low, row, top = np.empty(n), np.empty(n), np.empty(n)
    rim_extremes(linear, origin, np.array([0, 1]), points, np.eye(3, dtype=np.float32), np.zeros(3, np.float32),
                 np.array([0.0, -1.0, 0.0], np.float32), low, row, top)
    # Rows v = y / z: particle 0 [1, 3, 1 | 5, 0, -2], particle 1 [0.5, 1.5, 0.8 | 3.33, 0, -1].
    np.testing.assert_allclose(row, [5.0, 10.0 / 3.0], rtol=1e-6)
    np.testing.assert_allclose(top, [-2.0, -1.0], rtol=1e-6)
    # The lowest point is the second group's, whose row is not the first group's largest.
    np.testing.assert_allclose(low, [-10.0, -10.0], rtol=1e-6)


def test_compiled_eq5_equals_its_numpy_definition_on_random_limbs():
    from cyclic_motion.tracking.likelihood import ImageLikelihood, adjacency

    rng = np.random.default_rng(5)
    names = ["torso", "head", "left_upper_arm", "left_lower_arm", "left_thigh", "left_shin", "left_foot",
             "right_upper_arm", "right_lower_arm", "right_thigh", "right_shin", "right_foot"]
    L, n = len(names), 600
    K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
    lik = ImageLikelihood(K, (640, 480), rng.uniform(0.03, 0.15, (L, 2)), adjacency(names), sigma0=0.05)
    axes = np.empty((L, 2, 3, n), np.float32)
    axes[:, 0] = rng.normal([0, 0, 5], [0.3, 0.5, 0.2], (L, n, 3)).transpose(0, 2, 1)
    axes[:, 1] = axes[:, 0] + rng.normal(0, 0.25, (L, 3, n))
    axes[3, 1, :, :5] = axes[3, 0, :, :5]                 # a zero-length axis
    axes[4, 1, 2, 5:10] = axes[4, 0, 2, 5:10]             # in the image plane: cos a = 1
    axes[5, 1, :2, 10:15] = axes[5, 0, :2, 10:15]         # along the ray: cos a = 0
    mse = rng.exponential(0.003, (L, n))
    mse[:, 15:20] = 50.0                                  # residuals whose Gaussian underflows
    counts = rng.integers(0, 15, (L, n))                  # some limbs below min_points
    got, got_occ = lik.log_likelihood(None, None, None, None, axes, residual=(mse, counts))
    ref, ref_occ = lik.log_likelihood_reference(None, None, None, None, axes, residual=(mse, counts))
    np.testing.assert_array_equal(got_occ, ref_occ)
    assert got_occ.any() and not got_occ.all()
    finite = np.isfinite(ref)
    np.testing.assert_array_equal(np.isfinite(got), finite)
    np.testing.assert_allclose(got[finite], ref[finite], rtol=1e-6, atol=1e-5)
    assert np.all(got[15:20] < ref.max())                 # the underflow branch is taken and ranks them low


def test_surface_samples_in_tiles_equal_each_particle_alone():
    # The kernel runs the particles in tiles of SURFACE_TILE: on random poses over two full tiles
    # and a partial one, every output equals, bit for bit, that particle's run on its own, written
    # into the whole set's arrays at its column (the other columns untouched) or into its own.
    from cyclic_motion.tracking.kernels import SURFACE_TILE

    rng = np.random.default_rng(5)
    L, S, n, J = 3, 6, 2 * SURFACE_TILE + 37, 4
    h, w = 40, 50
    linear = (np.eye(3)[None, :, :, None] + 0.2 * rng.standard_normal((J, 3, 3, n))).astype(np.float32)
    origin = (np.array([0.0, 0.0, 3.0])[None, :, None] + 0.3 * rng.standard_normal((J, 3, n))).astype(np.float32)
    lp = np.concatenate([0.2 * rng.standard_normal((L, S, 3)), np.ones((L, S, 1))], axis=2).astype(np.float32)
    ln = rng.standard_normal((L, S, 4)).astype(np.float32)
    K = np.array([[20.0, 0, w / 2], [0, 20.0, h / 2], [0, 0, 1]], np.float32)
    Kt = np.zeros(3, np.float32)
    image, dist = rng.random((h, w), dtype=np.float32), 5 * rng.random((h, w), dtype=np.float32)
    n_prev = 50
    prev = (rng.random((L, S, n_prev), dtype=np.float32), rng.random((L, S, n_prev)) < 0.7)
    cols = rng.integers(0, n_prev, n)
    inv_s2 = (1.0 / rng.uniform(0.9, 1.1, n) ** 2).astype(np.float32)
    used = np.array([S, S - 2, 3])

    def run(sl, now=None):
        m = len(range(n)[sl])
        if now is None:
            values, visible, start = np.empty((L, S, m), np.float32), np.empty((L, S, m), bool), 0
        else:
            (values, visible), start = now, sl.start
        sq, cnt, body = np.empty((L, m)), np.empty((L, m), np.int64), np.empty(m)
        surface_samples(np.ascontiguousarray(linear[..., sl]), np.ascontiguousarray(origin[..., sl]),
                        np.array([1, 2, 3]), lp, ln, used, K, Kt, np.zeros(3, np.float32), image, values, visible,
                        start, *prev, cols[sl], sq, cnt, dist, np.float32(2.0), 2, body, inv_s2[sl])
        return values, visible, sq, cnt, body

    whole = run(slice(None))
    assert 0.1 < whole[1].mean() < 0.9 and whole[3].sum() > 0            # the test reads and compares
    for i in (0, 1, SURFACE_TILE - 1, SURFACE_TILE, 2 * SURFACE_TILE + 5, n - 1):
        alone = run(slice(i, i + 1))
        for a, b in zip(whole, alone):
            assert np.array_equal(a[..., i:i + 1], b)
        marked = (np.full((L, S, n), -1.0, np.float32), np.zeros((L, S, n), bool))
        into = run(slice(i, i + 1), marked)
        for a, b in zip(whole[2:], into[2:]):
            assert np.array_equal(a[..., i:i + 1], b)
        for a, b in zip(whole[:2], marked):
            assert np.array_equal(a[..., i], b[..., i])
        others = np.arange(n) != i
        assert np.all(marked[0][..., others] == -1.0) and not marked[1][..., others].any()


def test_rim_extremes_in_tiles_equal_each_particle_alone():
    from cyclic_motion.tracking.kernels import RIM_TILE

    rng = np.random.default_rng(6)
    n, J = RIM_TILE + 77, 3
    linear = (np.eye(3)[None, :, :, None] + 0.2 * rng.standard_normal((J, 3, 3, n))).astype(np.float32)
    origin = (np.array([0.0, 0.0, 3.0])[None, :, None] + 0.3 * rng.standard_normal((J, 3, n))).astype(np.float32)
    points = (0.1 * rng.standard_normal((2, 9, 3))).astype(np.float32)
    KR, Kt = np.diag([20.0, 20.0, 1.0]).astype(np.float32), np.array([25.0, 20.0, 0.0], np.float32)
    up = np.array([0.0, -1.0, 0.0], np.float32)

    def run(sl):
        m = len(range(n)[sl])
        out = np.empty(m), np.empty(m), np.empty(m)
        rim_extremes(np.ascontiguousarray(linear[..., sl]), np.ascontiguousarray(origin[..., sl]), np.array([2, 0]),
                     points, KR, Kt, up, *out)
        return out

    whole = run(slice(None))
    for i in (0, RIM_TILE - 1, RIM_TILE, n - 1):
        for a, b in zip(whole, run(slice(i, i + 1))):
            assert np.array_equal(a[i:i + 1], b)
