"""The tracker's compiled dynamics, pixels and joint spread equal their numpy definitions bit for bit."""

from dataclasses import fields, replace

import numpy as np

from cyclic_motion.tracking.engine import Tracker
from cyclic_motion.tracking.options import TrackerOptions


def test_compiled_foot_contact_and_flight_give_numpys_particles(problem):
    # One step of ModelDynamics.propagate from a cloud with runners in the air and on the ground,
    # unknown (NaN) velocities and rising roots: with the compiled foot contact and flight update
    # (the tracker's) and with numpy's (the definitions), from the same random stream.
    tracker = Tracker(problem, TrackerOptions(particles=600, threads=1))
    tracker.step()
    dyn = tracker.dynamics
    assert dyn.flight and dyn.compiled_flight is not None and dyn.contact._planted is not None
    rng = np.random.default_rng(11)
    p = tracker.particles
    n = len(p.root)
    velocity = np.column_stack([0.02 * rng.standard_normal(n), rng.uniform(-0.03, 0.04, n),
                                0.02 * rng.standard_normal(n)])
    velocity[rng.random(n) < 0.2] = np.nan
    airborne = rng.random(n) < 0.3
    root = p.root + np.column_stack([np.zeros(n), rng.uniform(-0.05, 0.08, n), np.zeros(n)])
    p = replace(p, velocity=velocity, airborne=airborne, root=root)

    compiled = dyn.propagate(p, np.random.default_rng(3))
    saved = dyn.compiled_flight, dyn.contact._lowest, dyn.contact._planted
    dyn.compiled_flight = dyn.contact._lowest = dyn.contact._planted = None
    try:
        plain = dyn.propagate(p, np.random.default_rng(3))
    finally:
        dyn.compiled_flight, dyn.contact._lowest, dyn.contact._planted = saved
    for f in fields(plain):
        a, b = getattr(compiled, f.name), getattr(plain, f.name)
        assert (a is None) == (b is None), f.name
        if a is not None:
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), f.name
    # The step met take-offs, landings, runners staying up and walkers staying down.
    assert (plain.airborne & ~airborne).any() and (~plain.airborne & airborne).any()
    assert (plain.airborne & airborne).any() and (~plain.airborne & ~airborne).any()


def test_compiled_pixels_and_joint_spread_are_numpys():
    # likelihood.project of float32 points (compiled) and the engine's joint spread against their
    # numpy expressions, bit for bit, on random points including some behind or at the camera.
    from cyclic_motion.tracking.engine import joint_spread
    from cyclic_motion.tracking.likelihood import project

    rng = np.random.default_rng(12)
    K = np.array([[800.0, 0.0, 321.5], [0.0, 790.0, 243.25], [0.0, 0.0, 1.0]])
    P = rng.normal(0.0, 1.0, (12, 2, 3, 333)).astype(np.float32)
    P[:, :, 2] += 4.0
    P[0, 0, 2, :5] = [0.0, -0.0, -1.0, 1e-30, np.inf]
    u, v, z = project(K, P)
    with np.errstate(divide="ignore", invalid="ignore"):
        iz = np.float32(1.0) / P[..., 2, :]
    for got, c, f, k in ((u, P[..., 0, :], K[0, 0], K[0, 2]), (v, P[..., 1, :], K[1, 1], K[1, 2])):
        want = np.multiply(np.float32(f), c)
        want *= iz
        want += np.float32(k)
        assert got.dtype == np.float32 and np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(z, P[..., 2, :])

    J = rng.normal(0.0, 1.0, (15, 3, 1001)).astype(np.float32)
    mean = J.astype(np.float64).mean(axis=2) + 0.01
    want = ((J - mean[..., None]) ** 2).sum(axis=1).mean(axis=0)
    assert np.array_equal(joint_spread(J, mean), want)
