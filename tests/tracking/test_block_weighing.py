"""The filter's per-block weighing against the whole-array terms it is built from, and its geometry shortcuts."""

import numpy as np

from cyclic_motion.core.kinematics import PoseBatch
from cyclic_motion.tracking.engine import Tracker
from cyclic_motion.tracking.options import TrackerOptions
from cyclic_motion.tracking.kernels import outline_distances
from cyclic_motion.tracking.likelihood import bilinear, project
from cyclic_motion.core.kinematics import place_points


def test_blocks_weigh_as_the_whole_array_terms(problem):
    # Three frames in, after a resampling (parents gathered in the blocks), the
    # block weighing (points placed with K folded in, ground heights from them,
    # samples written into the frame's buffers) equals eq. (5) + silhouette +
    # ground evaluated on all particles at once from camera coordinates.
    # Unscaled bodies: the numpy reference (place_facing) takes the bones' maps to be rotations; the scaled
    # body's facing test has its own test below.
    tracker = Tracker(problem, TrackerOptions(particles=600, seed=3, block=256, threads=1, scale=False))
    for _ in range(3):
        tracker.step()
    prev, parents = tracker.previous_samples
    assert parents is not None                      # resampled at frame 2
    t, K = tracker.frame, problem.camera.K
    geo, lik = tracker.geometry, tracker.term("appearance").likelihood
    # Every limb's full set of points, the reference's (the fitted counts have their own test below).
    assert np.any(geo.limb_points < geo.n_points)
    geo.fit_points(None)
    silhouette, fg = tracker.term("silhouette"), tracker.term("silhouette").foreground
    particles = tracker.dynamics.propagate(tracker.particles, np.random.default_rng(1))
    ll, lg, occluded, joints, now = tracker.weigh(particles)

    P, facing, axes, pose = geo.place(tracker.dynamics.angles(particles), particles.root, particles.rotation)
    values, visible = lik.sample(problem.frames[t], P, facing)
    eq5, occ = lik.log_likelihood(values, visible, prev[0][..., parents], prev[1][..., parents], axes)
    sil = silhouette.of_points(t, P, axes, geo.radii)
    feet = geo.rim_points(pose, np.arange(len(geo.feet)))
    # The kernel interpolates exactly where remap rounds to 1/32 pixel, and K
    # folded into the placement rounds differently in float32 (points at the
    # image border may flip).
    assert np.mean(now[1] != visible) < 1e-4
    both = now[1] & visible
    assert np.abs(now[0] - values)[both].max() < 0.01 and np.all(now[0][~now[1]] == 0)
    # The kernel's own residuals and body side, on all particles at once: its
    # residuals are those of its samples, and the blocks add up its terms.
    fresh = (np.empty_like(now[0]), np.empty_like(now[1]))
    residual, body = geo.surface(problem.frames[t], pose, fresh, prev, parents, fg.distance(t), silhouette.cap,
                                 silhouette.stride)
    assert np.array_equal(fresh[0], now[0]) and np.array_equal(fresh[1], now[1])
    mse, n = lik.residual(now[0], now[1], prev[0][..., parents], prev[1][..., parents])
    assert np.array_equal(residual[1], n)
    np.testing.assert_allclose(residual[0], mse, rtol=1e-5, atol=1e-9)
    eq5_kernel, _ = lik.log_likelihood(now[0], now[1], None, None, axes, residual=residual)
    count = geo.n_limbs * len(range(0, geo.n_points, silhouette.stride))
    sil_kernel = silhouette.combine(t, body, count, axes, geo.radii)
    np.testing.assert_allclose(ll, eq5_kernel + sil_kernel, rtol=1e-6, atol=1e-4)
    # Against the numpy terms: the same up to remap's rounding (the silhouette
    # reads the distance map through it too), a few hundredths of a nat per
    # particle where the particles differ by hundreds.
    assert np.median(np.abs(eq5_kernel - eq5)) < 0.01 and np.abs(eq5_kernel - eq5).max() < 0.1
    assert np.median(np.abs(sil_kernel - sil)) < 0.1 and np.abs(sil_kernel - sil).max() < 0.5
    assert np.ptp(ll) > 100
    # The ground term, the feet's lowest image row on the foreground's lower edge (from the feet's
    # rims) and the head's highest row on its upper edge (from the head's).
    _, v, _ = project(problem.camera.K, feet)
    feet_row = -0.5 * ((v.max(axis=(0, 1)) - fg.bottom(t)) / tracker.term("feet_row").sigma_px) ** 2
    head_limb = geo.body.names.index("head")
    head = place_points(pose, geo.slots[[head_limb]], geo.body.rings(head_limb)[None], geo.R, geo.t)
    # The head may lie below the foreground's top by the hair allowance (a fraction of the body's
    # image height, feet row to head row) at no cost.
    top = project(K, head)[1].min(axis=(0, 1))
    below = top - fg.top(t)
    allowance = tracker.options.hair * (v.max(axis=(0, 1)) - top)
    excess = np.where(below < 0, below, np.maximum(below - allowance, 0.0))
    head_row = -0.5 * (excess / tracker.term("head_row").sigma_px) ** 2
    assert np.ptp(head_row) > 1.0
    ground = tracker.term("ground").log_density(geo.heights(feet).min(axis=(0, 1)))
    np.testing.assert_allclose(lg, ground + feet_row + head_row, rtol=1e-3, atol=1e-3)
    assert np.array_equal(occluded, occ)
    np.testing.assert_allclose(joints, geo.joints(pose), atol=1e-6)


