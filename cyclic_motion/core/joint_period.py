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
  the clip can show), or if the refined period fits fewer than
  ``min_cycles`` times.

A clip with two or more cycles keeps :func:`.period.estimate_period`
unchanged (its curve enters the joint one).
"""

from dataclasses import dataclass

import numpy as np

from .errors import ShortSequenceError
from .period import PeriodEstimate, candidate_periods, estimate_period, prepare_angles, refine_with_submultiples, stn_curve

#: Fewest cycles (of its own period) a clip must hold to take part in learning.
MIN_CYCLES = 1.15
#: Coverage threshold for clips shorter than two cycles (see module docstring).
SHORT_COVERAGE = 0.1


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


def estimate_periods(clips, min_period=None, max_period=None, min_cycles=MIN_CYCLES, channels=None,
                     return_errors=False):
    """Periods of several clips, short ones read with the joint curve.

    Parameters
    ----------
    clips : list of (angles, fps, name)
        ``angles`` (T_i, m) with NaN = missing; ``name`` for messages.
    min_period, max_period : float, optional
        Candidate range in frames of each clip (default: scaled by its fps).
    min_cycles : float
        Fewest cycles a clip must hold (default 1.15: "about 1.2").
    channels : sequence of str, optional
        Channel names kept in the curves (for plots).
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
    results, short = [], []
    for i, (angles, fps, name) in enumerate(clips):
        try:
            est = estimate_period(angles, fps, min_period, max_period, channels=channels, name=name)
            results.append(ClipPeriod(est.period, est.stn_peak, est.curve, "eq1", len(angles) / est.period))
        except ShortSequenceError:
            _, _, candidates = candidate_periods(fps, min_period, max_period, name)
            results.append(stn_curve(angles, candidates, SHORT_COVERAGE, channels, name))
            short.append(i)
    curves = [r.curve if isinstance(r, ClipPeriod) else r for r in results]
    drawn = [_normalised(c, fps) for c, (_, fps, _) in zip(curves, clips) if c.admissible.any()]
    for i in short:
        angles, fps, name = clips[i]
        try:
            results[i] = _short_clip(angles, fps, name, curves[i], drawn, min_period, max_period, min_cycles)
        except ShortSequenceError as exc:
            if not return_errors:
                raise
            results[i] = exc
    return results


def _short_clip(angles, fps, name, curve, drawn, min_period, max_period, min_cycles):
    n_frames = len(angles)
    lo, hi, candidates = candidate_periods(fps, min_period, max_period, name)
    if not curve.admissible.any():
        raise ShortSequenceError(f"{name}: {n_frames} frames hold fewer than {min_cycles:g} cycles of any period "
                                 f"in [{lo:g}, {hi:g}] frames")
    own = np.nan_to_num(curve.total, nan=0.0)
    own = own / own.max()
    seconds = curve.periods / fps
    joint = np.mean([np.interp(seconds, s, v, left=0.0, right=0.0) for s, v in drawn], axis=0)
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
    if n_frames < min_cycles * period:
        raise ShortSequenceError(
            f"{name}: {n_frames} frames hold {n_frames / period:.2f} cycles of the best period ({period:.1f} "
            f"frames); at least {min_cycles:g} are needed")
    return ClipPeriod(period, peak, curve, "eq1-short-joint", n_frames / period)
