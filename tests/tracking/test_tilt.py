"""The root's tilt in the prior: pulled towards the model's pelvis tilt at the particle's phase."""

import numpy as np

from cyclic_motion.core.rotations import axis_rotation
from cyclic_motion.tracking.state import InitialState, ModelDynamics, NoiseLevels, follow_tilt, tilt_table

UP = np.array([0.0, 1.0, 0.0])


def _rock(bins=32, amplitude=6.0, pitch=5.0):
    """A tilt curve that rolls by ``amplitude`` degrees each way once a cycle over a fixed pitch, (bins, 3, 3)."""
    centres = (np.arange(bins) + 0.5) / bins
    roll = np.radians(amplitude) * np.sin(2 * np.pi * centres)
    return axis_rotation("Z", roll) @ axis_rotation("X", np.radians(pitch))


def _off_target(rotation, phase, table):
    """Angle (radians) between each rotation's tilt and the table's at its phase, (n,)."""
    k = np.floor(np.mod(phase, 1.0) * len(table)).astype(int)
    up = np.einsum("nij,nj->ni", rotation, table[k, 1])
    return np.arccos(np.clip(up[:, 1], -1.0, 1.0))


def _angle(a, b):
    """Rotation angle between rotation matrices a and b (..., 3, 3), radians."""
    c = (np.trace(a @ np.swapaxes(b, -1, -2), axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def test_the_tilt_table_interpolates_the_curve_around_the_cycle():
    curve = _rock(bins=32)
    table = tilt_table(curve, size=256)
    assert table.shape == (256, 3, 3)
    # phase (j + 0.5) / 256 against the exact rock there: within the rock's curvature over a bin
    exact = _rock(bins=256)
    assert np.degrees(_angle(table, exact)).max() < 0.05
    # smooth across the cycle's end as inside it
    steps = np.degrees(_angle(table, np.roll(table, 1, axis=0)))
    assert steps.max() < 1.5 * np.median(steps) + 1e-6


def test_following_the_tilt_carries_it_with_the_phase_and_shrinks_the_deviation():
    rng = np.random.default_rng(3)
    n, table = 200, tilt_table(_rock(), size=256)
    before, after = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    k0, k1 = (np.floor(x * 256).astype(int) for x in (before, after))
    heading = axis_rotation("Y", rng.uniform(-np.pi, np.pi, n))
    # on the curve: the phase's step alone moves the tilt, to the curve's at the new phase
    on = follow_tilt(heading @ table[k0], before, after, table, 0.0)
    np.testing.assert_allclose(on, heading @ table[k1], atol=1e-12)
    # off the curve by up to 12 degrees: a fraction of the deviation is removed, about a horizontal axis
    dev = axis_rotation("X", rng.uniform(-0.2, 0.2, n)) @ axis_rotation("Z", rng.uniform(-0.2, 0.2, n))
    R = heading @ dev @ table[k0]
    carried = follow_tilt(R, before, after, table, 0.0)
    off = _off_target(carried, after, table)
    assert off.max() > np.radians(8.0)
    for rate in (0.3, 1.0):
        got = follow_tilt(R, before, after, table, rate)
        np.testing.assert_allclose(got @ np.swapaxes(got, 1, 2), np.broadcast_to(np.eye(3), (n, 3, 3)), atol=1e-12)
        # (arccos near 1 is good to ~1e-8 rad)
        np.testing.assert_allclose(_off_target(got, after, table), (1.0 - rate) * off, atol=1e-7)
        turn = got @ np.swapaxes(carried, 1, 2)
        axis = np.stack([turn[:, 2, 1] - turn[:, 1, 2], turn[:, 0, 2] - turn[:, 2, 0], turn[:, 1, 0] - turn[:, 0, 1]], 1)
        assert np.all(np.abs(axis[:, 1]) < 1e-9)
    # all of it removed: a heading times the curve's tilt at the new phase
    flat = follow_tilt(R, before, after, table, 1.0) @ np.swapaxes(table[k1], 1, 2)
    np.testing.assert_allclose(flat @ UP, np.broadcast_to(UP, (n, 3)), atol=1e-9)


def _cloud(model, rate, frames=40, n=2000):
    """The prior's particles (no image) after ``frames`` steps from an upright start: rotations and phases."""
    dyn = ModelDynamics(model, lambda phase, coeffs: np.zeros((len(phase), 1), np.float32),
                        NoiseLevels(tilt_reversion=rate))
    q = model.sigma_.size
    start = InitialState(coeffs=np.zeros(q), phase=0.1, speed=1.0 / 33.0, root=np.zeros(3),
                         rotation=axis_rotation("Y", 0.4))
    rng = np.random.default_rng(0)
    p = dyn.init(start, n, rng)
    for _ in range(frames):
        p = dyn.propagate(p, rng)
    return p


def test_with_the_pull_the_prior_tilt_follows_the_models_curve(model):
    """No image: the tilt stays by the curve at each particle's phase; without the pull it wanders off."""
    assert model.root_tilt_curve_ is not None
    table = tilt_table(model.root_tilt_curve_)
    pulled, free = _cloud(model, 0.5), _cloud(model, 0.0)
    err_pulled = np.degrees(_off_target(pulled.rotation, pulled.phase, table))
    err_free = np.degrees(_off_target(free.rotation, free.phase, table))
    # the pulled deviation is an AR(1): e' = (1 - k)(e + step), steps of 0.01 rad about two horizontal
    # axes, stationary rms 0.01 sqrt(2 (1 - k)^2 / (1 - (1 - k)^2)) = 0.47 deg at k = 0.5; free, the
    # deviation is a random walk of 40 steps, about 5 deg, and the curve rocks away under it
    assert 0.3 < np.sqrt(np.mean(err_pulled**2)) < 0.65
    assert np.sqrt(np.mean(err_free**2)) > 4.0
    # the heading's own random walk is the same either way
    yaw = [np.arctan2(p.rotation[:, 0, 2], p.rotation[:, 2, 2]) for p in (pulled, free)]
    assert 0.8 < np.std(yaw[0]) / np.std(yaw[1]) < 1.25


def test_a_model_without_the_curve_leaves_the_tilt_free(model):
    """Models saved before the curve was learnt track as they did: the pull needs the curve."""
    old = type(model).from_dict({k: v for k, v in model.to_dict().items() if k != "root_tilt_curve"})
    assert old.root_tilt_curve_ is None
    a, b = _cloud(old, 0.5, frames=5, n=50), _cloud(model, 0.0, frames=5, n=50)
    np.testing.assert_array_equal(a.rotation, b.rotation)


def test_the_tilts_fade_per_second_is_the_same_at_any_frame_rate():
    """The rate is per frame at 30 frames/s: two frames at 60 fade the deviation as much as one at 30."""
    from cyclic_motion.tracking.state import tilt_rate_per_frame

    assert tilt_rate_per_frame(0.1, 30.0) == 0.1     # at the tuning rate, exactly as given
    assert tilt_rate_per_frame(0.1, None) == 0.1
    for fps, frames in ((60.0, 2), (120.0, 4), (15.0, 0.5)):
        r = tilt_rate_per_frame(0.1, fps)
        assert abs((1.0 - r) ** frames - 0.9) < 1e-12
    # the dynamics use it at the problem's frame rate
    dyn = ModelDynamics(type("M", (), {"sigma_": np.ones(2), "root_tilt_curve_": _rock()})(),
                        None, NoiseLevels(tilt_reversion=0.1), fps=60.0)
    assert dyn.tilt_rate == tilt_rate_per_frame(0.1, 60.0) and dyn.tilt_table is not None


def test_the_searchs_hypotheses_stand_as_the_models_pelvis_at_their_phase(problem):
    """The walker search starts from the model's mean walk, its pelvis tilt included; the heading is the one asked."""
    from cyclic_motion.tracking.options import TrackerOptions
    from cyclic_motion.tracking.walker_search import _Scorer, heading_of, heading_rotation

    scorer = _Scorer(problem, TrackerOptions())
    table = scorer.dynamics.tilt_table
    assert table is not None
    heading = np.radians([-150.0, -30.0, 45.0, 170.0])
    phase = np.array([0.05, 0.3, 0.55, 0.8])
    p = scorer.particles(heading, phase, np.zeros((4, 3)), np.ones(4))
    k = np.floor(phase * len(table)).astype(int)
    np.testing.assert_allclose(p.rotation, heading_rotation(heading) @ table[k], atol=1e-12)
    # the model's tilt has no heading of its own: the hypotheses face where they were asked to
    got = np.radians([heading_of(r) for r in p.rotation])
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - heading))), 0.0, atol=np.radians(0.5))
    # and they are tilted: the pelvis is not upright at these phases
    assert np.all(_off_target(heading_rotation(heading), phase, table) > np.radians(3.0))
