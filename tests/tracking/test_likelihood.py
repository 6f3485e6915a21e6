"""The likelihood of eqs. (4)-(5) at known poses of the shipped footage (side view of subject 02)."""

import numpy as np

from cyclic_motion.tracking.engine import Tracker
from cyclic_motion.tracking.likelihood import ImageLikelihood, bilinear, calibrate_sigma, project
from cyclic_motion.tracking.options import TrackerOptions
from cyclic_motion.core.kinematics import place_points
from cyclic_motion.tracking.terms.base import on_edge

from .conftest import truth_state


def _tracker(problem, **kw):
    return Tracker(problem, TrackerOptions(particles=16, **kw))


def test_bilinear_matches_hand_interpolation():
    img = np.arange(20, dtype=np.float32).reshape(4, 5)
    u = np.array([[1.25, 3.5]], np.float32)
    v = np.array([[2.5, 0.75]], np.float32)
    # I(x, y) = 5 y + x is linear: bilinear interpolation is exact.
    np.testing.assert_allclose(bilinear(img, u, v), 5 * v + u, atol=1e-4)


def test_far_arm_behind_torso_is_occluded_in_side_view(problem, truth):
    pf = _tracker(problem)
    names = list(pf.geometry.body.names)
    # The camera is on the walker's left (azimuth 90): the right upper arm swings behind the torso.
    hidden = []
    for t in range(0, 30, 3):
        _, _, axes, _ = pf.geometry.place(*truth_state(pf, truth, t))
        hidden.append(pf.term("appearance").likelihood.occluded(axes)[:, 0])
    hidden = np.array(hidden)
    frac = hidden.mean(axis=0)
    assert frac[names.index("right_upper_arm")] >= 0.5
    for near in ("torso", "head", "left_upper_arm", "left_thigh", "left_shin"):
        assert frac[names.index(near)] == 0.0, near


def test_truth_scores_better_than_shifted_poses(problem, truth):
    pf = _tracker(problem)
    appearance = pf.term("appearance")
    appearance.start(pf)
    sigma = appearance.sigma0
    assert 0.01 <= sigma < 0.3
    base = appearance.likelihood
    lik = ImageLikelihood(problem.camera.K, base.size, base.radii, base.adjacent, sigma)
    R = truth["R"]
    side = R[0]                      # camera x axis in world: sideways in the image
    up = -R[1]
    shifts = np.array([np.zeros(3), 0.1 * side, -0.1 * side, 0.1 * up, -0.1 * up])
    total = np.zeros(len(shifts))
    for t in range(3, 15):
        P0, F0, _, _ = pf.geometry.place(*truth_state(pf, truth, t - 1, shifts))
        P1, F1, A1, _ = pf.geometry.place(*truth_state(pf, truth, t, shifts))
        v0, v1 = lik.sample(problem.frames[t - 1], P0, F0), lik.sample(problem.frames[t], P1, F1)
        ll, _ = lik.log_likelihood(v1[0], v1[1], v0[0], v0[1], A1)
        total += ll
    assert np.all(total[1:] < total[0] - 5.0), total - total[0]


def test_back_facing_points_are_not_visible(problem, truth):
    pf = _tracker(problem)
    P, facing, _, _ = pf.geometry.place(*truth_state(pf, truth, 5))
    frac = facing.mean(axis=1)[:, 0]
    # A convex limb shows about half of its surface.
    assert np.all((frac > 0.25) & (frac < 0.75)), frac


def test_calibrate_sigma_is_the_rms_residual():
    rng = np.random.default_rng(0)
    a = rng.random((12, 30)).astype(np.float32)
    b = a + 0.05 * rng.standard_normal((12, 30)).astype(np.float32)
    vis = np.ones((12, 30), bool)
    assert abs(calibrate_sigma(b, vis, a, vis) - 0.05) < 0.01


def test_silhouette_measures_depth_and_side_shifts(problem, truth):
    # Both sides of the silhouette: a body 0.2 m nearer (bigger) leaves points on the
    # background, one 0.2 m farther (smaller) leaves the foreground's outline uncovered.
    # Measured on frames 0-27: -163 and -198 nats along the ray, -950 for 5 cm sideways.
    pf = _tracker(problem)
    camera = -truth["R"].T @ truth["t"]
    total = np.zeros(5)
    for t in range(0, 30, 3):
        pelvis = truth["joints"][t, 0]
        ray = (pelvis - camera) / np.linalg.norm(pelvis - camera)
        side = truth["R"][0]
        shifts = np.array([np.zeros(3), 0.2 * ray, -0.2 * ray, 0.05 * side, -0.05 * side])
        P, _, axes, _ = pf.geometry.place(*truth_state(pf, truth, t, shifts))
        total += pf.term("silhouette").of_points(t, P, axes, pf.geometry.radii)
    gain = total[0] - total[1:]
    assert np.all(gain[:2] > 50.0) and np.all(gain[2:] > 300.0), gain


