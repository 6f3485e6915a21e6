"""Functional PCA with missing data (steps 1-9) on cycles of known mean and components."""

import numpy as np
import pytest

from cyclic_motion.core import fourier
from cyclic_motion.core.errors import ModelError
from cyclic_motion.core.fpca import choose_components, dissect, fpca, top_singular

M, NF, TS = 4, 9, 64


def known_model(seed, q=2):
    """Band-limited mean and orthonormal components (in coefficient space)."""
    rng = np.random.default_rng(seed)
    decay = np.exp(-np.arange(NF) / 3.0)
    mean = rng.standard_normal((M, NF)) * decay
    basis, _ = np.linalg.qr(rng.standard_normal((M * NF, q)) * np.tile(decay, M)[:, None])
    return mean, basis.T.reshape(q, M, NF)


def cycles_from(mean, comps, scores, noise, missing, seed):
    rng = np.random.default_rng(seed)
    coef = mean + np.einsum("nq,qmf->nmf", scores, comps)
    x = coef @ fourier.synthesis_matrix(TS, NF) + noise * rng.standard_normal((scores.shape[0], M, TS))
    full = x.copy()
    # contiguous gaps (occlusions) in random cycles and channels
    for _ in range(int(missing * scores.shape[0] * M)):
        n, a, s = rng.integers(scores.shape[0]), rng.integers(M), rng.integers(TS)
        x[n, a, s: s + TS // 3] = np.nan
    return x, full


def test_fourier_basis_is_orthonormal_and_derivatives_are_exact():
    a = fourier.analysis_matrix(TS, NF)
    s = fourier.synthesis_matrix(TS, NF)
    np.testing.assert_allclose(s @ a, np.eye(NF), atol=1e-12)
    x = np.linspace(0, 1, 7)
    k = 3
    d1 = fourier.basis(x, 2 * k + 1, deriv=1)[:, 2 * k - 1]
    np.testing.assert_allclose(d1, -np.sqrt(2) * 2 * np.pi * k * np.sin(2 * np.pi * k * x), atol=1e-9)
    d2 = fourier.basis(x, 2 * k + 1, deriv=2)[:, 2 * k]
    np.testing.assert_allclose(d2, -np.sqrt(2) * (2 * np.pi * k) ** 2 * np.sin(2 * np.pi * k * x), atol=1e-7)
    with pytest.raises(ModelError):
        fourier.analysis_matrix(16, 20)


def test_dissect_counts_cycles_marks_ends_and_resamples_exactly():
    period, offset, n = 50.0, 20.0, 230
    t = np.arange(n, dtype=float)
    angles = np.column_stack([t, 2 * t])  # linear: interpolation is exact
    cyc = dissect(angles, period, offset, n_samples=10)
    assert cyc.shape == (int(np.ceil((n - offset) / period)) + 1, 2, 10)
    times = offset + (np.arange(-1, cyc.shape[0] - 1)[:, None] + np.arange(10) / 10) * period
    inside = (times >= 0) & (times <= n - 1)
    assert np.isnan(cyc[:, 0][~inside]).all()
    np.testing.assert_allclose(cyc[:, 0][inside], times[inside])
    np.testing.assert_allclose(cyc[:, 1][inside], 2 * times[inside])
    assert np.isnan(cyc[0, 0, 0]) and np.isnan(cyc[-1, 0, -1])


def test_dissect_bridges_short_gaps_only():
    n = 400
    angles = np.arange(n, dtype=float)[:, None].copy()
    angles[100:102] = np.nan   # 2 missing frames: bridged
    angles[200:220] = np.nan   # 20 missing frames: left missing
    cyc = dissect(angles, 100.0, 0.0, n_samples=100, max_gap=3)
    flat = cyc[:, 0].ravel()
    times = (np.arange(-1, cyc.shape[0] - 1)[:, None] * 100.0 + np.arange(100)).ravel()
    assert np.isfinite(flat[(times >= 100) & (times < 102)]).all()
    assert np.isnan(flat[(times >= 200) & (times < 220)]).all()
    assert np.isfinite(flat[(times >= 230) & (times < 399)]).all()


def test_recovers_mean_and_components_up_to_sign_with_missing_data():
    mean, comps = known_model(0)
    rng = np.random.default_rng(1)
    scores = rng.standard_normal((120, 2)) * [2.0, 0.8]
    x, _ = cycles_from(mean, comps, scores, noise=0.01, missing=0.3, seed=2)
    assert np.isnan(x).mean() > 0.05
    res = fpca(x, n_components=2, n_fourier=NF)
    assert res.converged
    np.testing.assert_allclose(res.mean_coef, mean + np.einsum("q,qmf->mf", scores.mean(0), comps), atol=0.02)
    for k in range(2):
        cos = abs(np.sum(res.components_coef[k] * comps[k]))
        assert cos > 0.995
    assert res.explained_variance_ratio[0] > res.explained_variance_ratio[1]


def test_residual_decreases_monotonically_and_flags_convergence():
    mean, comps = known_model(3, q=3)
    scores = np.random.default_rng(4).standard_normal((60, 3))
    x, _ = cycles_from(mean, comps, scores, noise=0.05, missing=0.5, seed=5)
    res = fpca(x, n_components=2, n_fourier=NF, tol=1e-9)
    r = np.array(res.residuals)
    assert r.size > 3
    assert np.all(np.diff(r) <= 1e-10 * r[0])
    # n_iter also counts over-relaxed steps that were rejected (not recorded)
    assert res.converged and r.size <= res.n_iter <= 2 * r.size
    capped = fpca(x, n_components=2, n_fourier=NF, tol=0.0, max_iter=5)
    assert not capped.converged and capped.n_iter == 5


def test_imputation_recovers_hidden_entries():
    mean, comps = known_model(6)
    scores = np.random.default_rng(7).standard_normal((80, 2))
    x, full = cycles_from(mean, comps, scores, noise=0.01, missing=0.3, seed=8)
    res = fpca(x, n_components=2, n_fourier=NF)
    hidden = np.isnan(x)
    rmse = np.sqrt(np.mean((res.design[hidden] - full[hidden]) ** 2))
    column_mean_rmse = np.sqrt(np.mean((np.nanmean(x, axis=0)[None].repeat(80, 0)[hidden] - full[hidden]) ** 2))
    assert rmse < 0.05 * column_mean_rmse


def test_reconstructed_cycles_are_exactly_periodic_to_second_derivative():
    mean, comps = known_model(9)
    scores = np.random.default_rng(10).standard_normal((40, 2))
    x, _ = cycles_from(mean, comps, scores, noise=0.05, missing=0.2, seed=11)
    res = fpca(x, n_components=2, n_fourier=NF)
    curves = np.concatenate([res.mean_coef[None], res.components_coef])
    for d in range(3):
        start = fourier.evaluate(curves, np.array([0.0]), deriv=d)
        end = fourier.evaluate(curves, np.array([1.0]), deriv=d)
        np.testing.assert_allclose(start, end, atol=1e-8 * max(1.0, np.abs(start).max()))
    # grid forms agree with the coefficient forms
    np.testing.assert_allclose(res.mean.reshape(M, TS), fourier.evaluate(res.mean_coef, fourier.grid(TS)), atol=1e-12)


def test_default_rank_explains_ninety_percent():
    spectrum = np.array([50.0, 30.0, 15.0, 4.0, 1.0])
    assert choose_components(spectrum, 0.9, 10) == 3
    assert choose_components(spectrum, 0.9, 2) == 2
    mean, comps = known_model(12, q=3)
    scores = np.random.default_rng(13).standard_normal((100, 3)) * [3.0, 1.0, 0.05]
    x, _ = cycles_from(mean, comps, scores, noise=0.005, missing=0.1, seed=14)
    assert fpca(x, n_fourier=NF).components_coef.shape[0] == 2


def test_warm_started_krylov_matches_direct_decomposition():
    rng = np.random.default_rng(15)
    a = rng.standard_normal((400, 250)) @ np.diag(np.exp(-np.arange(250) / 20))
    scores, s, vt, total, block = top_singular(a, 4)
    start = block + 0.01 * rng.standard_normal(block.shape)
    scores2, s2, vt2, _, _ = top_singular(a, 4, start=np.linalg.qr(start.T)[0].T)
    np.testing.assert_allclose(s2, s, rtol=1e-8)
    np.testing.assert_allclose(np.abs(vt2 @ vt.T), np.eye(4), atol=1e-6)
    np.testing.assert_allclose(total, (a**2).sum())
    np.testing.assert_allclose(s, np.linalg.svd(a, compute_uv=False)[:4], rtol=1e-9)


def test_bad_inputs_raise_model_errors():
    mean, comps = known_model(16)
    x, _ = cycles_from(mean, comps, np.zeros((10, 2)), noise=0.1, missing=0.0, seed=17)
    x[:, 1] = np.nan
    with pytest.raises(ModelError, match="channel index 1"):
        fpca(x, n_fourier=NF)
    with pytest.raises(ModelError, match="at least 2 cycles"):
        fpca(x[:1], n_fourier=NF)
    with pytest.raises(ModelError, match="n_components"):
        fpca(np.nan_to_num(x), n_components=50, n_fourier=NF)
