"""The root's horizontal travel of a synthesised walk, from the planted foot.

The model describes joint angles only; a root that moves at a speed of its own
(the training stride, whatever the sliders do to the legs) makes the feet
slide. Here the root moves, frame by frame, by what keeps the stance foot's
contact point in place (:class:`~.foot_contact.FootContact`, the tracker's
contact logic). Its height puts the lowest point of the feet on the floor
(Y = 0): a walker always has a foot down. A root at a constant height, as the
learnt mean, let the stance foot sink and rise by a few centimetres (the
model has no pelvis rotation to absorb it), so that on some settings a toe
was lowest while pushing off rather than while planted; the bob this gives
the pelvis is 7-10 cm per cycle on the subject-07 model against 3-7 cm in
the captures. The travel is a function of the phase alone: it is integrated
once per cycle on a fine phase grid, so the cadence changes the speed but not
the stride, and any phase (any frame rate, any cycle length) is read off the
same curve. The walk's angles are periodic, so the travel over a cycle is one
constant vector: a cycle's last key is its first plus that offset, which a
Cycles modifier repeats without a jump.

The model's angles are relative to the pelvis, and the captures carry the
pelvis tilted (subject 07: 5.6-7.4 degrees, mostly forward). A synthesised
root that is only turned to its heading stands the pelvis upright, which
leans the whole walker back by that much and shortens the stride the legs
carry it by 5-8 % (the subject-07 walks' own angles: 1.41-2.00 leg lengths
per cycle upright against 1.50-2.12 with their mean tilt, and 1.54-2.07 in the
captures). So the root keeps the training walks' tilt, turned to the walk's
heading: at each phase the pelvis's pitch and roll as the captures had them at
that moment of the cycle (:func:`tilt_curve`, :func:`model_tilt`; it rolls by
about 12 degrees a cycle), or, for a model saved before the curve, their mean
(:func:`mean_tilt`).
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from scipy.spatial.transform import Rotation, Slerp

from . import fourier
from .body import BodyModel
from .foot_contact import FOOT_SPECS, FootContact, forward_direction
from .rotations import axis_rotation, euler_to_matrix

#: Phase steps per cycle the travel is integrated on (about a 120 fps frame each).
STEPS = 256


@dataclass(frozen=True)
class CycleTravel:
    """The root's horizontal travel over one cycle.

    Attributes
    ----------
    grid : ndarray, shape (S + 1,)
        Phases 0 .. 1.
    travel : ndarray, shape (S + 1, 3)
        Root offset from phase 0 at each grid phase (file axes, Y up; Y is 0).
    height : ndarray, shape (S + 1,)
        Root height that puts the feet's lowest point on the floor (Y = 0).
    foot : ndarray of int, shape (S,)
        The planted foot over each step (0 the first foot limb, left; 1 right).
    """

    grid: np.ndarray
    travel: np.ndarray
    height: np.ndarray
    foot: np.ndarray

    @property
    def per_cycle(self):
        """ndarray, shape (3,): the offset one cycle adds."""
        return self.travel[-1]

    def at(self, phase):
        """Root offsets at any phases, relative to phase 0.

        Parameters
        ----------
        phase : array_like, shape (P,)

        Returns
        -------
        ndarray, shape (P, 3)
        """
        phase = np.asarray(phase, dtype=np.float64).ravel()
        whole = np.floor(phase)
        frac = phase - whole
        out = whole[:, None] * self.per_cycle
        for k in (0, 2):
            out[:, k] += np.interp(frac, self.grid, self.travel[:, k])
        return out

    def heading(self, forward):
        """The yaw (radians about +Y) that turns the cycle's travel onto ``forward``.

        The legs' angles relative to the pelvis carry the mean walk a few degrees
        off the skeleton's forward direction (the subject-07 model: 3 degrees); turned
        by this yaw the walker faces where it goes.

        Parameters
        ----------
        forward : ndarray, shape (3,)
            Horizontal, file axes.
        """
        return yaw_between(self.per_cycle, forward)

    def height_at(self, phase):
        """Root heights at any phases, shape (P,) (the cycle's height curve is periodic)."""
        phase = np.asarray(phase, dtype=np.float64).ravel()
        return np.interp(phase - np.floor(phase), self.grid, self.height)


@lru_cache(maxsize=8)
def _contact(skeleton, channels, rotation_order):
    """The feet of a skeleton, built once (the live preview asks on every slider move).

    Skeletons are immutable and hash by identity, so a cached entry never goes stale.
    """
    return FootContact(BodyModel(skeleton, specs=FOOT_SPECS), channels, rotation_order)


def yaw_between(a, b):
    """Yaw (radians about +Y) that turns the horizontal part of ``a`` onto that of ``b``.

    Parameters
    ----------
    a, b : ndarray, shape (3,)
        File axes (Y up).
    """
    return float(np.arctan2(a[2] * b[0] - a[0] * b[2], a[0] * b[0] + a[2] * b[2]))


def mean_tilt(sequences):
    """The training walks' mean root orientation with its heading taken out.

    Each walk's mean root rotation (scipy's chordal mean over its frames) is
    turned back by its heading (the yaw that carries the skeleton's rest
    forward direction onto where the rotated toes point); what remains, the
    pelvis's pitch and roll, is averaged over the walks, weighted by frames.

    Parameters
    ----------
    sequences : sequence of MotionSequence
        With root rotations (radians, their ``rotation_order``) and skeletons;
        sequences without either, or frames with NaN, are left out.

    Returns
    -------
    ndarray, shape (3, 3)
        Identity when no sequence has a root rotation.
    """
    tilts, weights = [], []
    for s in sequences:
        if s.root_rotation is None or s.skeleton is None:
            continue
        rr = s.root_rotation[np.isfinite(s.root_rotation).all(axis=1)]
        if not len(rr):
            continue
        R = Rotation.from_matrix(euler_to_matrix(rr, s.rotation_order)).mean().as_matrix()
        forward = forward_direction(s.skeleton)
        yaw = yaw_between(forward, R @ forward)
        tilts.append(axis_rotation("Y", -yaw) @ R)
        weights.append(len(rr))
    if not tilts:
        return np.eye(3)
    return Rotation.from_matrix(np.array(tilts)).mean(weights=np.array(weights, dtype=np.float64)).as_matrix()


def cycle_travel(angles_at, skeleton, channels, rotation_order="ZYX", steps=STEPS, tilt=None):
    """Integrate the planted foot's root displacement over one cycle.

    Parameters
    ----------
    angles_at : callable
        ``angles_at(phase (P,)) -> (P, m)`` joint angles of the walk, periodic in phase.
    skeleton : Skeleton
        With canonical (or bone-map detectable) leg and foot joints.
    channels : sequence of str, length m
    rotation_order : str
    steps : int
    tilt : ndarray, shape (3, 3) or (steps + 1, 3, 3), optional
        The root's orientation without its heading: constant (:func:`mean_tilt`)
        or at each of the ``steps + 1`` phases ``k / steps`` (:func:`tilt_at` of
        the model's curve); default upright.

    Returns
    -------
    CycleTravel
        Travel in the axes of the tilted, not yet turned, root.

    Raises
    ------
    RetargetError
        The skeleton lacks a joint the feet need.
    """
    contact = _contact(skeleton, tuple(channels), rotation_order)
    grid = np.arange(steps + 1) / steps
    angles = np.asarray(angles_at(grid), dtype=np.float64)
    angles[-1] = angles[0]  # exactly periodic: the cycle closes on the same pose
    R = np.broadcast_to(np.eye(3) if tilt is None else np.asarray(tilt, dtype=np.float64), (steps + 1, 3, 3)).copy()
    R[-1] = R[0]  # exactly periodic, as the angles
    pts = contact.points(angles, R)
    foot, step = contact.stance(pts[..., :-1], pts[..., 1:], R[1:])
    travel = np.vstack([np.zeros((1, 3)), np.cumsum(step, axis=0)])
    return CycleTravel(grid, travel, -pts[:, 1, :].astype(np.float64).min(axis=0), foot)


def model_travel(model, coeffs, steps=STEPS):
    """:func:`cycle_travel` of a model's walk.

    Parameters
    ----------
    model : CyclicMotionModel
        With a skeleton.
    coeffs : ndarray, shape (q,)
        Component coefficients (not sigma units).

    Returns
    -------
    CycleTravel
    """
    # One walk: its curves' coefficients summed once, then one product per phase grid
    # (model.evaluate mixes the components at every phase, 10x slower at 257 phases).
    coef = model.mean_coef_ + np.einsum("q,qmf->mf", np.asarray(coeffs, dtype=np.float64), model.components_coef_)
    return cycle_travel(lambda p: fourier.basis(p, coef.shape[1]) @ coef.T, model.skeleton_, model.channels_,
                        model.rotation_order_, steps, model_tilt(model, np.arange(steps + 1) / steps))


def model_tilt(model, phase):
    """The root's orientation without its heading at each phase: the model's curve, or its constant tilt.

    Parameters
    ----------
    model : CyclicMotionModel
    phase : array_like, shape (P,)

    Returns
    -------
    ndarray, shape (P, 3, 3)
        :func:`tilt_at` of ``root_tilt_curve_``; ``root_tilt_`` at every phase
        for a model saved before the curve was learnt.
    """
    phase = np.asarray(phase, dtype=np.float64).ravel()
    curve = getattr(model, "root_tilt_curve_", None)
    if curve is None:
        return np.broadcast_to(np.asarray(model.root_tilt_, dtype=np.float64), (phase.size, 3, 3)).copy()
    return tilt_at(curve, phase)


def tilt_at(curve, phase):
    """A tilt curve (:func:`tilt_curve`) at any phases, by spherical interpolation between its bins.

    Parameters
    ----------
    curve : ndarray, shape (B, 3, 3)
        Bin k's mean tilt, taken at the bin's centre (k + 0.5) / B.
    phase : array_like, shape (P,)
        Cycles; taken modulo 1.

    Returns
    -------
    ndarray, shape (P, 3, 3)
    """
    curve = np.asarray(curve, dtype=np.float64)
    bins = curve.shape[0]
    centres = (np.arange(bins) + 0.5) / bins
    # one bin beyond each end, so that the interpolation wraps around the cycle
    times = np.concatenate([[centres[-1] - 1.0], centres, [centres[0] + 1.0]])
    rotations = Rotation.from_matrix(np.concatenate([curve[-1:], curve, curve[:1]]))
    return Slerp(times, rotations)(np.mod(np.asarray(phase, dtype=np.float64).ravel(), 1.0)).as_matrix()


#: Phase bins of :func:`tilt_curve`.
TILT_BINS = 32


def tilt_curve(sequences, periods, offsets, bins=TILT_BINS):
    """The training walks' root orientation, heading taken out, as a function of the gait phase.

    Each frame's root rotation is turned back by its own heading (the yaw of
    the rotated rest forward direction, as in :func:`mean_tilt`); what remains,
    the pelvis's pitch and roll at that moment of the cycle, is averaged per
    phase bin over all the walks' frames (scipy's chordal mean). The pelvis
    rocks by about 5 degrees each way once a cycle (CMU walks), which a
    constant tilt does not hold.

    Parameters
    ----------
    sequences : sequence of MotionSequence
    periods, offsets : array_like, shape (n,)
        Each sequence's period and phase offset in frames (the model's
        ``periods_``, ``offsets_``): frame t is at phase ``(t - offset) / period`` mod 1.
    bins : int

    Returns
    -------
    ndarray, shape (bins, 3, 3) or None
        Bin k covers phases [k / bins, (k + 1) / bins). None when a bin has no
        frame or no sequence has a root rotation.
    """
    per_bin = [[] for _ in range(bins)]
    for s, period, offset in zip(sequences, periods, offsets):
        if s.root_rotation is None or s.skeleton is None:
            continue
        frames = np.flatnonzero(np.isfinite(s.root_rotation).all(axis=1))
        R = euler_to_matrix(s.root_rotation[frames], s.rotation_order)
        forward = forward_direction(s.skeleton)
        yaw = np.array([yaw_between(forward, f) for f in R @ forward])
        tilts = axis_rotation("Y", -yaw) @ R
        k = np.floor(np.mod((frames - offset) / period, 1.0) * bins).astype(np.int64) % bins
        for b in range(bins):
            per_bin[b].extend(tilts[k == b])
    if any(len(b) == 0 for b in per_bin):
        return None
    return np.array([Rotation.from_matrix(np.array(b)).mean().as_matrix() for b in per_bin])
