"""Re-find: when the filter's evidence falls, the search runs again from that frame and re-seeds the filter."""

import numpy as np

from cyclic_motion.tracking.engine import Tracker
from cyclic_motion.tracking.options import TrackerOptions
from cyclic_motion.tracking.refind import Watch, _Window, refound


def test_watch_flags_a_lasting_drop_not_noise():
    rng = np.random.default_rng(0)
    level = -4.0 + rng.standard_normal(200)
    watch = Watch()
    assert not any(watch.update(e) for e in level)                # noise about a level: never
    flags = [watch.update(e) for e in (-40.0, -45.0, -38.0, -50.0)]
    assert flags == [False, False, False, True]                   # the fourth low frame in a row
    watch.searched()
    # Still low after the search: the next one after the cooldown, against the level before the loss.
    flags = [watch.update(-40.0) for _ in range(12)]
    assert flags.index(True) == watch.cooldown - 1 and np.mean(watch.recent) == -40.0
    watch = Watch()
    # A single bad frame among good ones is not a lost track.
    for e in level[:30]:
        watch.update(e)
    assert not any(watch.update(e) for e in (-40.0, -4.0, -40.0, -4.0, -40.0))


def test_searches_not_taken_thin_out():
    # The evidence falls for good and no search finds a better walker: the searches come after
    # 10, 20, 40, ... frames (not every 10 to the clip's end); a search taken resets the cooldown.
    rng = np.random.default_rng(1)
    watch = Watch()
    for e in -4.0 + rng.standard_normal(30):
        watch.update(e)
    at = []
    for t in range(700):
        if watch.update(-40.0):
            at.append(t)
            watch.searched(taken=False)
    gaps = np.diff(at)
    np.testing.assert_array_equal(gaps[:5], watch.cooldown * 2 ** np.arange(1, 6))
    assert np.all(gaps[5:] == watch.cooldown * 2 ** watch.backoff)
    watch.searched(taken=True)
    assert watch.wait == watch.cooldown


def test_a_window_is_the_clip_from_a_frame(problem):
    w = _Window(problem.frames, 7)
    assert len(w) == len(problem.frames) - 7 and w.shape[1:] == problem.frames.shape[1:]
    np.testing.assert_array_equal(w[0], problem.frames[7])
    np.testing.assert_array_equal(w.colour(3), problem.frames.colour(10))


def test_refound_reseeds_the_filter_where_the_walker_is(problem, truth):
    from cyclic_motion.core.retarget import BVH_TO_BLENDER
    from cyclic_motion.tracking.walker_search import SearchOptions

    tracker = Tracker(problem, TrackerOptions(particles=100, seed=1, threads=1))
    for _ in range(6):
        tracker.step()
    particles, report = refound(tracker, SearchOptions(keep=2, particles=100), seed=1)
    assert particles is not None and len(particles.root) == 100
    # The search from frame 5 finds the walker where the truth has it at frame 5.
    truth_root = truth["root_position"][5] @ BVH_TO_BLENDER.T
    assert np.hypot(*(report["init_position"][:2] - truth_root[:2])) < 0.4
    tracker.reseed(particles)
    tracker.step()                     # the next frame has no previous samples: it still steps
    assert tracker.frame == 7 and np.isfinite(tracker.last_evidence)


def test_a_walker_found_at_another_size_is_not_the_one_tracked():
    from types import SimpleNamespace

    from cyclic_motion.tracking.refind import same_size

    tracked = SimpleNamespace(result=lambda: {"scale": np.r_[np.full(20, 0.8), np.full(10, 1.05)]})
    assert same_size(tracked, 1.05) and same_size(tracked, 1.18) and same_size(tracked, 0.92)
    assert not same_size(tracked, 1.6) and not same_size(tracked, 0.85)   # the last 10 frames count
