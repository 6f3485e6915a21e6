"""Offset alignment of cyclic sequences against a periodic spline reference (paper §2.1).

Sequence ``i`` with period ``p_i`` and offset ``o_i`` puts frame ``t`` at phase
``phi_i(t) = ((t - o_i) / p_i) mod 1``. The alignment error is::

    E(o, r) = sum_i sum_t sum_a valid * (z_{a,i}(t) - r_a(phi_i(t)))**2

and is decreased alternately in ``r`` (periodic cubic regression spline, exact
least squares over every valid sample of every sequence) and in each ``o_i``
(exhaustive search over one period), until the relative improvement is below
``tol``.

Decisions (docs/LEARNING.md):

* The first reference is fitted to the longest sequence alone (the paper's
  zero offsets make a first reference that averages misaligned sequences and
  can cancel the fundamental); the error history starts after the first offset
  step and decreases monotonically from there.
* The offset search scores ``4 * ceil(p_i)`` candidate offsets (quarter-frame
  resolution) at once by circular cross-correlation (FFT) of the sequence folded
  onto that many phase bins. The winner is then scored exactly and kept only if
  it does not raise the exact error, so every step is a descent step.
* Phase origin: after convergence the phase is rotated so that phase 0 is the
  extremum of the reference of ``phase_channel`` (default the minimum of
  ``LeftUpLeg:Xrotation``: maximum left hip flexion in BVH/CMU conventions).
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .errors import SequenceError

DEGREE = 3

#: Default phase-origin rule: channel and extremum ("min" or "max").
PHASE_CHANNEL = "LeftUpLeg:Xrotation"
PHASE_EXTREMUM = "min"


def periodic_spline_design(phase, n_knots):
    """Periodic uniform cubic B-spline design matrix on [0, 1), in local form.

    Uniform cubic B-splines have closed-form pieces; evaluating them directly
    is several times faster than building ``scipy.interpolate.BSpline.design_matrix``
    with wrapped knots (the two agree to rounding; a test checks it), and the
    alignment evaluates it for every frame of every sequence at each iteration.

    Parameters
    ----------
    phase : ndarray, shape (N,)
        Phases (period 1).
    n_knots : int
        Number of uniform knots (= number of periodic basis functions), at least 4.

    Returns
    -------
    data : ndarray, shape (N, 4)
        Non-zero basis values of each row.
    cols : ndarray of int, shape (N, 4)
        Their (periodic) basis indices.
    """
    x = np.mod(np.asarray(phase, dtype=np.float64), 1.0) * n_knots
    interval = np.minimum(np.floor(x).astype(np.int64), n_knots - 1)
    u = x - interval
    u2, u3 = u * u, u * u * u
    data = np.stack([(1 - u) ** 3, 3 * u3 - 6 * u2 + 4, -3 * u3 + 3 * u2 + 3 * u + 1, u3], axis=1) / 6.0
    cols = np.mod(interval[:, None] + np.arange(DEGREE + 1), n_knots)
    return data, cols


def _csr(data, cols, n_cols):
    """Sparse matrix with the given per-row values and (distinct) columns."""
    n, k = data.shape
    return sp.csr_matrix((data.ravel(), cols.ravel(), np.arange(0, n * k + 1, k)), shape=(n, n_cols))


def _spline_values(coef, data, cols):
    # scipy multiplies a CSR matrix by a Fortran-ordered block about twice as fast
    return _csr(data, cols, coef.shape[0]) @ np.asfortranarray(coef)


@dataclass
class PeriodicSpline:
    """A periodic cubic regression spline per angle.

    Attributes
    ----------
    coef : ndarray, shape (n_knots, m)
    shift : float
        The curve is ``x -> s(x + shift)`` (phase-origin rotation).
    """

    coef: np.ndarray
    shift: float = 0.0

    def __call__(self, phase):
        """Evaluate at ``phase`` (shape (N,)); returns (N, m)."""
        phase = np.mod(np.asarray(phase, dtype=np.float64).ravel() + self.shift, 1.0)
        return _spline_values(self.coef, *periodic_spline_design(phase, self.coef.shape[0]))


def fit_periodic_spline(phase, values, valid, n_knots, ridge=1e-9, design=None):
    """Least-squares periodic cubic spline per angle over valid samples.

    Parameters
    ----------
    phase : ndarray, shape (N,)
    values : ndarray, shape (N, m)
        Zero where invalid.
    valid : ndarray, shape (N, m)
        1.0 where observed.
    n_knots : int
    ridge : float
        Relative Tikhonov term so that knots without data stay determined.
    design : tuple, optional
        ``periodic_spline_design(phase, n_knots)`` if already computed.

    Returns
    -------
    PeriodicSpline
    """
    data, cols = periodic_spline_design(phase, n_knots) if design is None else design
    n = phase.size
    # every angle has its own missing pattern, hence its own Gram matrix:
    # pair products of the 4 local basis values, scattered by (col_j, col_l)
    # (only the 10 pairs j <= l; the Gram matrix is symmetric)
    j, l = np.triu_indices(DEGREE + 1)
    pair_vals = data[:, j] * data[:, l]
    pair_cols = cols[:, j] * n_knots + cols[:, l]
    upper = np.asarray(_csr(pair_vals, pair_cols, n_knots**2).T @ valid).T.reshape(-1, n_knots, n_knots)
    gram = upper + upper.transpose(0, 2, 1)
    idx = np.arange(n_knots)
    gram[:, idx, idx] *= 0.5
    rhs = np.asarray(_csr(data, cols, n_knots).T @ (values * valid)).T
    scale = np.maximum(np.trace(gram, axis1=1, axis2=2) / n_knots, 1e-300)
    gram = gram + (ridge * scale)[:, None, None] * np.eye(n_knots)
    coef = np.ascontiguousarray(np.linalg.solve(gram, rhs[:, :, None])[:, :, 0].T)
    return PeriodicSpline(coef)


@dataclass
class AlignmentResult:
    """Result of :func:`align`.

    Attributes
    ----------
    offsets : ndarray, shape (n,)
        Frame of phase 0 in each sequence, in [0, p_i).
    periods : ndarray, shape (n,)
    reference : PeriodicSpline
        Reference curves r_a(phase) with the stated phase origin.
    errors : list of float
        Alignment error after each iteration (non-increasing).
    n_iter : int
    converged : bool
    phase_channel : int or None
        Index of the channel that fixed the phase origin.
    """

    offsets: np.ndarray
    periods: np.ndarray
    reference: PeriodicSpline
    errors: list = field(default_factory=list)
    n_iter: int = 0
    converged: bool = False
    phase_channel: int = None


def _phases(n_frames, period, offset):
    return np.mod((np.arange(n_frames) - offset) / period, 1.0)


def _error(z, v, phase, reference):
    return float((v * (z - reference(phase)) ** 2).sum())


def best_offset(z, v, period, reference, current=None, current_error=None):
    """Offset of one sequence minimising its squared error against ``reference``.

    Parameters
    ----------
    z : ndarray, shape (T, m)
        Zero where invalid.
    v : ndarray, shape (T, m)
        1.0 where valid.
    period : float
    reference : callable
        ``reference(phase (M,)) -> (M, m)``.
    current : float, optional
        Kept if the search finds nothing exactly better.
    current_error : float, optional
        Exact error at ``current``, if known.

    Returns
    -------
    offset : float
        In [0, period).
    error : float
        Exact error at that offset.
    """
    n_bins = 4 * int(np.ceil(period))
    base = _phases(z.shape[0], period, 0.0)
    b = np.minimum((base * n_bins).astype(np.int64), n_bins - 1)
    m = z.shape[1]
    index = (b[:, None] * m + np.arange(m)).ravel()
    sums = np.bincount(index, (z * v).ravel(), n_bins * m).reshape(n_bins, m)
    counts = np.bincount(index, v.ravel(), n_bins * m).reshape(n_bins, m)
    r = reference((np.arange(n_bins) + 0.5) / n_bins)
    # shifting the offset by s bins reads the reference at bin (b - s):
    # cross-correlations give sum_b S_b r_{b-s} and sum_b n_b r_{b-s}^2 for every s
    fs = np.fft.rfft(sums, axis=0)
    fn = np.fft.rfft(counts, axis=0)
    fr = np.fft.rfft(r, axis=0)
    fr2 = np.fft.rfft(r**2, axis=0)
    cross = np.fft.irfft(fs * np.conj(fr), n_bins, axis=0).sum(axis=1)
    power = np.fft.irfft(fn * np.conj(fr2), n_bins, axis=0).sum(axis=1)
    s = int(np.argmin(power - 2.0 * cross))
    candidate = s * period / n_bins
    err = _error(z, v, _phases(z.shape[0], period, candidate), reference)
    if current is not None:
        if current_error is None:
            current_error = _error(z, v, _phases(z.shape[0], period, current), reference)
        if current_error <= err:
            return float(current), current_error
    return float(candidate), err


def align(sequences, periods, n_knots=24, tol=1e-6, max_iter=50, phase_channel=None,
          extremum=PHASE_EXTREMUM):
    """Align sequences of different periods to a common periodic reference.

    Parameters
    ----------
    sequences : list of ndarray, each shape (T_i, m)
        Angles, NaN where missing; same channels in the same order.
    periods : array_like, shape (n,)
        Period of each sequence in frames.
    n_knots : int
        Knots of the periodic cubic regression spline.
    tol : float
        Stop when the relative decrease of the alignment error is below this.
    max_iter : int
    phase_channel : int, optional
        Channel whose reference extremum defines phase 0; if None, the channel
        with the largest reference range.
    extremum : {"min", "max"}

    Returns
    -------
    AlignmentResult
    """
    if not sequences:
        raise SequenceError("no sequences to align")
    periods = np.asarray(periods, dtype=np.float64)
    zs, vs = [], []
    for z in sequences:
        valid = ~np.isnan(z)
        zs.append(np.where(valid, z, 0.0))
        vs.append(valid.astype(np.float64))
    n = len(zs)
    offsets = np.zeros(n)

    z_all, v_all = np.concatenate(zs), np.concatenate(vs)
    starts = np.cumsum([0] + [z.shape[0] for z in zs])[:-1]

    def fit_all():
        phase = np.concatenate([_phases(z.shape[0], p, o) for z, p, o in zip(zs, periods, offsets)])
        design = periodic_spline_design(phase, n_knots)
        spline = fit_periodic_spline(phase, z_all, v_all, n_knots, design=design)
        resid = (v_all * (z_all - _spline_values(spline.coef, *design)) ** 2).sum(axis=1)
        return spline, np.add.reduceat(resid, starts)

    longest = int(np.argmax([z.shape[0] for z in zs]))
    first_phase = _phases(zs[longest].shape[0], periods[longest], 0.0)
    reference = fit_periodic_spline(first_phase, zs[longest], vs[longest], n_knots)
    errors, converged, it, seq_err = [], False, 0, [None] * n
    for it in range(1, max_iter + 1):
        for i in range(n):
            current = None if it == 1 else offsets[i]
            offsets[i], _ = best_offset(zs[i], vs[i], periods[i], reference, current, seq_err[i])
        reference, seq_err = fit_all()
        errors.append(float(seq_err.sum()))
        if len(errors) > 1 and errors[-2] - errors[-1] <= tol * max(errors[-2], 1e-300):
            converged = True
            break
    grid = np.arange(2048) / 2048
    curves = reference(grid)
    if phase_channel is None:
        phase_channel = int(np.argmax(np.ptp(curves, axis=0)))
    pick = np.argmin if extremum == "min" else np.argmax
    origin = float(grid[pick(curves[:, phase_channel])])
    offsets = np.mod(offsets + origin * periods, periods)
    reference = PeriodicSpline(reference.coef, shift=origin)
    return AlignmentResult(offsets, periods, reference, errors, it, converged, phase_channel)
