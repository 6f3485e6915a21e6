"""The particle filter on the first 30 frames of the shipped footage (subject 02, not in the model).

Bounds were measured on this clip with seeds 0-2 at N = 500 and the default
options (max per-frame MPJPE 140-152 mm, pelvis depth error <= 0.17 m, phase
error <= 0.020 cycles, phase advance error <= 0.0041 cycles/frame; without the
head row 179-275 mm and 0.30 m) and set with a margin; the benchmark
(benchmarks/bench_track.py) measures the tracker on other footage, at N = 10^4.
"""

import dataclasses

import numpy as np
import pytest

from cyclic_motion.core import metrics
from cyclic_motion.core.errors import TrackingError
from cyclic_motion.core.model_bound import model_bound
from cyclic_motion.tracking.engine import Progress, Tracker, systematic_resample
from cyclic_motion.tracking.options import TrackerOptions

N = 500


#: The sample footage is the tracker's own cylinder body, which has no hair: hair 0, as for a bald
#: walker (the allowance costs 16-35 mm on it at N = 500-2000; docs/TUNING_LOG.md).
BALD = {"hair": 0.0}


def _run(problem, **kw):
    tracker = Tracker(problem, TrackerOptions(particles=N, **{**BALD, **kw}))
    progress = list(tracker.run())
    assert all(isinstance(p, Progress) for p in progress) and len(progress) == len(problem.frames)
    return tracker.result()


@pytest.fixture(scope="module")
def tracked(problem):
    return _run(problem, seed=0)


def _depth(truth, joints):
    return (joints[:, 0] @ truth["R"].T + truth["t"])[:, 2]


