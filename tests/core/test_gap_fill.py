"""The sharper fill: the cross-channel conditional on data of known covariance, the carry across gaps,
the in-sequence regression on a known linear relation and its distance weight, and the fill on
shipped CMU walks against linear interpolation, per gap kind."""

import os

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from cyclic_motion.core import model as model_module
from cyclic_motion.core.gap_fill import (carry_into_gaps, cross_channel_conditional, in_sequence_regression,
                                         regression_fill)
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")
PERIOD = 120.0  # frames per cycle of the synthetic channels


def test_conditional_reaches_the_known_conditional_spread():
    # 4 channels with correlation 0.9: a missing entry given the 3 others has conditional
    # variance 1 - c' C^-1 c; filling with zeros (the prior mean) leaves variance 1
    rng = np.random.default_rng(0)
    cov = 0.1 * np.eye(4) + 0.9
    x = rng.multivariate_normal(np.zeros(4), cov, size=3000)
    observed = rng.random(x.shape) > 0.2
    filled, est = cross_channel_conditional(x, observed, shrink=0.0)
    np.testing.assert_array_equal(filled[observed], x[observed])
    miss_one = (~observed).sum(axis=1) == 1  # frames where one channel is missing: the textbook case
    err = (filled - x)[~observed & miss_one[:, None]]
    c = cov[0, 1:]
    expected = np.sqrt(1.0 - c @ np.linalg.solve(cov[1:, 1:], c))
    assert abs(np.sqrt(np.mean(err**2)) / expected - 1) < 0.1
    assert np.abs(est - cov).max() < 0.1


def test_carry_is_linear_between_the_borders_and_fades_at_open_ends():
    t = np.arange(100.0)
    truth = np.column_stack([0.5 + 0.01 * t, np.sin(t / 9)])
    z = truth.copy()
    z[20:40, 0] = np.nan  # interior gap: a linear error is carried exactly
    z[90:, 1] = np.nan    # open at the end: the border error fades
    pred = np.zeros_like(z)
    pred[:, 1] = truth[:, 1] - 0.2
    corr = carry_into_gaps(z, pred, tau=5.0)
    np.testing.assert_allclose((pred + corr)[20:40, 0], truth[20:40, 0], atol=1e-12)
    assert corr[90, 1] == pytest.approx(0.2 * np.exp(-(1 / 5.0) ** 2))
    assert corr[99, 1] == pytest.approx(0.2 * np.exp(-(10 / 5.0) ** 2)) and (corr[~np.isnan(z)] == 0).all()


@pytest.fixture(scope="module")
def walk_model():
    train = [read_sequence(os.path.join(MOCAP, f"{n}.bvh")) for n in ("07_01", "07_02", "07_03", "07_06")]
    return CyclicMotionModel().fit(train)