def test_feet_row_measures_depth_on_the_floor(problem, truth):
    # The true feet's lowest image row lies on the foreground's lower edge to about
    # a pixel; the body 0.2 m nearer or farther along the ray (feet still on the
    # floor's plane through them) moves it by pixels, and the term prefers the truth.
    pf = _tracker(problem)
    camera = -truth["R"].T @ truth["t"]
    gaps, total = [], np.zeros(3)
    for t in range(1, 30, 3):
        pelvis = truth["joints"][t, 0]
        ray = (pelvis - camera) / np.linalg.norm(pelvis - camera)
        shifts = np.array([np.zeros(3), 0.2 * ray, -0.2 * ray])
        P, _, _, _ = pf.geometry.place(*truth_state(pf, truth, t, shifts))
        _, v, _ = project(problem.camera.K, P[pf.geometry.feet])
        row = v.max(axis=(0, 1))
        gaps.append(row[0] - pf.term("feet_row").foreground.bottom(t))
        total += -0.5 * ((row - pf.term("feet_row").foreground.bottom(t)) / pf.term("feet_row").sigma_px) ** 2
    assert np.all(np.abs(gaps) < 2.5), gaps
    assert np.all(total[0] - total[1:] > 5.0), total


def test_head_row_measures_depth_where_the_feet_row_cannot(problem, truth):
    # Slid along the ray through its lowest foot point, the body keeps that point on
    # its image row (the feet row cannot tell, whatever the floor) but shrinks or grows
    # in the image: the head's highest row, on the foreground's upper edge to about a
    # pixel for the true pose, moves by pixels, and the head row prefers the truth.
    pf = _tracker(problem)
    camera = -truth["R"].T @ truth["t"]
    gaps, feet, total = [], [], np.zeros(3)
    for t in range(1, 30, 3):
        _, _, _, pose = pf.geometry.place(*truth_state(pf, truth, t))
        world = place_points(pose, pf.geometry.slots[pf.geometry.feet], pf.geometry.rims[:len(pf.geometry.feet)])[..., 0].reshape(-1, 3)
        _, v, _ = project(problem.camera.K, place_points(pose, pf.geometry.slots[pf.geometry.feet], pf.geometry.rims[:len(pf.geometry.feet)], pf.geometry.R, pf.geometry.t))
        lowest = world[np.argmax(v.ravel())]
        ray = (lowest - camera) / np.linalg.norm(lowest - camera)
        shifts = np.array([np.zeros(3), 0.3 * ray, -0.3 * ray])
        _, _, _, pose = pf.geometry.place(*truth_state(pf, truth, t, shifts))
        _, row, top = pf.geometry.extremes(pose)
        feet.append(row - row[0])
        gaps.append(top[0] - pf.term("head_row").foreground.top(t))
        total += on_edge(top, pf.term("head_row").foreground.top(t), pf.term("head_row").sigma_px)
    assert np.abs(feet).max() < 0.01, np.round(feet, 3)
    assert np.all(np.abs(gaps) < 2.0), gaps   # measured 0.1-1.5 px below the edge
    assert np.all(total[0] - total[1:] > 100.0), total   # measured 500 and 492 nats


def test_silhouette_keeps_the_head_apart_from_the_body(problem, truth):
    # The head's sphere often separates from the torso in the mask at the neck; a
    # largest-component-only mask would leave the true head on "background".
    pf = _tracker(problem)
    names = list(pf.geometry.body.names)
    head = names.index("head")
    for t in (0, 15, 29):
        P, facing, _, _ = pf.geometry.place(*truth_state(pf, truth, t))
        u, v, _ = project(problem.camera.K, P[head])
        inside = pf.term("silhouette").foreground.mask(t)[np.round(v).astype(int).clip(0, 239), np.round(u).astype(int).clip(0, 319)]
        assert inside[facing[head]].mean() > 0.8, (t, inside.mean())
