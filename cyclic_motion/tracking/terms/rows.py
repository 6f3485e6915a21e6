"""The feet and head rows: the body's image height against the foreground's edges.

* :class:`FeetRowTerm`: the feet's lowest image row (over their rims) lies on
  the foreground's lower edge. With the feet on the known floor that row
  measures the distance along the viewing ray, independently of how well the
  model's legs fit.
* :class:`HeadRowTerm`: the head's highest image row lies on the foreground's
  upper edge. With the feet row it measures the body's image height, hence
  its distance, without the floor: at 14.5 m a floor 1 mm off moves the feet
  on the floor, seen on the same image row, 13 mm along the ray. For upright
  bodies (walking, running), whose highest point is the head.

Both are N(0, sigma pixels) and not tempered: one number per frame, not a
product over correlated points. They take the foreground's edges to be the
walker's. Hair is foreground above the body model's head, as much as 3 % of
the body's image height on the rendered people, and read as head it makes the
body that much too tall (S 3-4 % high): so the head row is flat over an
allowance (``hair``, a fraction of the body's own image height) below the
foreground's top, and Gaussian outside it. Above the foreground's top there is
no allowance: nothing of the person lies above its outline.
"""

import numpy as np

from ...core.errors import TrackingError
from .base import Term, on_edge


class _RowTerm(Term):
    """A body extreme's image row on an edge of the foreground (subclasses pick which)."""

    requires = ("silhouette",)

    def __init__(self, foreground, sigma_px, options=None):
        self.foreground = foreground
        self.sigma_px = float(sigma_px)

    @classmethod
    def build(cls, problem, options, geometry, shared):
        width = problem.camera.resolution[0]
        return cls(shared.foreground(), getattr(options, cls.option + "_px") * width / 640.0, options)

    def begin_frame(self, t):
        self.foreground[t]


class FeetRowTerm(_RowTerm):
    """The feet's lowest image row on the foreground's lower edge (0 for a frame without foreground)."""

    name = option = "feet_row"

    def __call__(self, m):
        return on_edge(m.extremes[1], self.foreground.bottom(m.t), self.sigma_px)


class HeadRowTerm(_RowTerm):
    """The head's highest image row on the foreground's upper edge (0 for a frame without foreground)."""

    name = option = "head_row"

    def __init__(self, foreground, sigma_px, options=None):
        super().__init__(foreground, sigma_px)
        self.hair = 0.0 if options is None else float(options.hair)

    @classmethod
    def build(cls, problem, options, geometry, shared):
        if not geometry.has_head:
            raise TrackingError(f"{problem.source}: the head row needs a head in the body model")
        return super().build(problem, options, geometry, shared)

    def __call__(self, m):
        edge = self.foreground.top(m.t)
        if edge is None:
            return 0.0
        _, feet, head = m.extremes
        # Rows grow downwards: below the edge by at most the allowance is the hair's, and free.
        allowance = self.hair * np.maximum(np.asarray(feet) - head, 0.0)
        below = np.asarray(head) - edge
        return on_edge(below - np.clip(below, 0.0, allowance), 0.0, self.sigma_px)