def scattered_gaps(shape, lengths, cover, rng):
    """Gaps of random length at random places (one observed frame apart, off the ends) on a third of the channels."""
    n, m = shape
    mask = np.zeros(shape, dtype=bool)
    for a in rng.choice(m, size=m // 3, replace=False):
        while mask[:, a].sum() < cover * n:
            length = int(rng.integers(*lengths))
            s = int(rng.integers(1, n - 1 - length))
            if not mask[s - 1: s + length + 1, a].any():
                mask[s: s + length, a] = True
    return mask


def _rmse(a, b, mask):
    return np.sqrt(np.mean((a[mask] - b[mask]) ** 2))


def _linear(angles, mask):
    """Linear interpolation across the ``mask`` entries of each channel."""
    lin = angles.copy()
    for a in np.flatnonzero(mask.any(axis=0)):
        ok = ~mask[:, a]
        lin[:, a] = np.interp(np.arange(len(lin)), np.flatnonzero(ok), lin[ok, a])
    return lin


# 1-5 frames (measured 0.38 / 0.41; 0.50 / 0.49 before the regression's own border error was
# carried into the gaps); 0.1-0.3 s (measured 0.30 / 0.33)
@pytest.mark.parametrize("lengths, median_bound", [((1, 6), 0.45), ((12, 37), 0.45)])
def test_fill_against_linear_interpolation_on_short_and_isolated_gaps(walk_model, lengths, median_bound):
    # gaps covering 25 % of the frames of a third of the moving channels, on two walks the model has not seen
    ratios = []
    for name in ("07_12", "02_01"):
        seq = read_sequence(os.path.join(MOCAP, f"{name}.bvh"))
        moving = np.ptp(seq.angles, axis=0) > 1e-6
        mask = scattered_gaps((seq.n_frames, int(moving.sum())), lengths, 0.25, np.random.default_rng(len(name)))
        full = np.zeros(seq.angles.shape, dtype=bool)
        full[:, moving] = mask
        gappy = seq.copy()
        gappy.angles[full] = np.nan
        filled = walk_model.fill(gappy).angles
        np.testing.assert_array_equal(filled[~full], seq.angles[~full])
        lin = _linear(gappy.angles, full)
        ratios.append(_rmse(filled, seq.angles, full) / _rmse(lin, seq.angles, full))
    assert max(ratios) <= 1.0  # never worse than linear interpolation on any walk
    assert np.median(ratios) <= median_bound


def related_channels(seed, n_frames=600, noise=0.02):
    """Six smooth random channels, a seventh = a known combination of two of them + a phase term + noise."""
    rng = np.random.default_rng(seed)
    x = gaussian_filter1d(rng.standard_normal((n_frames, 6)), 8.0, axis=0) * 8.0
    phase = np.mod(np.arange(n_frames) / PERIOD, 1.0)
    y = 0.8 * x[:, 0] - 0.5 * x[:, 3] + 0.3 * np.cos(2 * np.pi * phase) + noise * rng.standard_normal(n_frames)
    return np.column_stack([x, y]), phase


def test_regression_recovers_a_known_relation_across_a_long_gap():
    data, phase = related_channels(0)
    observed = np.ones(data.shape, dtype=bool)
    observed[200:380, 6] = False  # 30 % of the frames, 1.5 cycles
    estimate = np.where(observed, data, 0.0)
    predicted, fitted, cv_mse = in_sequence_regression(estimate, observed, phase, np.ones(7, dtype=bool))
    assert fitted.tolist() == [False] * 6 + [True]
    assert np.isinf(cv_mse[:6]).all() and cv_mse[6] < 0.05**2  # the noise is 0.02
    gap = ~observed[:, 6]
    err = np.sqrt(np.mean((predicted[gap, 6] - data[gap, 6]) ** 2))
    spread = data[gap, 6].std()
    assert err < 0.1 * spread and err < 0.05  # the noise is 0.02
    np.testing.assert_array_equal(predicted[:, :6], estimate[:, :6])


def test_regression_uses_only_the_given_regressors():
    data, phase = related_channels(1)
    observed = np.ones(data.shape, dtype=bool)
    observed[200:380, 6] = False
    estimate = np.where(observed, data, 0.0)
    # without channel 0 the relation cannot be recovered: the error grows to the part channel 0 carries
    regressors = np.array([False, True, True, True, True, True, True])
    predicted, _, _ = in_sequence_regression(estimate, observed, phase, regressors)
    gap = ~observed[:, 6]
    err = np.sqrt(np.mean((predicted[gap, 6] - data[gap, 6]) ** 2))
    assert err > 0.5 * (0.8 * data[gap, 0]).std()


def test_too_few_observed_frames_get_no_regression():
    data, phase = related_channels(2, n_frames=80)
    observed = np.ones(data.shape, dtype=bool)
    observed[10:45, 6] = False  # 45 observed frames: fewer than 5 folds of 10
    _, fitted, _ = in_sequence_regression(np.where(observed, data, 0.0), observed, phase, np.ones(7, bool))
    assert not fitted.any()


def test_carry_with_a_fade_decays_each_border_error_with_its_distance():
    t = np.arange(100.0)
    truth = np.column_stack([np.sin(t / 9), np.cos(t / 7)])
    z = truth.copy()
    z[20:60, 0] = np.nan   # interior gap of 40 frames
    z[90:, 1] = np.nan     # open at the end: the fade does not change the one-sided case
    pred = truth - np.array([0.3, 0.2])
    pred[60, 0] = truth[60, 0] + 0.1   # the two borders' errors differ: +0.3 before, -0.1 after
    corr = carry_into_gaps(z, pred, tau=5.0, fade=10.0)
    d_p, d_n = t[20:60] - 19, 60 - t[20:60]
    lam = d_p / 41.0
    expected = (1 - lam) * 0.3 * np.exp(-d_p / 10.0) - lam * 0.1 * np.exp(-d_n / 10.0)
    np.testing.assert_allclose(corr[20:60, 0], expected, atol=1e-12)
    assert abs(corr[40, 0]) < 0.3 * np.exp(-2.0)   # the middle keeps little of either border
    np.testing.assert_allclose(corr[:, 1], carry_into_gaps(z, pred, tau=5.0)[:, 1])
    assert (corr[~np.isnan(z)] == 0).all()


def test_regression_fill_meets_the_data_at_the_gap_ends_and_regresses_inside():
    data, phase = related_channels(3)
    z = data.copy()
    z[200:380, 6] = np.nan
    estimate = np.where(np.isnan(z), 0.0, z)  # a poor fill: the prior mean
    pred = np.zeros_like(z)
    out = regression_fill(z, estimate, pred, phase, PERIOD)
    ok = ~np.isnan(z)
    np.testing.assert_array_equal(out[ok], z[ok])
    gap = slice(200, 380)
    assert np.sqrt(np.mean((out[gap, 6] - data[gap, 6]) ** 2)) < 0.05   # the noise is 0.02
    # the regression's error at the bordering frames is carried in: next to the ends the fill
    # is as close to the data as the neighbouring observed frame is
    for inside, border in ((200, 199), (379, 380)):
        assert abs(out[inside, 6] - data[inside, 6]) < abs(data[inside, 6] - data[border, 6]) + 0.05


def contiguous_gaps(seq, seed):
    """One gap of 30 % of the frames on each of a third of the moving channels (off the ends)."""
    rng = np.random.default_rng(seed)
    moving = np.flatnonzero(np.ptp(seq.angles, axis=0) > 1e-6)
    mask = np.zeros(seq.angles.shape, dtype=bool)
    length = int(round(0.3 * seq.n_frames))
    for a in rng.choice(moving, size=len(moving) // 3, replace=False):
        s = int(rng.integers(1, seq.n_frames - 1 - length))
        mask[s: s + length, a] = True
    return mask


@pytest.mark.parametrize("name", ["07_12", "02_01"])
def test_regression_sharpens_the_fill_of_long_gaps_on_cmu_walks(walk_model, name, monkeypatch):
    seq = read_sequence(os.path.join(MOCAP, f"{name}.bvh"))
    mask = contiguous_gaps(seq, seed=7)
    gappy = seq.copy()
    gappy.angles[mask] = np.nan
    filled = walk_model.fill(gappy).angles
    np.testing.assert_array_equal(filled[~mask], seq.angles[~mask])
    lin = _linear(gappy.angles, mask)
    monkeypatch.setattr(model_module, "FILL_REGRESSION_ROUNDS", 0)
    without = walk_model.fill(gappy).angles
    ours, before, linear = (_rmse(f, seq.angles, mask) for f in (filled, without, lin))
    assert ours < before  # the regression sharpens the fill of stages 1 + 2 (measured 0.87 / 0.76 of it)
    assert ours < 0.3 * linear  # measured 0.26 / 0.15