def test_samples_off_the_image_are_invisible_and_zero():
    img = np.full((4, 5), 0.5, np.float32)
    u = np.array([[-0.5, 0.0, 2.0, 3.9, 4.5, 2.0]], np.float32)
    v = np.array([[1.0, 1.0, 2.0, 1.0, 1.0, 3.5]], np.float32)
    from cyclic_motion.tracking.likelihood import ImageLikelihood

    lik = ImageLikelihood(np.eye(3), (5, 4), np.ones((1, 2)), np.eye(1, dtype=bool), sigma0=0.1)
    z = np.ones_like(u)
    values, visible = lik.sample(img, None, np.ones(u.shape, bool), (u, v, z))
    assert visible.tolist() == [[False, True, True, True, False, False]]
    assert np.all(values[~visible] == 0) and np.all(values[visible] == 0.5)
    # Behind the camera never counts, whatever the division gave.
    _, behind = lik.sample(img, None, np.ones(u.shape, bool), (u, v, -z))
    assert not behind.any()
    # Written in place into a strided block of a larger array.
    big = np.zeros((3, 20), np.float32)
    out = bilinear(img, u, v, out=big[1:2, 4:10])
    assert np.shares_memory(out, big) and np.allclose(big[1, 4:10], 0.5)


def test_outline_distance_is_the_distance_to_the_nearest_capsule():
    # The kernel against the distance to each projected capsule (tapered)
    # computed point by point in float64.
    rng = np.random.default_rng(0)
    L, N, n_s = 5, 7, 20
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    samples = (rng.random((2, n_s)) * [[640], [480]]).astype(np.float32)
    au = (rng.random((L, 2, N)) * 640).astype(np.float32)
    av = (rng.random((L, 2, N)) * 480).astype(np.float32)
    az = (4 + 2 * rng.random((L, 2, N))).astype(np.float32)
    radii = 0.03 + 0.05 * rng.random((L, 2))
    cap = np.float32(40.0)
    got = outline_distances(samples, au, av, az, radii.astype(np.float32), np.float32(K[0, 0]), cap)
    want = np.empty((n_s, N))
    for k in range(n_s):
        p = samples[:, k].astype(np.float64)
        for n in range(N):
            best = np.inf
            for l in range(L):
                a = np.array([au[l, 0, n], av[l, 0, n]], np.float64)
                d = np.array([au[l, 1, n], av[l, 1, n]], np.float64) - a
                s = np.clip((p - a) @ d / (d @ d), 0, 1)
                r = K[0, 0] * radii[l] / np.maximum(az[l, :, n], 1e-3)
                best = min(best, np.linalg.norm(p - a - s * d) - (r[0] + s * (r[1] - r[0])))
            want[k, n] = np.clip(best, 0, cap)
    assert (want == 0).any() and ((want > 0) & (want < cap)).any() and (want == cap).any()   # covered, between, capped
    np.testing.assert_allclose(got, (want**2).mean(axis=0), rtol=1e-4)


