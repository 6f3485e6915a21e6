"""The tracker's dynamics with their compiled parts equal the numpy definitions bit for bit."""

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