def test_systematic_resampling_is_proportional_and_seeded():
    w = np.array([0.5, 0.25, 0.125, 0.125])
    idx = systematic_resample(np.repeat(w, 250) / 250, np.random.default_rng(3))
    counts = np.bincount(idx // 250, minlength=4)
    np.testing.assert_array_equal(counts, [500, 250, 125, 125])
    a = systematic_resample(w, np.random.default_rng(1))
    b = systematic_resample(w, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)


def test_filter_stays_locked_and_depth_bounded(tracked, truth):
    F = len(tracked["joints"])
    err = metrics.per_frame_error(tracked["joints"], truth["joints"][:F])
    assert err.max() < 220.0, err.round()
    depth = np.abs(_depth(truth, tracked["joints"]) - _depth(truth, truth["joints"][:F]))
    assert depth.max() < 0.25, depth.round(3)
    assert tracked["spread"].shape == (F,) and np.all(tracked["spread"] > 0)
    assert np.all((tracked["ess"] > 0) & (tracked["ess"] <= 1))


def test_posterior_phase_follows_the_true_phase_advance(tracked, model, truth):
    _, true_phase = model_bound(model, truth)
    F = len(tracked["phase"])
    assert metrics.phase_error(tracked["phase"], true_phase[:F]) < 0.08
    # The advance per frame (cycles) matches the walker's.
    adv = np.mod(np.diff(tracked["phase"]) - np.diff(true_phase[:F]) + 0.5, 1.0) - 0.5
    assert np.abs(adv).mean() < 0.02


def test_same_seed_same_result_other_seed_differs(problem, tracked):
    again = _run(problem, seed=0)
    for k in ("joints", "angles", "phase", "spread"):
        np.testing.assert_array_equal(again[k], tracked[k])
    other = _run(problem, seed=1)
    assert not np.array_equal(other["joints"], tracked["joints"])


def test_threads_and_blocks_do_not_change_the_result(problem, tracked):
    # Blocks of 128 particles on 1 and 3 threads (the fixture: 500 in one block, default threads).
    for threads in (1, 3):
        other = _run(problem, seed=0, block=128, threads=threads)
        for k in ("joints", "angles", "phase", "spread", "ess", "occluded"):
            np.testing.assert_array_equal(other[k], tracked[k], err_msg=f"{k}, {threads} threads")



def test_the_warm_up_after_frame_0_leaves_the_run_as_it_was(problem, tracked, monkeypatch):
    # Tracker._warm_up steps and weighs two particles after frame 0 to load frame 1's kernels; it must
    # not touch the tracker's random stream, samples or cloud. Without it, the same run to the last bit.
    calls = []
    real = Tracker._warm_up
    monkeypatch.setattr(Tracker, "_warm_up", lambda self: calls.append(self.frame) or real(self))
    again = _run(problem, seed=0)
    assert calls == [0]
    monkeypatch.setattr(Tracker, "_warm_up", lambda self: calls.append("skipped"))
    without = _run(problem, seed=0)
    assert calls == [0, "skipped"]
    for k in ("joints", "angles", "phase", "spread", "ess", "occluded", "scale", "log_evidence"):
        np.testing.assert_array_equal(without[k], again[k], err_msg=k)
        np.testing.assert_array_equal(without[k], tracked[k], err_msg=k)


def test_the_dynamics_halves_do_not_depend_on_threads_or_blocks(problem):
    # From DYNAMICS_HALVES particles on the dynamics run in two halves with their own streams: one thread
    # and blocks of 1024 give what two threads and blocks of 512 give, and every half's particles move.
    from cyclic_motion.tracking.engine import DYNAMICS_HALVES

    runs = []
    for threads, block in ((1, 1024), (2, 512)):
        tracker = Tracker(problem, TrackerOptions(particles=DYNAMICS_HALVES + 52, seed=2, threads=threads,
                                                block=block, **BALD))
        for _ in range(4):
            tracker.step()
        runs.append((tracker.result(), tracker.particles))
    (a, pa), (b, pb) = runs
    for k in ("joints", "angles", "phase", "spread", "ess"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    np.testing.assert_array_equal(pa.root, pb.root)
    np.testing.assert_array_equal(pa.feet, pb.feet)
    half = len(pa.root) // 2
    assert np.ptp(pa.phase[:half]) > 0 and np.ptp(pa.phase[half:]) > 0

def test_baselines_run_and_no_model_is_worse(problem, truth, tracked):
    F = len(tracked["joints"])
    prior = _run(problem, seed=0, baseline="prior-only")
    assert np.isnan(prior["sigma0"])             # no image term was set up
    free = _run(problem, seed=0, baseline="no-model")
    assert free["angles"].shape[1] == len(free["channels"]) < 90
    e = {k: metrics.mpjpe(r["joints"], truth["joints"][:F]) for k, r in
         (("tracker", tracked), ("no-model", free))}
    assert e["tracker"] < e["no-model"], e


def test_prior_only_does_not_look_at_the_image(problem):
    # Same run on blank frames: nothing of the image may reach the prior-only
    # baseline (an earlier version still applied the silhouette term to it).
    from cyclic_motion.tracking.frames import FrameSource

    blank = dataclasses.replace(problem, frames=FrameSource(np.zeros((*problem.frames.shape, 3), np.uint8)))
    seen = _run(problem, seed=0, baseline="prior-only")
    blind = _run(blank, seed=0, baseline="prior-only")
    for k in ("joints", "phase", "ess"):
        np.testing.assert_array_equal(seen[k], blind[k], err_msg=k)
    # Without the ground term nothing weighs the particles at all.
    flat = _run(problem, seed=0, baseline="prior-only", ground=False)
    np.testing.assert_allclose(flat["ess"], 1.0)


def test_bad_settings_are_domain_errors(problem):
    for kw in ({"particles": 0}, {"particles": -5}, {"baseline": "nope"}, {"temper": 0.0}, {"threads": 0}):
        with pytest.raises(TrackingError):
            Tracker(problem, TrackerOptions(**{"particles": 10, **kw}))


def test_planted_foot_moves_the_root_as_the_walker_moved(problem, truth):
    # The true joint angles alone (no root) and the planted-foot rule give the walker's
    # travel: measured on this clip 2.334 m against the true 2.328 m, 2.4 mm RMS per frame.
    from cyclic_motion.core.rotations import euler_to_matrix

    tracker = Tracker(problem, TrackerOptions(particles=4))
    contact = tracker.dynamics.contact
    channels = [str(c) for c in truth["channels"]]
    angles = truth["angles"][:, [channels.index(c) for c in tracker.channels]]
    rotation = euler_to_matrix(truth["root_rotation"], "ZYX")
    feet = contact.points(angles, rotation)                                   # (2 S, 3, F)
    step = np.array([contact.displacement(feet[..., t:t + 1], feet[..., t + 1:t + 2], rotation[t + 1:t + 2])[0]
                     for t in range(len(angles) - 1)])
    true = np.diff(truth["root_position"], axis=0)
    true[:, 1] = 0.0
    travel = np.linalg.norm(true.sum(axis=0))
    assert abs(np.linalg.norm(step.sum(axis=0)) - travel) < 0.02 * travel
    assert np.sqrt(((step - true) ** 2).sum(axis=1).mean()) < 0.006


def test_without_gait_the_root_takes_the_papers_random_walk(problem):
    # gait off: the root's increments are N(0, root_step^2) per axis, whatever the legs do;
    # with gait (foot contact) every particle's step is the planted displacement plus a smaller noise.
    from cyclic_motion.tracking.state import NoiseLevels

    still = NoiseLevels(coeff_step=0.0, phase_step=0.0, speed_step=0.0, gait_root_step=0.0,
                        rotation_step=(0.0, 0.0, 0.0), scale_step=0.0)
    n = 2000
    free = Tracker(problem, TrackerOptions(particles=n, gait=False)).dynamics
    assert free.contact is None
    rng = np.random.default_rng(4)
    p = free.init(problem.start, n, rng)
    d = free.propagate(p, rng).root - p.root
    assert np.abs(d.mean(axis=0)).max() < 4 * 0.04 / np.sqrt(n)
    np.testing.assert_allclose(d.std(axis=0), 0.04, rtol=0.08)
    planted = Tracker(problem, TrackerOptions(particles=64, noise=still)).dynamics
    p = planted.init(problem.start, 64, rng)
    q = planted.propagate(p, rng)
    step = planted.planted(p, q)
    # A body S times the skeleton's size is carried S times as far by its planted foot.
    assert p.scale.std() > 0.02 and np.array_equal(q.scale, p.scale)
    np.testing.assert_allclose(q.root - p.root, p.scale[:, None] * step, atol=1e-12)
    assert np.all(np.linalg.norm(step, axis=1) > 0.005) and np.all(step[:, 1] == 0)


def test_steps_give_a_partial_result_that_matches_the_full_run(problem, tracked):
    tracker = Tracker(problem, TrackerOptions(particles=N, seed=0, **BALD))
    with pytest.raises(TrackingError, match="no frame"):
        tracker.result()
    for _ in range(7):
        tracker.step()
    part = tracker.result()
    assert tracker.frame == 7 and part.n_frames == 7 and bool(part["partial"])
    for k in ("joints", "angles", "phase", "spread", "ess"):
        np.testing.assert_array_equal(part[k], tracked[k][:7], err_msg=k)
    for _ in tracker.run():
        pass
    assert tracker.done and not bool(tracker.result()["partial"])
    with pytest.raises(TrackingError, match="all"):
        tracker.step()


def test_baselines_are_term_sets(problem):
    assert Tracker(problem, TrackerOptions(particles=8)).term_names == (
        "appearance", "silhouette", "ground", "feet_row", "head_row")
    assert Tracker(problem, TrackerOptions(particles=8, baseline="prior-only")).term_names == ("ground",)
    assert Tracker(problem, TrackerOptions(particles=8, silhouette=False)).term_names == ("appearance", "ground")
    free = Tracker(problem, TrackerOptions(particles=8, baseline="no-model"))
    assert free.term_names == ("appearance", "silhouette", "ground", "feet_row", "head_row")
    assert type(free.dynamics).__name__ == "AngleDynamics"


def test_result_records_the_options_used(tracked):
    import json

    opts = json.loads(str(tracked["options"]))
    assert opts["particles"] == N and opts["seed"] == 0 and opts["temper"] == 0.1
    assert opts["noise"]["root_step"] == 0.04 and opts["gait"] is True
    assert list(tracked["terms"]) == ["appearance", "silhouette", "ground", "feet_row", "head_row"]


def test_the_feet_cache_gives_the_dynamics_of_the_full_feet(problem):
    # The cache keeps each foot's lowest sample and its row (FootContact.candidates): the same
    # step, bit for bit, as the feet's 2 S samples recomputed from the pose; and those samples are
    # each foot's lowest (the flight phase's stance heights read them).
    dyn = Tracker(problem, TrackerOptions(particles=300)).dynamics
    p = dyn.init(problem.start, 300, np.random.default_rng(2))
    full = dyn.feet(p)                                                        # (2 S, 3, N)
    S = full.shape[0] // 2
    heights = full[:, 1].reshape(2, S, -1)
    np.testing.assert_array_equal(p.feet_rows.T, heights.argmin(axis=1) + np.array([[0], [S]]))
    np.testing.assert_array_equal(p.feet[..., 1].T, heights.min(axis=1))
    assert np.array_equal(dyn.contact.lowest_candidate(np.moveaxis(p.feet, 0, 1)), dyn.contact.lowest(full))
    cached = dyn.propagate(p, np.random.default_rng(3))
    fresh = dyn.propagate(dataclasses.replace(p, feet=None, feet_rows=None), np.random.default_rng(3))
    for f in dataclasses.fields(cached):
        a, b = getattr(cached, f.name), getattr(fresh, f.name)
        assert (a is None and b is None) or np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f.name
