"""The sharper fill: the model's prediction corrected by the observed frames around each gap.

:meth:`CyclicMotionModel.fill <.model.CyclicMotionModel.fill>` predicts every
frame from the model (per-cycle MAP coefficients, i.e. the conditional of the
model given the observed part of the same cycle, plus the sequence's own style
curve). What the model leaves, the residual ``r = z - prediction``, is not
white: at 120 fps it is smooth in time and strongly shared between channels
(marker placement moves several joint angles together). Two corrections use
that, both from the sequence's own observed frames:

1. **Across channels, at the same frame** (:func:`cross_channel_conditional`).
   The residual vectors of the frames are taken as draws of one Gaussian
   ``N(0, S)``; ``S`` is estimated from the sequence with its missing entries
   filled by their conditional mean, alternately (EM-like, ``n_iter`` rounds),
   shrunk towards its diagonal by ``shrink``. A missing entry gets
   ``S_mo S_oo^-1 r_o`` from the channels observed at its frame.
2. **In time, at the gap's ends** (:func:`carry_into_gaps`). What is left at
   the observed frames of a gapped channel (its residual minus the same
   conditional computed without it) is interpolated linearly across each gap
   between the two bordering observed frames; a gap open at the start or end
   of the sequence fades it over an eighth of a cycle. The fill therefore
   meets the data at both ends without a jump.

3. **From the sequence's own frames, inside the gaps**
   (:func:`in_sequence_regression`, :func:`regression_fill`). A gapped
   channel is observed in the rest of the sequence, at frames where the other
   channels are observed too: a ridge regression of its residual on the other
   channels' residuals at the same frame and on the phase (a few Fourier
   terms), learnt from those frames (ridge weight by blocked cross-validation
   inside the sequence), predicts the residual inside its gaps; the same
   regression of its values on the other channels' values, which does not
   inherit the model's error, predicts the values, and the two are mixed by
   the inverse of their cross-validation errors. The mix's own error at each
   gap's two bordering observed frames is carried in as in 2, each border's
   share fading as ``exp(-d / fade)`` of the distance to it (``fade`` = half
   a cycle), so the fill meets the data at both ends while a local error is
   not carried to a long gap's middle. The result replaces 1 + 2 in the gap.

Measured on held-out CMU walks (``benchmarks/bench_fill.py``; one seed, in the
design): on 1-5-frame gaps linear interpolation was 0.76 deg, the model with
the earlier residual fade 0.76, a cubic spline through the data or the
residual 0.90 (the frame-to-frame noise of the capture makes curvature
unreliable), and the cross-channel conditional 0.37-0.53 depending on
``shrink`` (0.05-0.5). A first-order vector autoregression of the residual
with a Kalman smoother (time and channels at once) was worse than 1 + 2 on
every gap kind (0.34 / 0.75 / 0.75 of linear against 0.31 / 0.53 / 0.51).
"""

import numpy as np

#: Fourier harmonics of the phase among the regressors of :func:`in_sequence_regression`.
REGRESSION_HARMONICS = 3
#: Folds (contiguous blocks of the observed frames) of its cross-validation.
REGRESSION_FOLDS = 5
#: Its ridge weights, per observed frame (times the frame count / 100), searched by cross-validation.
REGRESSION_RIDGES = np.logspace(-1, 4, 11)
#: Fewest observed frames per fold for a channel to get a regression.
REGRESSION_MIN_FOLD = 10
#: Fade length, in cycles, of the regression's error at a gap's ends carried into the gap.
REGRESSION_FADE = 0.5
#: Shrinkage of the residual covariance towards its diagonal.
SHRINK = 0.1
#: Alternations of covariance estimate and conditional fill.
N_ITER = 5


def _moving(z, ok):
    with np.errstate(invalid="ignore"):
        top = np.max(np.where(ok, z, -np.inf), axis=0)
        bottom = np.min(np.where(ok, z, np.inf), axis=0)
    return ok.any(axis=0) & (top - bottom > 1e-9)


