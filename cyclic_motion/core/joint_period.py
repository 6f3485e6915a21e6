"""Cycle lengths of a set of clips, short takes included (fewer than two cycles).

Eq. (1) needs two cycles: with fewer, the periods near the clip's length fold
one frame per bin and the coverage rule of :mod:`.period` refuses them. Many
library takes (the CMU runs 09_01-09_10: 128-152 frames of a ~90-frame
cycle) hold between 1.2 and 2 cycles. For those:

* **Relaxed coverage.** The same F statistic, admissible down to
  ``SHORT_COVERAGE`` of the (angle, bin) cells holding two frames: a clip of
  ``c`` cycles covers ``c - 1`` of the bins twice at its true period, so a
  threshold of 0.1 keeps the true period of a 1.2-cycle clip inside the
  admissible range with a margin (at exactly ``c - 1`` it would sit on the
  edge, where the too-short rule fires). With 0.15 and a limit of 1.2 cycles,
  5 of the 10 CMU runs cut to 1.2 cycles were refused (1.19 cycles of their
  estimate); with 0.1 and 1.15, none, and the periods of walks cut to 1.2-1.8
  cycles moved by no more than with 0.15 (median 1.1 frames from the whole
  clip's, local cadence drift included).
* **Joint estimate.** A short clip's own curve has fewer cells behind each
  value, so it is read together with the other clips': each clip's curve,
  divided by its maximum and drawn against the period in seconds, is averaged
  into a joint curve, and the short clip takes the admissible candidate that
  maximises *its own curve times the joint one*. A clip that alone has its
  true peak keeps it (its own term dominates); a spurious peak that no other
  take supports loses to a peak that they do. A clip on its own is its own
  joint curve (the product is its curve squared, the same argmax).
* **Refusal.** ``ShortSequenceError`` naming the clip if no candidate is
  admissible, if the best one is the longest admissible one while longer
  candidates exist (the criterion still rising: the cycle may be longer than
  the clip can show), if the refined period fits fewer than ``min_cycles``
  times, or if the other clips' joint curve peaks at twice or three times
  its period where it cannot show that (a clip of about one cycle folds well
  at half of it; this check applies to every clip, eq. (1)'s too).

A clip with two or more cycles keeps :func:`.period.estimate_period`
unchanged (its curve enters the joint one), unless a period longer than half
the clip outscores it clearly (see :func:`_longer_cycle`): then it is a short
take.
"""

from dataclasses import dataclass

import numpy as np

from .errors import ShortSequenceError
from .period import PeriodEstimate, candidate_periods, estimate_period, prepare_angles, refine_with_submultiples, stn_curve

#: Fewest cycles (of its own period) a clip must hold to take part in learning.
MIN_CYCLES = 1.15
#: Coverage threshold for clips shorter than two cycles (see module docstring).
SHORT_COVERAGE = 0.1
#: A peak beyond half the clip must beat eq. (1)'s estimate by this factor to replace it.
LONGER_CYCLE_FACTOR = 2.0


@dataclass
class ClipPeriod(PeriodEstimate):
    """:class:`~.period.PeriodEstimate` with how it was found.

    Attributes
    ----------
    method : str
        ``"eq1"`` (two cycles or more, eq. (1) alone) or ``"eq1-short-joint"``
        (relaxed coverage, steered by the joint curve).
    n_cycles : float
        Frames of the clip divided by its period.
    """

    method: str = "eq1"
    n_cycles: float = 0.0


def _normalised(curve, fps):
    """Curve divided by its maximum, against the period in seconds (NaN -> 0)."""
    total = np.nan_to_num(curve.total, nan=0.0)
    top = total.max()
    return curve.periods / fps, total / top if top > 0 else total


def estimate_periods(clips, min_period=None, max_period=None, min_cycles=MIN_CYCLES, return_errors=False):
    """Periods of several clips, short ones read with the joint curve.

    Parameters
    ----------
    clips : list of (angles, fps, name, channels)
        ``angles`` (T_i, m) with NaN = missing; ``name`` for messages;
        ``channels`` (names kept in the curves for plots) or None.
    min_period, max_period : float, optional
        Candidate range in frames of each clip (default: scaled by its fps).
    min_cycles : float
        Fewest cycles a clip must hold (default 1.15: "about 1.2").
    return_errors : bool
        Return a refused clip's :class:`~.errors.ShortSequenceError` in its
        place instead of raising it.

    Returns
    -------
    list of ClipPeriod (or ShortSequenceError with ``return_errors``)

    Raises
    ------
    ShortSequenceError
        The first clip too short for its period (without ``return_errors``).
    SequenceError
        A clip that cannot be read at all (no varying channel, Inf, bad range).
    """
    results, short, strict = [], [], []
    for i, (angles, fps, name, channels) in enumerate(clips):
        _, _, candidates = candidate_periods(fps, min_period, max_period, name)
        relaxed = stn_curve(angles, candidates, SHORT_COVERAGE, channels, name)
        try:
            est = estimate_period(angles, fps, min_period, max_period, channels=channels, name=name)
        except ShortSequenceError:
            est = None
        if est is None or _longer_cycle(relaxed, est.period, len(angles)):
            results.append(relaxed)
            short.append(i)
        else:
            results.append(ClipPeriod(est.period, est.stn_peak, est.curve, "eq1", len(angles) / est.period))
            strict.append(i)
    curves = [r.curve if isinstance(r, ClipPeriod) else r for r in results]
    drawn = [_normalised(c, clip[1]) if c.admissible.any() else None for c, clip in zip(curves, clips)]
    for i in short + strict:
        angles, fps, name, _ = clips[i]
        others = [d for j, d in enumerate(drawn) if j != i and d is not None]
        try:
            if i in short:
                results[i] = _short_clip(angles, fps, name, curves[i], others, min_period, max_period, min_cycles)
            else:
                _check_not_a_fraction(name, len(angles), results[i].period, fps, others, min_cycles)
        except ShortSequenceError as exc:
            if not return_errors:
                raise
            results[i] = exc
    return results


