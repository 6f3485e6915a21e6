"""What an observation term is: the interface the engine weighs particles with.

A term turns one block of particles' :class:`Measurements` into a
log-density per particle. The engine sums the ``tempered`` terms (image
evidence made of many correlated samples, flattened by ``options.temper``)
and the untempered ones (one number per frame: geometry) into the
particles' log-weights, in the order of :data:`~cyclic_motion.tracking.terms.TERMS`.
"""

import functools

import numpy as np

from ..likelihood import project


class Measurements:
    """What the terms read of one block of particles at frame ``t`` (computed once, shared).

    Parameters
    ----------
    t : int
        Frame.
    pose : PoseBatch
        The block's n poses.
    geometry : BodyGeometry
    scale : ndarray, shape (n,), optional
        The poses' scales (the body's size in the state).
    airborne : ndarray of bool, shape (n,), optional
        Poses with no foot down (a runner's flight phase, from the dynamics).

    Attributes
    ----------
    now : tuple of ndarray, shape (L, S, n), or None
        The block's surface samples of frame ``t`` and their visibility
        (filled by the engine when a term needs the surface).
    residual : tuple of ndarray, shape (L, n) each, or None
        Mean squared difference of ``now`` with the previous frame's samples,
        and the number of points visible in both.
    body : ndarray, shape (n,), or None
        The silhouette's body side, summed in the same pass.
    occluded : ndarray of bool, shape (L, n), or None
        Limbs that counted as occluded (set by the appearance term).
    """

    def __init__(self, t, pose, geometry, scale=None, airborne=None):
        self.t, self.pose, self.geometry, self.scale, self.airborne = t, pose, geometry, scale, airborne
        self.now = self.residual = self.body = self.occluded = None

    @functools.cached_property
    def extremes(self):
        """``(low, row, top)`` of :meth:`BodyGeometry.extremes`, each (n,)."""
        return self.geometry.extremes(self.pose)

    @functools.cached_property
    def axes(self):
        """Limb axes in camera coordinates, (L, 2, 3, n)."""
        return self.geometry.axes(self.pose)

    @functools.cached_property
    def axes_uvz(self):
        """Pixels and depths of :attr:`axes`, each (L, 2, n)."""
        return project(self.geometry.camera.K, self.axes)


class Term:
    """An observation term (subclasses set the class attributes and define ``__call__``).

    Attributes
    ----------
    name : str
        Its name in results and messages (``options.terms`` order).
    option : str
        The :class:`~cyclic_motion.tracking.options.TrackerOptions` switch that turns it on.
    image : bool
        It reads the image (the prior-only baseline has no such term).
    tempered : bool
        Scaled by ``options.temper``.
    requires : tuple of str
        Terms it is only used with.
    needs_surface : bool
        It reads the surface samples (:attr:`Measurements.now`, ``residual``, ``body``).
    """

    name = ""
    option = ""
    image = True
    tempered = False
    requires = ()
    needs_surface = False

    def start(self, tracker):
        """Called once before frame 0 (calibration); nothing by default."""

    def begin_frame(self, t):
        """Called in the engine's thread before frame ``t``'s blocks are weighed (read what the blocks share)."""

    def __call__(self, m):  # pragma: no cover - defined by subclasses
        """Log-density per particle, shape (n,), of :class:`Measurements` ``m`` (frames t >= 1)."""
        raise NotImplementedError


def on_edge(row, edge, sigma):
    """N(0, ``sigma``) log-density of image rows ``row`` (n,) about a foreground edge row (0 without one)."""
    return 0.0 if edge is None else -0.5 * ((np.asarray(row) - edge) / sigma) ** 2