def _regularised(x, shrink):
    n, m = x.shape
    cov = x.T @ x / max(n, 1)
    d = np.diag(cov).copy()
    cov = (1.0 - shrink) * cov + shrink * np.diag(d)
    return cov + 1e-12 * max(float(d.max(initial=0.0)), 1e-12) * np.eye(m)


def cross_channel_conditional(resid, observed, shrink=SHRINK, n_iter=N_ITER):
    """Missing residual entries by their Gaussian conditional mean given the frame's observed ones.

    Parameters
    ----------
    resid : ndarray, shape (T, m)
        Residuals; values at unobserved entries are ignored.
    observed : ndarray of bool, shape (T, m)
    shrink : float
        Weight of the diagonal in the covariance estimate, 0 to 1.
    n_iter : int
        Rounds of covariance estimate and conditional fill.

    Returns
    -------
    filled : ndarray, shape (T, m)
        Observed entries unchanged; missing ones the conditional mean (0 at a
        frame with nothing observed).
    cov : ndarray, shape (m, m)
        The final covariance estimate.
    """
    x = np.where(observed, resid, 0.0)
    # one solve per distinct missing pattern, for all its frames at once
    patterns, inverse = np.unique(observed, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    groups = []
    for g, pattern in enumerate(patterns):
        if not pattern.all():
            rows = np.flatnonzero(inverse == g)[:, None]
            groups.append((rows, np.flatnonzero(pattern), np.flatnonzero(~pattern)))
    cov = _regularised(x, shrink)
    for _ in range(max(1, n_iter)):
        for rows, obs, miss in groups:
            if obs.size == 0:
                x[rows, miss] = 0.0
                continue
            gain = np.linalg.solve(cov[obs[:, None], obs], cov[obs[:, None], miss])
            x[rows, miss] = x[rows, obs] @ gain
        cov = _regularised(x, shrink)
    return x, cov


def leave_one_out(filled, cov, channels):
    """The conditional of each of ``channels`` given all the others, at every frame.

    Parameters
    ----------
    filled : ndarray, shape (T, m)
    cov : ndarray, shape (m, m)
    channels : array_like of int, shape (k,)

    Returns
    -------
    ndarray, shape (T, k)
    """
    m = cov.shape[0]
    out = np.zeros((filled.shape[0], len(channels)))
    for j, a in enumerate(channels):
        rest = np.arange(m) != a
        out[:, j] = filled[:, rest] @ np.linalg.solve(cov[np.ix_(rest, rest)], cov[rest, a])
    return out


def carry_into_gaps(z, pred, tau, fade=None):
    """The error of ``pred`` at each gap's bordering observed frames, carried into the gap.

    Interpolated linearly between the two borders; on a gap with one border
    (at the start or end) it fades as ``exp(-(d / tau)**2)`` of the distance d.
    With ``fade`` each border's share of a two-sided gap also fades, as
    ``exp(-d / fade)`` of the distance to that border, so an error that
    decorrelates inside the gap is not carried to its middle.

    Parameters
    ----------
    z : ndarray, shape (T, m)
        Data, NaN = missing.
    pred : ndarray, shape (T, m)
    tau : float
        Fade length in frames for one-sided gaps.
    fade : float or None
        Fade length in frames of each border's error in a two-sided gap
        (None: no fade, the error is interpolated linearly).

    Returns
    -------
    ndarray, shape (T, m)
        Zero at observed entries.
    """
    n_frames = z.shape[0]
    frame = np.arange(n_frames)
    ok = ~np.isnan(z)
    err = np.where(ok, z - pred, 0.0)
    prev = np.maximum.accumulate(np.where(ok, frame[:, None], -1), axis=0)
    nxt = np.minimum.accumulate(np.where(ok, frame[:, None], n_frames)[::-1], axis=0)[::-1]
    has_p, has_n = prev >= 0, nxt < n_frames
    cols = np.arange(z.shape[1])[None, :]
    e_p = np.where(has_p, err[np.clip(prev, 0, n_frames - 1), cols], 0.0)
    e_n = np.where(has_n, err[np.clip(nxt, 0, n_frames - 1), cols], 0.0)
    d_p = frame[:, None] - prev
    d_n = nxt - frame[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.where(has_p & has_n, d_p / np.maximum(d_p + d_n, 1), 0.0)
        keep_p, keep_n = (1.0, 1.0) if fade is None else (np.exp(-d_p / fade), np.exp(-d_n / fade))
        both = (1 - lam) * e_p * keep_p + lam * e_n * keep_n
        one = np.where(has_p, e_p * np.exp(-((d_p / tau) ** 2)), e_n * np.exp(-((d_n / tau) ** 2)))
    out = np.where(has_p & has_n, both, np.where(has_p | has_n, one, 0.0))
    return np.where(ok, 0.0, out)


def sharpen(z, pred, period, shrink=SHRINK, n_iter=N_ITER):
    """The model's prediction corrected across channels and at the gap ends (module docstring).

    Parameters
    ----------
    z : ndarray, shape (T, m)
        Data, NaN = missing.
    pred : ndarray, shape (T, m)
        The model's prediction at every frame.
    period : float
        Cycle length in frames (one-sided gaps fade over an eighth of it).

    Returns
    -------
    ndarray, shape (T, m)
        The corrected prediction (use it at the missing entries).
    """
    ok = ~np.isnan(z)
    cols = np.flatnonzero(_moving(z, ok))
    out = pred.copy()
    if cols.size:
        sub_ok = ok[:, cols]
        filled, cov = cross_channel_conditional(np.where(ok, z - pred, 0.0)[:, cols], sub_ok, shrink, n_iter)
        gapped = np.flatnonzero((~sub_ok).any(axis=0))
        loo = leave_one_out(filled, cov, gapped)
        out[:, cols[gapped]] += np.where(sub_ok[:, gapped], loo, filled[:, gapped])
    return out + carry_into_gaps(z, out, period / 8.0)


def _ridge_path(x, y, ridges):
    """Ridge coefficients (intercept unpenalised) of y on x for every weight: (w (r, f), intercept (r,)).

    One eigendecomposition of the centred Gram matrix serves all the weights.
    """
    mx, my = x.mean(axis=0), y.mean()
    a = x - mx
    s, v = np.linalg.eigh(a.T @ a)
    proj = v.T @ (a.T @ (y - my))
    w = (proj[None, :] / (np.maximum(s, 0.0)[None, :] + np.asarray(ridges)[:, None])) @ v.T
    return w, my - w @ mx


def ridge_cv(x, y, ridges, n_folds=REGRESSION_FOLDS):
    """Ridge regression with its weight chosen by cross-validation over contiguous blocks.

    Blocks, not random frames: neighbouring frames of a capture are nearly
    equal, so a random split would reward fitting the frame noise.

    Parameters
    ----------
    x : ndarray, shape (n, f)
    y : ndarray, shape (n,)
    ridges : array_like, shape (r,)
        Candidate weights (positive).
    n_folds : int

    Returns
    -------
    w : ndarray, shape (f,)
    intercept : float
    cv_mse : float
        Mean squared cross-validation error at the chosen weight.
    """
    errors = np.zeros(len(ridges))
    for fold in np.array_split(np.arange(y.size), n_folds):
        train = np.ones(y.size, dtype=bool)
        train[fold] = False
        w, b = _ridge_path(x[train], y[train], ridges)
        errors += np.sum((x[fold] @ w.T + b - y[fold, None]) ** 2, axis=0)
    best = int(np.argmin(errors))
    w, b = _ridge_path(x, y, [ridges[best]])
    return w[0], float(b[0]), float(errors[best] / y.size)


def in_sequence_regression(resid, observed, phase, regressors, harmonics=REGRESSION_HARMONICS):
    """Each gapped channel predicted from the other channels at the same frame and the phase.

    Parameters
    ----------
    resid : ndarray, shape (T, m)
        Residuals (or values) of a complete estimate (data where observed, a
        fill where not).
    observed : ndarray of bool, shape (T, m)
    phase : ndarray, shape (T,)
        Phase of each frame (period 1).
    regressors : ndarray of bool, shape (m,)
        Channels that may serve as regressors (the moving ones: a constant
        channel's residual is rounding noise, which standardising would blow up).
    harmonics : int
        Fourier harmonics of the phase among the regressors.

    Returns
    -------
    predicted : ndarray, shape (T, m)
        The regression's prediction at every frame for the channels that got
        one, ``resid`` elsewhere.
    fitted : ndarray of bool, shape (m,)
        Channels that got a regression (missing somewhere, and at least
        ``REGRESSION_FOLDS * REGRESSION_MIN_FOLD`` observed frames).
    cv_mse : ndarray, shape (m,)
        Each fitted channel's cross-validation mean squared error (inf elsewhere).
    """
    n_frames, m = resid.shape
    predicted = resid.copy()
    fitted = np.zeros(m, dtype=bool)
    cv_mse = np.full(m, np.inf)
    moving = np.flatnonzero(regressors)
    turns = 2.0 * np.pi * np.outer(phase, np.arange(1, harmonics + 1))
    for a in np.flatnonzero((~observed).any(axis=0)):
        ok = observed[:, a]
        if ok.sum() < REGRESSION_FOLDS * REGRESSION_MIN_FOLD:
            continue
        x = np.hstack([resid[:, moving[moving != a]], np.cos(turns), np.sin(turns)])
        x = x / np.maximum(x.std(axis=0), 1e-12)
        w, b, cv_mse[a] = ridge_cv(x[ok], resid[ok, a], REGRESSION_RIDGES * ok.sum() / 100.0)
        predicted[:, a] = x @ w + b
        fitted[a] = True
    return predicted, fitted, cv_mse


def regression_fill(z, estimate, pred, phase, period, fade=REGRESSION_FADE):
    """Stage 3 of the module docstring: the in-sequence regression, meeting the data at the gap ends.

    Parameters
    ----------
    z : ndarray, shape (T, m)
        Data, NaN = missing.
    estimate : ndarray, shape (T, m)
        Data where observed, the fill of stages 1 + 2 where not.
    pred : ndarray, shape (T, m)
        The model's prediction at every frame (from a projection of ``estimate``).
    phase : ndarray, shape (T,)
    period : float
        Cycle length in frames.
    fade : float
        Fade length, in cycles, of the regression's own error at a gap's
        bordering frames as it is carried into the gap.

    Returns
    -------
    ndarray, shape (T, m)
        The new estimate; observed entries unchanged, missing entries of
        channels with no regression (too few observed frames) unchanged.
    """
    ok = ~np.isnan(z)
    moving = _moving(z, ok)
    # two regressions whose errors differ: the residual on the residuals inherits what the
    # model gets wrong, the value on the values does not use the model; weighted by the
    # inverse of their cross-validation errors, the mix beats either
    of_resid, fitted, mse_resid = in_sequence_regression(estimate - pred, ok, phase, moving)
    of_value, _, mse_value = in_sequence_regression(estimate, ok, phase, moving)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(fitted, mse_value / (mse_resid + mse_value), 0.5)
    share = np.where(np.isfinite(share), share, 0.5)
    regressed = share * (pred + of_resid) + (1.0 - share) * of_value
    # the regression's own error at each gap's bordering observed frames, carried in and faded:
    # the fill meets the data at both ends, and the local error does not reach a long gap's middle
    regressed = regressed + carry_into_gaps(z, regressed, period / 8.0, fade=fade * period)
    return np.where(~ok & fitted[None, :], regressed, estimate)
