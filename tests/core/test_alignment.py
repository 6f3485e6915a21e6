"""Offset alignment against a periodic cubic regression spline reference."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from cyclic_motion.core.alignment import align, best_offset, fit_periodic_spline, periodic_spline_design


def prototype(phase):
    """Asymmetric cycle: channel 0 has one maximum, at phase ORIGIN."""
    return np.column_stack([
        np.sin(2 * np.pi * phase) + 0.4 * np.sin(4 * np.pi * phase + 1.0),
        0.5 * np.cos(2 * np.pi * phase + 0.5),
        0.2 * np.sin(6 * np.pi * phase),
    ])


_GRID = np.arange(100000) / 100000
ORIGIN = float(_GRID[np.argmax(prototype(_GRID)[:, 0])])


def make_sequences(n, seed, missing=0.2, noise=0.05, frames=(600, 1200)):
    rng = np.random.default_rng(seed)
    seqs, periods, offsets = [], [], []
    for _ in range(n):
        p = rng.uniform(100, 150)
        o = rng.uniform(0, p)
        t = np.arange(int(rng.integers(*frames)))
        z = prototype(np.mod((t - o) / p, 1.0)) + noise * rng.standard_normal((t.size, 3))
        z[rng.random(z.shape) < missing] = np.nan
        seqs.append(z)
        periods.append(p)
        offsets.append(o)
    return seqs, np.array(periods), np.array(offsets)


def circular_frame_error(found, true, periods):
    d = np.mod(found - true + periods / 2, periods) - periods / 2
    return np.abs(d)


def test_closed_form_design_matches_scipy_bspline_with_wrapped_knots():
    n = 12
    phase = np.random.default_rng(0).random(500)
    knots = (np.arange(n + 7) - 3) / n
    dense = BSpline.design_matrix(phase, knots, 3).toarray()
    expected = dense[:, :n].copy()
    expected[:, :3] += dense[:, n:]
    data, cols = periodic_spline_design(phase, n)
    mine = np.zeros((phase.size, n))
    np.add.at(mine, (np.repeat(np.arange(phase.size), 4), cols.ravel()), data.ravel())
    np.testing.assert_allclose(mine, expected, atol=1e-12)


def test_spline_fit_reproduces_a_periodic_spline_and_its_smooth_wrap():
    rng = np.random.default_rng(1)
    coef = rng.standard_normal((16, 2))
    phase = rng.random(2000)
    data, cols = periodic_spline_design(phase, 16)
    y = np.einsum("nk,nkm->nm", data, coef[cols])
    valid = (rng.random(y.shape) > 0.3).astype(float)
    spline = fit_periodic_spline(phase, y * valid, valid, 16)
    np.testing.assert_allclose(spline.coef, coef, atol=1e-6)
    # continuity across the wrap: value and slope (one-sided differences)
    eps = 1e-7
    left, zero, right = spline(np.array([1 - eps, 0.0, eps]))
    np.testing.assert_allclose(spline(np.array([1.0 - 1e-12]))[0], zero, atol=1e-9)
    np.testing.assert_allclose((zero - left) / eps, (right - zero) / eps, rtol=1e-3, atol=1e-3)


def test_offsets_recovered_with_stated_phase_origin():
    seqs, periods, offsets = make_sequences(6, seed=2)
    res = align(seqs, periods, phase_channel=0, extremum="max")
    true = np.mod(offsets + ORIGIN * periods, periods)
    assert circular_frame_error(res.offsets, true, periods).max() < 0.75
    assert res.converged
    # phase 0 of the reference is the maximum of channel 0
    grid = np.arange(1000) / 1000
    peak = grid[np.argmax(res.reference(grid)[:, 0])]
    assert min(peak, 1.0 - peak) < 2e-3
    np.testing.assert_allclose(res.reference(grid), prototype(np.mod(grid + ORIGIN, 1.0)), atol=0.03)


def test_alignment_error_decreases_monotonically():
    seqs, periods, _ = make_sequences(10, seed=3, missing=0.4, noise=0.3)
    res = align(seqs, periods, tol=1e-12, max_iter=15)
    errors = np.array(res.errors)
    assert errors.size >= 2
    assert np.all(np.diff(errors) <= 1e-9 * errors[0])


def test_best_offset_finds_a_known_shift_at_quarter_frame_resolution():
    period, offset = 123.4, 57.3
    t = np.arange(800)
    z = prototype(np.mod((t - offset) / period, 1.0))
    found, err = best_offset(z, np.ones_like(z), period, prototype)
    assert abs(found - offset) <= 0.25 * period / np.ceil(period) + 1e-9
    one_frame_off = ((z - prototype(np.mod((t - offset - 1.0) / period, 1.0))) ** 2).sum()
    assert err < 0.05 * one_frame_off


def test_offset_search_keeps_the_current_offset_when_nothing_is_better():
    period = 120.0
    t = np.arange(600)
    z = prototype(np.mod((t - 30.0) / period, 1.0))
    found, _ = best_offset(z, np.ones_like(z), period, prototype, current=30.0)
    assert found == 30.0


@pytest.mark.parametrize("extremum", ["min", "max"])
def test_phase_origin_rule_is_applied(extremum):
    seqs, periods, offsets = make_sequences(3, seed=4, missing=0.0)
    res = align(seqs, periods, phase_channel=1, extremum=extremum)
    grid = np.arange(4000) / 4000
    ch1 = res.reference(grid)[:, 1]
    pick = np.argmin if extremum == "min" else np.argmax
    idx = pick(ch1)
    assert min(idx, grid.size - idx) <= 4
