"""The ground term: the walker's feet are on a known floor.

The feet's lowest rim vertex lies at the floor plane plus a clearance
(``TrackerOptions.ground_clearance``), a Gaussian in its world height. The
camera looks down on the floor, so sliding the body along the viewing ray
changes the foot height: with the silhouette's size this is what holds the
body's distance, which the paper's likelihood hardly measures. A runner in the
air (the dynamics' flight phase) has no foot on the floor: for such a pose
only a foot below the floor is penalised.

The clearance is the body's, not the floor's. On a person in shoes (``render
--body casual|dress``) the cylinders' lowest point lies 2-7 mm below the floor
on average: the default is 0. The cylinder body's own feet have no heel; they
touch the floor of their footage (their lowest point over the clip) only
there and hover 10-25 mm above it on average. Centred on the floor, the term
pulls such feet down in every frame, that is along the viewing ray away from
the camera: on cylinder clip B (05_01, a 25 mm hover) 123 mm absolute error
against 74 with ``ground_clearance`` 0.025 (docs/TRACKING.md, *ground*).
"""

import numpy as np

from ...core.errors import TrackingError
from .base import Term


def contact_height(problem, options):
    """World Z at which the body model's lowest point sits on average: the floor plus the clearance.

    No clearance when the floor is the frame-0 pose's own lowest point
    (``problem.floor_is_lowest``); None without a floor.
    """
    if problem.floor is None or not np.isfinite(problem.floor):
        return None
    return float(problem.floor) + (0.0 if problem.floor_is_lowest else float(options.ground_clearance))


class GroundTerm(Term):
    """Log-density of the lowest foot point's height above the floor, N(0, ``sigma``).

    Parameters
    ----------
    floor : float
        World Z of the lowest point's mean height, metres: the floor plus
        ``TrackerOptions.ground_clearance``.
    sigma : float
        Metres: ``TrackerOptions.ground_sigma``, the spread of the lowest
        point about the floor (the true feet's 5-10 mm, sd, in the CMU walks).
    """

    name = option = "ground"
    image = False

    def __init__(self, floor, sigma=0.01):
        self.floor = float(floor)
        self.sigma = float(sigma)

    @classmethod
    def build(cls, problem, options, geometry, shared):
        height = contact_height(problem, options)
        if height is None:
            raise TrackingError(f"{problem.source}: the ground term needs the floor height")
        return cls(height, options.ground_sigma)

    def log_density(self, low, airborne=None):
        """Log-density per particle from the lowest foot point's world height ``low`` (n,).

        In flight, "below the floor" is below :attr:`floor` (the clearance
        included), the height at which the dynamics land a foot.

        ``airborne`` (n,) bool: poses in the flight phase, for which the
        height counts only below the floor.
        """
        above = low - self.floor
        if airborne is not None:
            above = np.where(airborne, np.minimum(above, 0.0), above)
        return -0.5 * (above / self.sigma) ** 2

    def __call__(self, m):
        return self.log_density(m.extremes[0], m.airborne)