def test_small_point_groups_are_placed_like_large_ones():
    rng = np.random.default_rng(2)
    J, N = 6, 9
    lin = rng.normal(size=(J, 3, 3, N)).astype(np.float32)
    org = rng.normal(size=(J, 3, N)).astype(np.float32)
    pose = PoseBatch(tuple(range(J)), lin, org, np.eye(3))
    slots = np.array([1, 4, 2])
    R, t = np.linalg.qr(rng.normal(size=(3, 3)))[0], rng.normal(size=3)
    for S in (1, 2):
        local = rng.normal(size=(3, S, 3))
        for args in ((None, None), (R, t), (R, None)):
            got = place_points(pose, slots, local, *args)
            A = lin[slots].astype(np.float64)
            want = np.einsum("lsk,likn->lsin", local, A)
            if args[1] is not None or args[0] is None:
                want += org[slots][:, None]
            if args[0] is not None:
                want = np.einsum("ij,lsjn->lsin", R, want) + (0 if args[1] is None else t[:, None])
            np.testing.assert_allclose(got, want, atol=1e-5)


def test_a_scaled_body_is_the_skeleton_scaled_about_its_root(problem, truth):
    # geometry.pose with S: joints relative to the root are S times the skeleton's; the kernel's facing
    # test (its A^T o shortcut divided by S^2) agrees with n . (p - c) on the scaled points.
    from cyclic_motion.tracking.engine import Tracker
    from tests.tracking.conftest import truth_state

    tracker = Tracker(problem, TrackerOptions(particles=8, scale=True))
    geo = tracker.geometry
    geo.fit_points(None)                           # the reference's points: every limb's full set
    angles, root, rot = truth_state(tracker, truth, 4, np.zeros((3, 3)))
    scale = np.array([0.9, 1.0, 1.1])
    plain = geo.joints(geo.pose(angles.astype(np.float32), root, rot))
    big = geo.joints(geo.pose(angles.astype(np.float32), root, rot, scale))
    np.testing.assert_allclose(big - big[:1], scale * (plain - plain[:1]), atol=2e-5)
    np.testing.assert_allclose(big[0], plain[0], atol=1e-6)      # the pelvis (root) stays
    pose = geo.pose(angles.astype(np.float32), root, rot, scale)
    L, S = geo.n_limbs, geo.n_points
    now = (np.empty((L, S, 3), np.float32), np.empty((L, S, 3), bool))
    geo.surface(problem.frames[4], pose, now, scale=scale)
    # Reference: camera-coordinate points and unit normals of the scaled pose, facing where n . p < 0.
    lin = pose.linear.astype(np.float64)[geo.slots]                          # (L, 3, 3, n)
    pts = np.einsum("lsk,lrkn->lsrn", geo.body.local_points, lin) + pose.origin[geo.slots][:, None]
    nrm = np.einsum("lsk,lrkn->lsrn", geo.body.local_normals, lin / scale)
    cam_p = np.einsum("ij,lsjn->lsin", geo.R, pts) + geo.t[:, None]
    cam_n = np.einsum("ij,lsjn->lsin", geo.R, nrm)
    facing = (cam_p * cam_n).sum(axis=2) < 0
    inside = now[1] | ~facing                      # visible implies facing
    assert inside.all()
    u, v, z = project(problem.camera.K, cam_p)
    h, w = problem.frames.shape[1:]
    on_image = (u >= 0) & (v >= 0) & (u < w - 1) & (v < h - 1) & (z > 1e-3)
    assert np.mean(now[1] != (facing & on_image)) < 2e-3


