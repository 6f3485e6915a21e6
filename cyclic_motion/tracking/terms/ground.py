"""The ground term: the walker's feet are on a known floor.

The feet's lowest rim vertex lies on the floor plane, a Gaussian in its
world height. The camera looks down on the floor, so sliding the body along
the viewing ray changes the foot height: with the silhouette's size this is
what holds the body's distance, which the paper's likelihood hardly measures.
A runner in the air (the dynamics' flight phase) has no foot on the floor:
for such a pose only a foot below the floor is penalised.
"""

import numpy as np

from ...core.errors import TrackingError
from .base import Term


class GroundTerm(Term):
    """Log-density of the lowest foot point's height above the floor, N(0, ``sigma``).

    Parameters
    ----------
    floor : float
        World Z of the floor, metres.
    sigma : float
        Metres (the spread of the feet's lowest point over a walk's frames:
        5-10 mm, sd, in the CMU walks).
    """

    name = option = "ground"
    image = False

    def __init__(self, floor, sigma=0.01):
        self.floor = float(floor)
        self.sigma = float(sigma)

    @classmethod
    def build(cls, problem, options, geometry, shared):
        if problem.floor is None or not np.isfinite(problem.floor):
            raise TrackingError(f"{problem.source}: the ground term needs the floor height")
        return cls(problem.floor, options.ground_sigma)

    def log_density(self, low, airborne=None):
        """Log-density per particle from the lowest foot point's world height ``low`` (n,).

        ``airborne`` (n,) bool: poses in the flight phase, for which the
        height counts only below the floor.
        """
        above = low - self.floor
        if airborne is not None:
            above = np.where(airborne, np.minimum(above, 0.0), above)
        return -0.5 * (above / self.sigma) ** 2

    def __call__(self, m):
        return self.log_density(m.extremes[0], m.airborne)
