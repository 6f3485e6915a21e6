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


def top_singular(centred, q, start=None, rtol=1e-11, max_steps=100):
    """Top-q singular triplets of a (N, d) matrix.

    Without ``start``: eigendecomposition of the smaller Gram matrix (scipy
    ``eigh`` with ``subset_by_index``), several times cheaper than
    ``numpy.linalg.svd`` of the whole matrix. With ``start`` (the right
    singular vectors of a nearby matrix, as in consecutive iterations of
    :func:`fpca`): block Krylov steps with Rayleigh-Ritz extraction on
    ``[V, C'C V]`` until the eigen-residual is below ``rtol`` of the leading
    eigenvalue, which costs a few products with C instead of a d x d
    decomposition; the result is the same subspace to that tolerance.

    Parameters
    ----------
    centred : ndarray, shape (N, d)
    q : int
    start : ndarray, shape (q, d), optional
    rtol : float
    max_steps : int

    Returns
    -------
    scores : ndarray, shape (N, q)
        ``U S``.
    s : ndarray, shape (q,)
        Singular values, descending.
    vt : ndarray, shape (q, d)
    total : float
        Squared Frobenius norm (sum of all squared singular values).
    """
    n, d = centred.shape
    small = min(n, d)
    q = min(q, small)
    total = float(np.einsum("ij,ij->", centred, centred))
    # small Gram matrices decompose faster than Krylov steps converge
    if start is not None and small > max(200, 4 * q):
        v = start.T
        for _ in range(max_steps):
            basis_, _ = np.linalg.qr(np.hstack([v, centred.T @ (centred @ v)]))
            proj = centred @ basis_
            w, u = np.linalg.eigh(proj.T @ proj)
            w, u = w[::-1][:q], u[:, ::-1][:, :q]
            v = basis_ @ u
            cv = centred @ v
            resid = centred.T @ cv - v * w
            if np.sqrt((resid**2).sum()) <= rtol * max(w[0], 1e-300):
                break
        s = np.sqrt(np.maximum(w, 0.0))
        return cv, s, v.T, total
    gram = centred.T @ centred if d <= n else centred @ centred.T
    w, vecs = eigh(gram, subset_by_index=[small - q, small - 1], driver="evx")
    w, vecs = np.maximum(w[::-1], 0.0), vecs[:, ::-1]
    s = np.sqrt(w)
    if d <= n:
        return centred @ vecs, s, vecs.T, total
    vt = (centred.T @ vecs / np.where(s > 0, s, 1.0)).T
    return vecs * s, s, vt, total


def _iterate(x, observed, q, analysis, synthesis, tol, max_iter):
    """Steps 3-9 at fixed rank q; ``x`` (N, m, Ts), C-contiguous, is filled in place."""
    n_rows, m, n_samples = x.shape
    assert x.flags.c_contiguous
    residuals, converged = [], False
    flat = x.reshape(-1, n_samples)
    missing = np.flatnonzero(~observed.ravel())
    vt = None
    for it in range(1, max_iter + 1):
        coef = (flat @ analysis).reshape(n_rows, m, -1)    # step 4
        mean = coef.mean(axis=0)                           # step 3, in coefficient space
        centred = (coef - mean).reshape(n_rows, -1)
        scores, s, vt, total = top_singular(centred, q, vt)  # step 5
        low = (scores @ vt).reshape(n_rows, m, -1) + mean  # step 6
        x4 = low.reshape(-1, low.shape[2]) @ synthesis     # step 7
        x.ravel()[missing] = x4.ravel()[missing]           # step 8
        # after step 8 the missing entries agree, so this is the observed residual
        residuals.append(float(np.linalg.norm(flat - x4)))  # step 9
        if it > 1 and residuals[-2] - residuals[-1] <= tol * max(residuals[-2], 1e-300):
            converged = True
            break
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
        ``max_components`` (chosen after a first run at the cap).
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
    # C order: the iteration fills x through a flat view
    x = np.ascontiguousarray(np.where(observed, x, col_mean[None]))
    if n_components is None:
        # q from the spectrum of a short run at the cap: the choice needs the
        # variance profile, not a converged fill
        q_cap = min(max_components, rank_cap)
        _, _, s_cap, _, total_cap, _, first_iter, _ = _iterate(x.copy(), observed, q_cap, analysis, synthesis, 1e-3, 20)
        q = choose_components(s_cap**2, variance_target, q_cap, total_cap)
    else:
        q, first_iter = int(n_components), 0
    mean, scores, s, vt, total, residuals, n_iter, converged = _iterate(x, observed, q, analysis, synthesis, tol, max_iter)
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
