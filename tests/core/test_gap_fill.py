"""The sharper fill: the cross-channel conditional on data of known covariance, the carry across gaps,
and the fill on shipped CMU walks against linear interpolation, per gap kind."""

import os

import numpy as np
import pytest

from cyclic_motion.core.gap_fill import carry_into_gaps, cross_channel_conditional
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")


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


@pytest.mark.parametrize("lengths, median_bound", [((1, 6), 0.8), ((12, 37), 0.8)])  # 1-5 frames; 0.1-0.3 s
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
        lin = gappy.angles.copy()
        for a in np.flatnonzero(full.any(axis=0)):
            ok = ~full[:, a]
            lin[:, a] = np.interp(np.arange(seq.n_frames), np.flatnonzero(ok), lin[ok, a])
        ratios.append(_rmse(filled, seq.angles, full) / _rmse(lin, seq.angles, full))
    assert max(ratios) <= 1.0  # never worse than linear interpolation on any walk
    assert np.median(ratios) <= median_bound
