"""Cycle length by eq. (1): synthetic signals of known period and the shipped CMU walks."""

import os

import numpy as np
import pytest

from cyclic_motion.core import period
from cyclic_motion.core.errors import SequenceError
from cyclic_motion.core.period import default_period_range, estimate_period, fractional_stn, stn_curve

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")
WALKS = ("07_01", "07_02", "07_03", "07_06", "07_12", "02_01")


def gait_signal(n_frames, period, m=6, noise=0.1, missing=0.0, seed=0):
    """Multi-harmonic angles with a known (fractional) period, white noise and random gaps."""
    rng = np.random.default_rng(seed)
    phase = np.arange(n_frames) / period
    cols = []
    for a in range(m):
        amp = rng.uniform(0.3, 1.0, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        cols.append(sum(amp[h] * np.sin(2 * np.pi * (h + 1) * phase + ph[h]) for h in range(3)))
    z = np.column_stack(cols) + noise * rng.standard_normal((n_frames, m))
    z[rng.random(z.shape) < missing] = np.nan
    return z


def knee_event_period(seq):
    """The independent gait-event estimate for a MotionSequence."""
    return period.knee_event_period(seq.angles, seq.channels, seq.fps)


def test_white_noise_scores_about_one_everywhere():
    z = np.random.default_rng(1).standard_normal((3000, 4))
    curve = stn_curve(z, np.arange(50, 251))
    per_angle = curve.per_channel[curve.admissible]
    assert abs(np.nanmean(per_angle) - 1.0) < 0.05
    # no period stands out in noise: the summed curve stays near m = 4
    assert np.nanmax(curve.total) < 4 * 1.6


@pytest.mark.parametrize("missing", [0.0, 0.2, 0.4])
@pytest.mark.parametrize("period", [97.3, 126.37, 171.8])
def test_known_fractional_period_within_one_frame(period, missing):
    z = gait_signal(int(5 * period), period, missing=missing, seed=int(period * 10))
    est = estimate_period(z, 120.0)
    assert abs(est.period - period) < 1.0
    assert est.curve.total.shape == est.curve.periods.shape == (201,)


def test_refinement_is_sub_frame_on_long_sequences():
    z = gait_signal(5000, 126.37, missing=0.2, seed=3)
    est = estimate_period(z, 120.0)
    assert abs(est.period - 126.37) < 0.05
    assert est.stn_peak >= np.nanmax(est.curve.total)


def test_long_sequence_with_fractional_period_does_not_pick_a_multiple():
    # 57 cycles of 123.4 frames: the integer fold at 123 drifts 23 frames over the
    # sequence, the fold at 247 only 6, so the integer curve peaks at 2P
    z = gait_signal(7000, 123.4, missing=0.2, seed=12)
    curve = stn_curve(z, np.arange(50, 251))
    assert curve.periods[np.nanargmax(curve.total)] > 240
    assert abs(estimate_period(z, 120.0).period - 123.4) < 0.1


def test_fractional_fold_equals_ordinary_fold_at_integer_period():
    z = gait_signal(700, 130.0, missing=0.1, seed=4)
    curve = stn_curve(z, [120, 130, 140])
    assert fractional_stn(z, 130.0) == pytest.approx(curve.total[1], rel=1e-10)


def test_short_walk_does_not_pick_twice_the_period():
    # 2.4 cycles: without the coverage rule, periods near T/2 would win
    z = gait_signal(300, 125.0, noise=0.2, seed=5)
    est = estimate_period(z, 120.0)
    assert abs(est.period - 125.0) < 1.0
    long = est.curve.periods > 0.75 * 300
    assert not est.curve.admissible[long].any()


def test_candidate_range_scales_with_fps():
    assert default_period_range(30.0) == (12.5, 62.5)
    z = gait_signal(200, 31.4, seed=6)  # 30 fps walk
    assert abs(estimate_period(z, 30.0).period - 31.4) < 1.0


def test_fewer_than_two_cycles_is_an_error():
    z = gait_signal(180, 125.0, seed=7)
    with pytest.raises(SequenceError, match="two cycles"):
        estimate_period(z, 120.0, name="short.bvh")


def test_bad_values_are_domain_errors():
    z = gait_signal(600, 125.0, seed=8)
    with pytest.raises(SequenceError, match="no channel varies"):
        estimate_period(np.ones((600, 3)), 120.0)
    with pytest.raises(SequenceError, match="no channel varies"):
        estimate_period(np.full((600, 3), np.nan), 120.0)
    bad = z.copy()
    bad[17, 2] = np.inf
    with pytest.raises(SequenceError, match="frame 17"):
        estimate_period(bad, 120.0)


def test_constant_and_empty_channels_are_left_out_of_the_sum():
    z = gait_signal(600, 125.0, seed=9)
    extra = np.column_stack([z, np.zeros(600), np.full(600, np.nan)])
    est = estimate_period(extra, 120.0)
    assert abs(est.period - 125.0) < 1.0
    assert est.curve.used.tolist() == [True] * 6 + [False, False]
    assert np.isnan(est.curve.per_channel[:, 6:]).all()


@pytest.mark.parametrize("name", WALKS)
def test_shipped_cmu_walks_agree_with_knee_flexion_spacing(name):
    from cyclic_motion.core.mocap_io import read_sequence

    seq = read_sequence(os.path.join(MOCAP, f"{name}.bvh"))
    est = estimate_period(seq.angles, seq.fps, channels=seq.channels)
    assert abs(est.period - knee_event_period(seq)) <= 2.0
    assert 95 <= est.period <= 160  # human walking at 120 fps: 0.8-1.3 s per cycle


def test_shipped_run_is_too_short():
    from cyclic_motion.core.mocap_io import read_sequence

    seq = read_sequence(os.path.join(MOCAP, "09_01.bvh"))
    with pytest.raises(SequenceError, match="two cycles"):
        estimate_period(seq.angles, seq.fps, name="09_01.bvh")
