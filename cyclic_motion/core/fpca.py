"""Functional PCA with missing data, steps 1-9 of the paper (§2.2).

Step 1 (:func:`dissect`): each aligned sequence is cut into
``K_i = ceil((T_i - o_i) / p_i) + 1`` cycles; cycle ``k`` (k = -1 .. K_i - 2)
covers frames ``o_i + k p_i .. o_i + (k + 1) p_i``, so the first and the last
cycle reach outside the data and are partly missing. The functional estimate
of a cycle is the linear interpolant of its valid frames; it is read at
``n_samples`` reference phases ``j / n_samples``. A reference sample whose
neighbouring valid frames are more than ``max_gap + 1`` frames apart (a real
gap) stays missing: imputing it is the job of the iteration, not of the
interpolant.

Steps 2-9 (:func:`fpca`): rows are cycles, columns ``(angle, phase sample)``.
Every step runs on per-angle coefficients of the orthonormal Fourier basis of
:mod:`.fourier` (``n_fourier`` per angle): the coefficient matrix is small
(``sum K_i x m n_fourier``), its SVD is the functional L2 PCA, and every
reconstructed cycle is a trigonometric polynomial, exactly periodic with all
derivatives. Each iteration: coefficients of the filled design matrix, mean,
rank-q SVD of the centred coefficients, synthesis back to the grid (X4),
missing entries of X replaced by X4. The observed-entry residual
``||X - X4||`` cannot increase (each step is a least-squares projection onto
the set of "mean + rank q, band-limited" matrices given the current fill);
iteration stops when its relative decrease is below ``tol``.
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg import eigh

from . import fourier
from .errors import ModelError


def dissect(angles, period, offset, n_samples=64, max_gap=3):
    """Cut one aligned sequence into cycles resampled on the reference grid (step 1).

    Parameters
    ----------
    angles : ndarray, shape (T, m)
        NaN marks missing frames.
    period : float
        Cycle length in frames.
    offset : float
        Frame of phase 0, in [0, period).
    n_samples : int
        Reference samples per cycle.
    max_gap : int
        Longest run of missing frames the functional estimate bridges.

    Returns
    -------
    ndarray, shape (K, m, n_samples)
        Cycles, NaN where missing; ``K = ceil((T - offset) / period) + 1``.
    """
    angles = np.asarray(angles, dtype=np.float64)
    n_frames, m = angles.shape
    n_cycles = int(np.ceil((n_frames - offset) / period)) + 1
    k = np.arange(-1, n_cycles - 1)
    times = offset + (k[:, None] + np.arange(n_samples)[None, :] / n_samples) * period
    times = times.ravel()
    valid = ~np.isnan(angles)
    frame = np.arange(n_frames)
    # last valid frame at or before t, first valid frame at or after t, per angle
    prev = np.maximum.accumulate(np.where(valid, frame[:, None], -1), axis=0)
    nxt = np.minimum.accumulate(np.where(valid, frame[:, None], n_frames)[::-1], axis=0)[::-1]
    inside = (times >= 0) & (times <= n_frames - 1)
    f = np.clip(np.floor(times).astype(np.int64), 0, n_frames - 1)
    lo = prev[f]
    hi = nxt[np.minimum(f + 1, n_frames - 1)]
    hi = np.where((f + 1 > n_frames - 1)[:, None], n_frames, hi)
    t = times[:, None]
    exact = (lo >= 0) & (lo == t)
    bridge = (lo >= 0) & (hi < n_frames) & (hi - lo <= max_gap + 1)
    ok = inside[:, None] & (exact | bridge)
    lo_c, hi_c = np.clip(lo, 0, n_frames - 1), np.clip(hi, 0, n_frames - 1)
    cols = np.arange(m)[None, :]
    span = np.where(hi_c > lo_c, hi_c - lo_c, 1)
    w = np.where(exact, 0.0, (t - lo_c) / span)
    value = (1 - w) * angles[lo_c, cols] + w * np.where(exact, 0.0, angles[hi_c, cols])
    out = np.where(ok, value, np.nan)
    return np.ascontiguousarray(out.reshape(n_cycles, n_samples, m).transpose(0, 2, 1))


@dataclass
class FPCAResult:
    """Output of :func:`fpca`.

    Attributes
    ----------
    mean_coef : ndarray, shape (m, n_fourier)
        Fourier coefficients of the mean cycle mu.
    components_coef : ndarray, shape (q, m, n_fourier)
        Principal components v_k (orthonormal in L2 summed over angles).
    singular_values : ndarray, shape (q,)
    scores : ndarray, shape (N, q)
        Per-cycle coefficients ``U S``.
    design : ndarray, shape (N, m, n_samples)
        The imputed design matrix X.
    observed : ndarray of bool, shape (N, m, n_samples)
    explained_variance : ndarray, shape (q,)
        ``S**2 / (N - 1)``.
    explained_variance_ratio : ndarray, shape (q,)
        Share of the total variance of the centred band-limited cycles.
    total_variance : float
        Total variance of the centred band-limited cycles (``||C||**2 / (N - 1)``).
    residuals : list of float
        Observed-entry residual ``||X - X4||`` per iteration at the final rank
        (non-increasing).
    n_iter : int
        Iterations in total (including a first run at the rank cap when q is chosen).
    converged : bool
    """

    mean_coef: np.ndarray
    components_coef: np.ndarray
    singular_values: np.ndarray
    scores: np.ndarray
    design: np.ndarray
    observed: np.ndarray
    explained_variance: np.ndarray
    explained_variance_ratio: np.ndarray
    total_variance: float
    residuals: list = field(default_factory=list)
    n_iter: int = 0
    converged: bool = False

    @property
    def mean(self):
        """ndarray, shape (m * n_samples,): mu on the reference grid (angle-major)."""
        s = fourier.synthesis_matrix(self.design.shape[2], self.mean_coef.shape[1])
        return (self.mean_coef @ s).ravel()

    @property
    def components(self):
        """ndarray, shape (q, m * n_samples): v_k on the reference grid (angle-major)."""
        s = fourier.synthesis_matrix(self.design.shape[2], self.mean_coef.shape[1])
        return (self.components_coef @ s).reshape(self.components_coef.shape[0], -1)


def choose_components(spectrum, variance_target=0.9, max_components=10, total=None):
    """Smallest q whose components explain ``variance_target`` of the variance, capped.

    Parameters
    ----------
    spectrum : ndarray
        Leading squared singular values, descending.
    total : float, optional
        Total variance (default ``spectrum.sum()``, when the spectrum is complete).
    """
    total = spectrum.sum() if total is None else total
    if total <= 0:
        return 1
    q = int(np.searchsorted(np.cumsum(spectrum) / total, variance_target - 1e-12) + 1)
    return max(1, min(q, max_components, spectrum.size))


def top_singular(centred, q, start=None, rtol=1e-8, max_steps=50, oversample=8):
    """Top-q singular triplets of a (N, d) matrix.

    Without ``start``: eigendecomposition of the smaller Gram matrix (scipy
    ``eigh`` with ``subset_by_index``), several times cheaper than
    ``numpy.linalg.svd`` of the whole matrix. With ``start`` (a block of
    right singular vectors of a nearby matrix, as in consecutive iterations of
    :func:`fpca`): block Krylov steps with Rayleigh-Ritz extraction on
    ``[V, C'C V]`` for a block oversampled by ``oversample`` vectors, until the
    eigen-residual of the leading q is below ``rtol`` of the largest
    eigenvalue. That costs a few products with C instead of a d x d
    decomposition, and gives the same subspace to that tolerance.

    Parameters
    ----------
    centred : ndarray, shape (N, d)
    q : int
    start : ndarray, shape (b, d), optional
        Warm-start block (b >= q), e.g. the ``block`` returned by a previous call.
    rtol : float
    max_steps : int
    oversample : int

    Returns
    -------
    scores : ndarray, shape (N, q)
        ``U S``.
    s : ndarray, shape (q,)
        Singular values, descending.
    vt : ndarray, shape (q, d)
    total : float
        Squared Frobenius norm (sum of all squared singular values).
    block : ndarray, shape (b, d)
        The oversampled block, to warm-start the next call.
    """
    n, d = centred.shape
    small = min(n, d)
    q = min(q, small)
    b = min(q + oversample, small)
    total = float(np.einsum("ij,ij->", centred, centred))
    # small Gram matrices decompose faster than Krylov steps converge
    if start is not None and small > max(200, 4 * b):
        v = start.T
        cv = centred @ v
        for _ in range(max_steps):
            basis_, _ = np.linalg.qr(np.hstack([v, centred.T @ cv]))
            proj = centred @ basis_
            w, u = np.linalg.eigh(proj.T @ proj)
            w, u = w[::-1][:b], u[:, ::-1][:, :b]
            v, cv = basis_ @ u, proj @ u  # C v without another product with C
            resid = centred.T @ cv[:, :q] - v[:, :q] * w[:q]
            if np.sqrt((resid**2).sum()) <= rtol * max(w[0], 1e-300):
                break
        return cv[:, :q], np.sqrt(np.maximum(w[:q], 0.0)), v[:, :q].T, total, v.T
    gram = centred.T @ centred if d <= n else centred @ centred.T
    w, vecs = eigh(gram, subset_by_index=[small - b, small - 1], driver="evx")
    w, vecs = np.maximum(w[::-1], 0.0), vecs[:, ::-1]
    s = np.sqrt(w)
    if d > n:
        vecs = centred.T @ vecs / np.where(s > 0, s, 1.0)
    return centred @ vecs[:, :q], s[:q], vecs[:, :q].T, total, vecs.T


def _iterate(x, observed, q, analysis, synthesis, tol, max_iter):
    """Steps 3-9 at fixed rank q; ``x`` (N, m, Ts) is filled in place.

    Everything but the missing entries is fixed, so the iteration runs in
    coefficient space: the coefficients of the filled matrix are those of the
    observed part (computed once) plus the fill's, a sparse product; the
    reconstruction X4 is needed only at the missing entries; and by
    orthonormality of the basis the residual is
    ``||X||**2 - Ts ||C||**2 + Ts ||C - C4||**2`` (out-of-band energy plus the
    in-band misfit), with no pass over the grid.

    Step 8 is over-relaxed: the fill moves ``omega`` times the EM step, omega
    growing by 1.5 per accepted step; a step that raises the residual is
    rejected and replaced by the plain EM fill, so the recorded residuals
    never increase. ``it`` counts every projection, rejected ones included.
    """
    n_rows, m, n_samples = x.shape
    residuals, converged = [], False
    flat_obs = observed.reshape(-1, n_samples)
    x_flat = x.reshape(-1, n_samples)
    row, col = np.nonzero(~flat_obs)
    zero_filled = np.where(flat_obs, x_flat, 0.0)
    coef_obs = zero_filled @ analysis
    energy_obs = float((zero_filled**2).sum())
    fill = x_flat[row, col].copy()
    fill_op = sp.csr_matrix((fill, (row, col)), shape=x_flat.shape)
    order = np.lexsort((col, row))  # csr stores entries row-major: keep fill aligned with .data
    row, col, fill = row[order], col[order], fill[order]
    synth_at = synthesis.T[col]                              # (n_missing, nf)
    block = None
    omega, plain = 1.0, None
    it = 0
    for it in range(1, max_iter + 1):
        fill_op.data[:] = fill
        coef = (coef_obs + fill_op @ analysis).reshape(n_rows, m, -1)  # step 4
        mean = coef.mean(axis=0)                             # step 3, in coefficient space
        centred = (coef - mean).reshape(n_rows, -1)
        scores, s, vt, total, block = top_singular(centred, q, block)  # step 5
        low = ((scores @ vt).reshape(n_rows, m, -1) + mean).reshape(-1, coef.shape[2])  # step 6
        new_fill = np.einsum("kf,kf->k", low[row], synth_at)  # step 7, at the missing entries
        # step 9: observed residual of X4 (the filled X minus its missing part)
        coef2 = coef.reshape(-1, coef.shape[2])
        r2 = (energy_obs + (fill**2).sum() - n_samples * (coef2**2).sum()
              + n_samples * ((coef2 - low) ** 2).sum() - ((fill - new_fill) ** 2).sum())
        r = float(np.sqrt(max(r2, 0.0)))
        if omega > 1.0 and residuals and r > residuals[-1]:
            # the over-relaxed fill did not pay: back to the plain step-8 fill
            fill, omega = plain, 1.0
            continue
        residuals.append(r)
        if len(residuals) > 1 and residuals[-2] - residuals[-1] <= tol * max(residuals[-2], 1e-300):
            converged = True
            fill = new_fill
            break
        # step 8, over-relaxed (Salakhutdinov & Roweis 2003): move the fill
        # omega times as far as plain EM would; omega grows while it pays
        plain = new_fill
        fill = fill + omega * (new_fill - fill)
        omega = min(omega * 1.5, 16.0)
    x_flat[row, col] = fill
    return mean, scores, s, vt, total, residuals, it, converged


def fpca(design, n_components=None, n_fourier=20, tol=1e-6, max_iter=2000, variance_target=0.9,
         max_components=10):
    """Functional PCA of cycles with missing entries (steps 2-9).

    Parameters
    ----------
    design : ndarray, shape (N, m, n_samples)
        Cycles on the reference grid, NaN where missing.
    n_components : int, optional
        Rank q; default the smallest explaining ``variance_target``, capped at
        ``max_components`` (read from the spectrum after at most 10 iterations
        at the cap).
    n_fourier : int
        Fourier coefficients per angle.
    tol : float
        Relative improvement of the residual that stops the iteration.
    max_iter : int

    Returns
    -------
    FPCAResult

    Raises
    ------
    ModelError
        Too few cycles, a channel without any observation, or an invalid rank.
    """
    x = np.array(design, dtype=np.float64)
    if x.ndim != 3:
        raise ModelError(f"design matrix must be (cycles, channels, samples), got shape {x.shape}")
    n_rows, m, n_samples = x.shape
    observed = ~np.isnan(x)
    if n_rows < 2:
        raise ModelError(f"functional PCA needs at least 2 cycles, got {n_rows}")
    empty = np.flatnonzero(~observed.any(axis=(0, 2)))
    if empty.size:
        raise ModelError(f"channel index {int(empty[0])} has no observed value in any cycle")
    analysis = fourier.analysis_matrix(n_samples, n_fourier)
    synthesis = fourier.synthesis_matrix(n_samples, n_fourier)
    rank_cap = min(n_rows - 1, m * n_fourier)
    if n_components is not None and not (1 <= int(n_components) <= rank_cap):
        raise ModelError(f"n_components must be in 1..{rank_cap} for {n_rows} cycles, got {n_components}")
    # initial fill: the observed mean of each (angle, phase sample), else of the angle
    with np.errstate(invalid="ignore"):
        col_mean = np.nanmean(np.where(observed, x, np.nan), axis=0)
    angle_mean = np.nanmean(np.where(observed, x, np.nan), axis=(0, 2))
    col_mean = np.where(np.isnan(col_mean), angle_mean[:, None], col_mean)
    x = np.ascontiguousarray(np.where(observed, x, col_mean[None]))
    if n_components is None:
        # q from the spectrum after a short run (at most 10 iterations) at the
        # cap: the choice needs the variance profile, not a converged fill
        q_cap = min(max_components, rank_cap)
        _, _, s_cap, _, total_cap, _, first_iter, _ = _iterate(x.copy(), observed, q_cap, analysis, synthesis, 1e-3, 10)
        q = choose_components(s_cap**2, variance_target, q_cap, total_cap)
    else:
        q, first_iter = int(n_components), 0
    out = _iterate(x, observed, q, analysis, synthesis, tol, max_iter)
    mean, scores, s, vt, total, residuals, n_iter, converged = out
    spectrum = s**2
    return FPCAResult(
        mean_coef=mean,
        components_coef=vt.reshape(q, m, n_fourier),
        singular_values=s[:q].copy(),
        scores=scores,
        design=x,
        observed=observed,
        explained_variance=spectrum[:q] / max(n_rows - 1, 1),
        explained_variance_ratio=spectrum / max(total, 1e-300),
        total_variance=total / max(n_rows - 1, 1),
        residuals=residuals,
        n_iter=n_iter + first_iter,
        converged=converged,
    )