def _longer_cycle(relaxed, period, n_frames):
    """Whether a cycle too long for eq. (1)'s two-cycle rule outscores its estimate.

    Between 1.5 and 2 cycles the strict coverage rule cannot see the true
    period, and eq. (1) then returns the best of what it can see: on
    synthetic clips a noise-level peak near the shortest candidates (F 7-15
    against ~500 at the true period on the relaxed curve). A multiple of a
    true period scores about as well as the period itself (CMU 02_02: 2244 at
    240 frames against 1915 at its 117), so only a peak beyond ``n_frames / 2``
    at more than ``LONGER_CYCLE_FACTOR`` times the estimate's value counts.
    """
    beyond = relaxed.admissible & (relaxed.periods > n_frames / 2)
    if not beyond.any():
        return False
    at_estimate = np.interp(period, relaxed.periods, np.nan_to_num(relaxed.total, nan=0.0))
    return bool(np.nanmax(relaxed.total[beyond]) > LONGER_CYCLE_FACTOR * at_estimate)


def _check_not_a_fraction(name, n_frames, period, fps, others, min_cycles):
    """Refuse a clip whose period is half (a third) of the other clips' cycle, which it cannot hold.

    A clip of about one cycle folds well at half of it (the two legs move
    alike, half a cycle apart); the other takes then peak at the multiple.
    """
    if not others:
        return
    grid = np.unique(np.concatenate([s for s, _ in others]))
    theirs = fps * grid[int(np.argmax(np.mean([np.interp(grid, s, v, left=0.0, right=0.0) for s, v in others],
                                              axis=0)))]
    for k in (2, 3):
        if abs(theirs / (k * period) - 1) < 0.1 and n_frames < min_cycles * theirs:
            raise ShortSequenceError(
                f"{name}: its best period ({period:.1f} frames) is 1/{k} of the other clips' cycle "
                f"({theirs:.0f} frames), which {n_frames} frames hold fewer than {min_cycles:g} times")


def _short_clip(angles, fps, name, curve, others, min_period, max_period, min_cycles):
    """Period of one short clip; ``others`` are the other clips' normalised curves (seconds, value)."""
    n_frames = len(angles)
    lo, hi, candidates = candidate_periods(fps, min_period, max_period, name)
    if not curve.admissible.any():
        raise ShortSequenceError(f"{name}: {n_frames} frames hold fewer than {min_cycles:g} cycles of any period "
                                 f"in [{lo:g}, {hi:g}] frames")
    own = np.nan_to_num(curve.total, nan=0.0)
    own = own / own.max()
    seconds = curve.periods / fps
    drawn = np.array([np.interp(seconds, s, v, left=0.0, right=0.0) for s, v in others]).reshape(-1, seconds.size)
    joint = (own + drawn.sum(axis=0)) / (1 + len(others))
    score = np.where(curve.admissible, own * joint, -np.inf)
    best = int(np.argmax(score))
    last_admissible = int(np.flatnonzero(curve.admissible)[-1])
    if best == last_admissible and best < candidates.size - 1:
        raise ShortSequenceError(
            f"{name}: the signal-to-noise ratio still rises at {candidates[best]} frames, the longest period "
            f"{n_frames} frames can show {1 + SHORT_COVERAGE:g} times; the clip is shorter than "
            f"{min_cycles:g} cycles")
    x, valid, _ = prepare_angles(angles, name)
    period, peak = refine_with_submultiples(x, valid, float(candidates[best]), lo)
    _check_not_a_fraction(name, n_frames, period, fps, others, min_cycles)
    if n_frames < min_cycles * period:
        raise ShortSequenceError(
            f"{name}: {n_frames} frames hold {n_frames / period:.2f} cycles of the best period ({period:.1f} "
            f"frames); at least {min_cycles:g} are needed")
    return ClipPeriod(period, peak, curve, "eq1-short-joint", n_frames / period)
