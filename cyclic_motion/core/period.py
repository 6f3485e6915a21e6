"""Cycle length by the signal-to-noise criterion, eq. (1) of the paper.

For a candidate period p the frames are folded onto phase bins and each angle
scores the one-way ANOVA F statistic of the folded data::

    F_a(p) = (SS_between / (G - 1)) / (SS_within / (N - G))

with N the valid frames of angle a and G its non-empty bins. Under white noise
F is about 1 at every p, so the summed curve ``stn_ratio(p) = sum_a F_a(p)`` is
not biased towards long or short periods. Missing frames (NaN) are left out of
both sums. Constant and all-missing angles carry no information about the
period and are left out of the sum (a sequence with no varying angle is an
error).

Decisions (docs/LEARNING.md):

* **Coverage.** A candidate is admissible only if most (``min_coverage``,
  default 0.5) of the (angle, bin) cells hold two or more valid frames. Short
  walks (2-4 cycles) otherwise reward periods near the sequence length, whose
  bins hold one frame and no within-bin noise.
* **Too short.** A sequence must hold two cycles of its period
  (``T >= 2 p``), and the best admissible candidate must not be the longest
  admissible one when that limit comes from coverage rather than from
  ``max_period`` (the criterion still rising there means the true cycle does
  not fit twice): SequenceError otherwise.
* **Multiples.** The refined peak is compared with its halves and thirds scored
  at their exact fractional values; a better sub-multiple wins (integer folds
  of a long sequence favour multiples of a fractional period).
* **Sub-frame refinement.** Real periods are scored by a fractional fold:
  phase ``(t mod p) / p`` cut into ``floor(p)`` equal bins, which equals the
  ordinary fold for integer p. The integer peak is refined within ``p0 +- 1``
  by a coarse grid and a bounded Brent search.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import find_peaks

from .errors import SequenceError, ShortSequenceError

#: Candidate range at 120 frames per second (the paper's {50, ..., 250}); scaled by fps.
DEFAULT_RANGE_120 = (50.0, 250.0)


def default_period_range(fps):
    """Return the default (min, max) candidate period in frames at ``fps``."""
    scale = float(fps) / 120.0
    return DEFAULT_RANGE_120[0] * scale, DEFAULT_RANGE_120[1] * scale


@dataclass
class StnCurve:
    """The signal-to-noise curve of one sequence.

    Attributes
    ----------
    periods : ndarray, shape (P,)
        Candidate periods in frames.
    per_channel : ndarray, shape (P, m)
        F statistic per angle (NaN for unused angles and inadmissible periods).
    total : ndarray, shape (P,)
        Sum over used angles (NaN where inadmissible).
    admissible : ndarray of bool, shape (P,)
        Coverage constraint satisfied.
    coverage : ndarray, shape (P,)
        Fraction of (angle, bin) cells with two or more valid frames.
    used : ndarray of bool, shape (m,)
        Angles that vary and entered the sum.
    channels : tuple of str
    """

    periods: np.ndarray
    per_channel: np.ndarray
    total: np.ndarray
    admissible: np.ndarray
    coverage: np.ndarray
    used: np.ndarray
    channels: tuple


@dataclass
class PeriodEstimate:
    """Result of :func:`estimate_period`.

    Attributes
    ----------
    period : float
        Refined period in frames.
    stn_peak : float
        Summed F statistic at ``period``.
    curve : StnCurve
        The whole curve over integer candidates.
    """

    period: float
    stn_peak: float
    curve: StnCurve


def usable_channels(angles, rtol=1e-9):
    """Angles with at least three valid frames that are not constant.

    Parameters
    ----------
    angles : ndarray, shape (T, m)

    Returns
    -------
    ndarray of bool, shape (m,)
    """
    valid = ~np.isnan(angles)
    counts = valid.sum(axis=0)
    with np.errstate(invalid="ignore"):
        top = np.max(np.where(valid, angles, -np.inf), axis=0)
        spread = top - np.min(np.where(valid, angles, np.inf), axis=0)
    scale = np.maximum(1.0, np.nanmax(np.abs(np.where(valid, angles, 0.0)), axis=0))
    return (counts >= 3) & (spread > rtol * scale)


def prepare_angles(angles, name="sequence"):
    """Centred angles of the varying channels, as the fold functions take them.

    Parameters
    ----------
    angles : array_like, shape (T, m)
        NaN marks missing frames.
    name : str
        Used in error messages.

    Returns
    -------
    x : ndarray, shape (T, m_used)
        Centred, zero where missing.
    valid : ndarray, shape (T, m_used)
        1.0 where observed.
    used : ndarray of bool, shape (m,)
    """
    angles = np.asarray(angles, dtype=np.float64)
    if angles.ndim != 2:
        raise SequenceError(f"{name}: angles must be (T, m), got shape {angles.shape}")
    if np.isinf(angles).any():
        t, a = np.argwhere(np.isinf(angles))[0]
        raise SequenceError(f"{name}: infinite value at frame {t}, channel {a}")
    used = usable_channels(angles)
    if not used.any():
        raise SequenceError(f"{name}: no channel varies (all are constant or missing)")
    x = angles[:, used]
    valid = ~np.isnan(x)
    # centring keeps the sums of squares free of cancellation
    x = np.where(valid, x - np.nanmean(x, axis=0), 0.0)
    return x, valid.astype(np.float64), used


def _anova_f(between_raw, groups, total_sq, n_valid):
    """One-way ANOVA F of centred data.

    ``between_raw`` is sum over bins of S_b**2 / n_b, ``groups`` the non-empty
    bins; the grand sum of centred data is zero, so SS_between = between_raw.
    """
    ss_within = np.maximum(total_sq - between_raw, 1e-12 * total_sq)
    df_b = np.maximum(groups - 1, 1)
    df_w = n_valid - groups
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (between_raw / df_b) / (ss_within / df_w)
    return np.where(df_w > 0, f, np.nan)


def _f_statistic(sums, counts, total_sq, n_valid):
    """F per angle from per-bin sums (G, m) and counts (G, m) of centred data."""
    with np.errstate(divide="ignore", invalid="ignore"):
        between_raw = np.where(counts > 0, sums**2 / counts, 0.0).sum(axis=0)
    return _anova_f(between_raw, (counts > 0).sum(axis=0), total_sq, n_valid)


def stn_curve(angles, periods, min_coverage=0.5, channels=None, name="sequence"):
    """Evaluate eq. (1) over integer candidate periods.

    Parameters
    ----------
    angles : array_like, shape (T, m)
        NaN marks missing frames.
    periods : array_like of int, shape (P,)
        Candidate periods in frames (integers; see :func:`fractional_stn` for real ones).
    min_coverage : float
        Admissibility threshold (see module docstring).
    channels : sequence of str, optional
        Names, kept for reports and plots.
    name : str
        Used in error messages.

    Returns
    -------
    StnCurve
    """
    x, valid, used = prepare_angles(angles, name)
    return _curve(x, valid, used, periods, min_coverage, channels)


def _curve(x, valid, used, periods, min_coverage, channels):
    periods = np.asarray(periods, dtype=np.int64)
    n_frames, m_used = x.shape
    pmax = int(periods.max())
    # values and validity side by side, zero-padded: padding adds neither sum
    # nor count, so a reshape folds exactly (a matrix-vector product with ones
    # is the fastest sum over cycles)
    padded = np.zeros((n_frames + pmax, 2 * m_used))
    padded[:n_frames, :m_used], padded[:n_frames, m_used:] = x, valid
    flat = padded.reshape(-1)
    starts = np.concatenate([[0], np.cumsum(periods)])
    folded = np.empty((starts[-1], 2 * m_used))
    for i, p in enumerate(periods):
        k = -(-n_frames // p)
        folded[starts[i]: starts[i + 1]] = (np.ones(k) @ flat[: k * p * 2 * m_used].reshape(k, -1)).reshape(p, -1)
    sums, counts = folded[:, :m_used], folded[:, m_used:]
    ratio = sums**2 / np.maximum(counts, 1.0)  # sums are 0 where counts are
    between_raw = np.add.reduceat(ratio, starts[:-1], axis=0)
    groups = np.add.reduceat((counts > 0).astype(np.float64), starts[:-1], axis=0)
    two_plus = np.add.reduceat((counts >= 2).astype(np.float64), starts[:-1], axis=0)
    f = _anova_f(between_raw, groups, (x**2).sum(axis=0), valid.sum(axis=0))
    coverage = two_plus.sum(axis=1) / (periods * m_used)
    per = np.full((periods.size, used.size), np.nan)
    per[:, used] = f
    admissible = coverage >= min_coverage
    total = np.where(admissible, np.nansum(per, axis=1), np.nan)
    per[~admissible] = np.nan
    names = tuple(channels) if channels is not None else tuple(str(i) for i in range(per.shape[1]))
    return StnCurve(periods.astype(np.float64), per, total, admissible, coverage, used, names)


def fractional_stn(angles, period, name="sequence"):
    """Summed F statistic of eq. (1) at a real period (fractional fold).

    Parameters
    ----------
    angles : array_like, shape (T, m)
    period : float
        Period in frames, at least 2.

    Returns
    -------
    float
    """
    x, valid, _ = prepare_angles(angles, name)
    return _fractional(x, valid, period)


def _fractional(x, valid, period):
    n_frames, m_used = x.shape
    n_bins = int(np.floor(period))
    t = np.arange(n_frames, dtype=np.float64)
    bins = np.minimum((np.mod(t, period) * (n_bins / period)).astype(np.int64), n_bins - 1)
    index = (bins[:, None] + n_bins * np.arange(m_used)[None, :]).ravel()
    size = n_bins * m_used
    sums = np.bincount(index, weights=x.ravel(), minlength=size).reshape(m_used, n_bins).T
    counts = np.bincount(index, weights=valid.ravel(), minlength=size).reshape(m_used, n_bins).T
    f = _f_statistic(sums, counts, (x**2).sum(axis=0), valid.sum(axis=0))
    return float(np.nansum(f))


def _refine(x, valid, period):
    score = lambda p: _fractional(x, valid, p)  # noqa: E731
    grid = [p for p in (period - 0.5, period, period + 0.5) if p >= 2.0]
    values = [score(p) for p in grid]
    best_p, best_s = grid[int(np.argmax(values))], max(values)
    res = minimize_scalar(lambda p: -score(p), bounds=(max(2.0, best_p - 0.5), best_p + 0.5),
                          method="bounded", options={"xatol": 0.01})
    if -res.fun > best_s:
        best_p, best_s = float(res.x), float(-res.fun)
    return float(best_p), float(best_s)


def candidate_periods(fps, min_period=None, max_period=None, name="sequence"):
    """The candidate range and integer candidates of the period search.

    Parameters
    ----------
    fps : float
    min_period, max_period : float, optional
        In frames; default :func:`default_period_range`.
    name : str

    Returns
    -------
    lo, hi : float
    candidates : ndarray of int, shape (P,)
    """
    lo, hi = default_period_range(fps)
    lo = lo if min_period is None else float(min_period)
    hi = hi if max_period is None else float(max_period)
    if not (2 <= lo <= hi):
        raise SequenceError(f"{name}: invalid candidate period range [{lo}, {hi}] frames")
    candidates = np.arange(int(np.ceil(lo)), int(np.floor(hi)) + 1)
    if candidates.size == 0:
        raise SequenceError(f"{name}: no integer period in [{lo}, {hi}] frames")
    return lo, hi, candidates


def refine_with_submultiples(x, valid, period, lo):
    """Sub-frame refinement of an integer peak, then the check of its half and third.

    Parameters
    ----------
    x, valid : ndarray, shape (T, m_used)
        Prepared data (centred, zero where missing) and validity.
    period : float
        Integer peak.
    lo : float
        Shortest admissible period.

    Returns
    -------
    period, stn : float
    """
    period, peak = _refine(x, valid, period)
    # On long sequences an integer fold smears a fractional period P (drift
    # of |p - P| frames per cycle) more than it smears 2P or 3P, so the
    # integer peak can sit on a multiple. Scored at the exact fraction, the
    # true period wins (F halves per extra cycle folded together).
    for k in (2, 3):
        sub = period / k
        if sub >= lo and _fractional(x, valid, sub) > peak:
            return _refine(x, valid, sub)
    return period, peak


def estimate_period(angles, fps, min_period=None, max_period=None, min_coverage=0.5, refine=True,
                    channels=None, name="sequence"):
    """Estimate the cycle length of one sequence.

    Parameters
    ----------
    angles : array_like, shape (T, m)
        NaN marks missing frames.
    fps : float
        Frames per second (scales the default candidate range).
    min_period, max_period : float, optional
        Candidate range in frames; default :func:`default_period_range`.
    min_coverage : float
        See module docstring.
    refine : bool
        Sub-frame refinement of the peak.
    channels : sequence of str, optional
    name : str
        File or sequence name for error messages.

    Returns
    -------
    PeriodEstimate

    Raises
    ------
    SequenceError
        No admissible candidate, or the sequence holds fewer than two cycles.
    """
    lo, hi, candidates = candidate_periods(fps, min_period, max_period, name)
    n_frames = np.shape(angles)[0]
    if n_frames < 2 * candidates[0]:
        raise ShortSequenceError(
            f"{name}: {n_frames} frames are fewer than two cycles of the shortest candidate period "
            f"({candidates[0]} frames)"
        )
    x, valid, used = prepare_angles(angles, name)
    curve = _curve(x, valid, used, candidates, min_coverage, channels)
    if not curve.admissible.any():
        raise ShortSequenceError(
            f"{name}: {n_frames} frames hold fewer than two observed cycles of any period in [{lo:g}, {hi:g}] frames"
        )
    best = int(np.nanargmax(curve.total))
    last_admissible = int(np.flatnonzero(curve.admissible)[-1])
    if best == last_admissible and best < candidates.size - 1:
        raise ShortSequenceError(
            f"{name}: the signal-to-noise ratio still rises at {candidates[best]} frames, the longest period "
            f"{n_frames} frames can hold twice; the sequence is shorter than two cycles"
        )
    period, peak = float(candidates[best]), float(curve.total[best])
    if refine:
        period, peak = refine_with_submultiples(x, valid, period, lo)
    if n_frames < 2 * period:
        raise ShortSequenceError(
            f"{name}: {n_frames} frames hold fewer than two cycles of the best period ({period:.1f} frames)"
        )
    return PeriodEstimate(period, peak, curve)


def knee_event_period(angles, channels, fps, legs=("LeftLeg:Xrotation", "RightLeg:Xrotation")):
    """An estimate of the cycle length independent of eq. (1), from gait events.

    Swing-phase knee flexion (the largest peak of each knee's flexion angle,
    located to sub-frame precision by a parabola) happens once per cycle per
    leg. One common period is fitted by least squares to all peak times, with
    a separate phase per leg. Used to cross-check :func:`estimate_period` on
    real walks (tests, benchmarks); it needs at least two peaks of one leg.

    Parameters
    ----------
    angles : ndarray, shape (T, m)
    channels : sequence of str
    fps : float
    legs : tuple of str
        Knee flexion channels (positive = flexion, CMU/BVH convention).

    Returns
    -------
    float
        Period in frames.

    Raises
    ------
    SequenceError
        A knee channel is absent, or no leg has two peaks and the two legs'
        peaks do not alternate (or are fewer than two).
    """
    rows, times, events = [], [], []
    for leg, channel in enumerate(legs):
        if channel not in channels:
            raise SequenceError(f"knee channel {channel} not present")
        x = angles[:, list(channels).index(channel)]
        peaks, _ = find_peaks(x, distance=int(0.5 * fps), prominence=0.5 * np.ptp(x))
        peaks = peaks[(peaks > 0) & (peaks < len(x) - 1)]
        a, b, c = x[peaks - 1], x[peaks], x[peaks + 1]
        t = peaks + 0.5 * (a - c) / np.where(a - 2 * b + c < 0, a - 2 * b + c, -np.inf)
        events += [(tt, leg) for tt in t]
        if t.size < 2:
            continue
        k = np.round((t - t[0]) / np.median(np.diff(t)))
        rows += [(leg, kk) for kk in k]
        times += list(t)
    if not times:
        return _alternating_event_period(events)
    design = np.zeros((len(times), len(legs) + 1))
    for r, (leg, k) in enumerate(rows):
        design[r, leg], design[r, -1] = 1.0, k
    return float(np.linalg.lstsq(design, np.array(times), rcond=None)[0][-1])


def _alternating_event_period(events):
    """Period from swing peaks of both legs taken half a cycle apart.

    Parameters
    ----------
    events : list of (time, leg)

    Returns
    -------
    float
    """
    events = sorted(events)
    legs = [leg for _, leg in events]
    if len(events) < 2 or any(a == b for a, b in zip(legs, legs[1:])):
        raise SequenceError("fewer than two knee-flexion peaks of one leg, and the two legs' peaks do not "
                            "alternate: no event-based period")
    times = np.array([t for t, _ in events])
    half = np.polyfit(np.arange(times.size), times, 1)[0]
    return float(2.0 * half)