def test_limbs_wide_in_the_image_take_half_the_points_each_as_its_own_full_set(problem, truth):
    # fit_points at the truth's pose: the limbs at least WIDE_LIMB_PX wide take few_points, the others all.
    # The kernel's samples of a limb are then those of a geometry built with that limb's count for every
    # limb (its first n_l points; the rest not visible), and the body side sums over body_points.
    from cyclic_motion.tracking.geometry import WIDE_LIMB_PX, BodyGeometry
    from tests.tracking.conftest import truth_state

    tracker = Tracker(problem, TrackerOptions(particles=8, threads=1))
    geo = tracker.geometry
    angles, root, rot = truth_state(tracker, truth, 4, np.array([[0.0, 0.0, 0.0], [0.02, 0.0, -0.03]]))
    pose = geo.pose(angles.astype(np.float32), root, rot)
    axes = geo.axes(pose)[..., 0]
    depth = axes[:, :, 2].mean(axis=1)
    width = 2 * problem.camera.K[0, 0] * geo.radii.mean(axis=1) / depth
    geo.fit_points(axes)
    wide = width >= WIDE_LIMB_PX
    assert wide.any() and (~wide).any()            # the 320x240 clip has both kinds
    assert np.array_equal(geo.limb_points, np.where(wide, geo.few_points, geo.n_points))
    L, S, n = geo.n_limbs, geo.n_points, 2
    fg, sil = tracker.term("silhouette").foreground, tracker.term("silhouette")
    frame, dist = problem.frames[4], fg.distance(4)

    def samples(g, prev=None):
        now = (np.empty((L, g.n_points, n), np.float32), np.empty((L, g.n_points, n), bool))
        res, body = g.surface(frame, pose, now, prev, np.zeros(n, np.int64) if prev else None, dist, sil.cap,
                              sil.stride)
        return now, res, body

    now, (mse, counts), body = samples(geo)
    few = BodyGeometry(problem.skeleton, problem.model.channels_, problem.camera, problem.rotation_order,
                       geo.few_points)
    few_now, _, _ = samples(few)
    full = BodyGeometry(problem.skeleton, problem.model.channels_, problem.camera, problem.rotation_order, S)
    full_now, _, _ = samples(full)
    k = geo.few_points
    for part in (0, 1):
        np.testing.assert_array_equal(now[part][wide, :k], few_now[part][wide])
        np.testing.assert_array_equal(now[part][~wide], full_now[part][~wide])
    assert not now[1][wide, k:].any() and np.all(now[0][wide, k:] == 0)
    # The body side sums every stride-th point in use of each limb: the reference reads the distance
    # map at those points of the two geometries (through remap, which rounds to 1/32 pixel).
    assert geo.body_points(sil.stride) == sum(len(range(0, c, sil.stride)) for c in geo.limb_points)
    ref = 0.0
    for g, limbs in ((few, wide), (full, ~wide)):
        P = g.place(angles.astype(np.float32), root, rot)[0][limbs][:, ::sil.stride]
        u, v, _ = project(problem.camera.K, P)
        ref = ref + sil.body_cost(4, u.reshape(-1, n), v.reshape(-1, n))
    assert np.all(ref > 1.0)
    np.testing.assert_allclose(body, ref, rtol=2e-2)
    # Compared with a previous frame that is itself: every point in use counts, the padding never.
    prev = (now[0][..., :1].copy(), now[1][..., :1].copy())
    _, (mse2, counts2), _ = samples(geo, prev)
    np.testing.assert_array_equal(counts2[:, 0], now[1][..., 0].sum(axis=1))
    assert np.all(mse2[:, 0] == 0)
