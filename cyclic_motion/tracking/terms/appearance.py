"""The paper's image likelihood, eqs. (4)-(5), as a term: limbs' texture from frame to frame.

Each limb's surface samples at the particle's pose in I_t are compared with
the same points at its previous pose in I_{t-1}, with an obliqueness-dependent
noise and occlusion by depth order (:class:`~cyclic_motion.tracking.likelihood.ImageLikelihood`).
The engine keeps every particle's samples of the previous frame, so each
frame places and samples the body once. sigma_0 is calibrated from the
initial state's residuals between frames 0 and 1 (no truth).
"""

import numpy as np

from ..likelihood import ImageLikelihood, adjacency, calibrate_sigma
from .base import Term


class AppearanceTerm(Term):
    """Log of eq. (5) per particle; sets :attr:`Measurements.occluded`.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    size : tuple of int
        (width, height).
    radii : ndarray, shape (L, 2)
    adjacent : ndarray of bool, shape (L, L)
    sigma_slope : float

    Attributes
    ----------
    likelihood : ImageLikelihood
        With the calibrated sigma_0 after :meth:`start`.
    sigma0 : float
        NaN before :meth:`start`.
    """

    name = "appearance"
    option = ""            # always on with an image (eqs. 4-5 are the paper's tracker)
    tempered = True
    needs_surface = True

    def __init__(self, K, size, radii, adjacent, sigma_slope=1.0):
        self.sigma_slope = float(sigma_slope)
        self.likelihood = ImageLikelihood(K, size, radii, adjacent, sigma0=1.0, sigma_slope=sigma_slope)
        self.sigma0 = float("nan")

    @classmethod
    def build(cls, problem, options, geometry, shared):
        return cls(problem.camera.K, tuple(problem.camera.resolution), geometry.radii, adjacency(geometry.names),
                   options.sigma_slope)

    def start(self, tracker):
        """sigma_0 from the initial state's samples in frames 0 and 1."""
        geo, frames = tracker.geometry, tracker.problem.frames
        L, S = geo.n_limbs, geo.n_points
        vals = []
        for k, (angles, root, rotation, scale) in enumerate(tracker.dynamics.first_poses(tracker.problem.start)):
            now = np.empty((L, S, 1), np.float32), np.empty((L, S, 1), bool)
            geo.surface(frames[min(k, len(frames) - 1)], geo.pose(angles, root, rotation, scale), now, scale=scale)
            vals.append(now)
        self.sigma0 = calibrate_sigma(vals[1][0], vals[1][1], vals[0][0], vals[0][1])
        lik = self.likelihood
        self.likelihood = ImageLikelihood(lik.K, lik.size, lik.radii, lik.adjacent, self.sigma0, self.sigma_slope)

    def __call__(self, m):
        ll, m.occluded = self.likelihood.log_likelihood(m.now[0], m.now[1], None, None, m.axes, m.axes_uvz, m.residual)
        return ll
