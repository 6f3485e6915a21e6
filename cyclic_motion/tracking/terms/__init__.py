"""The tracker's observation terms, one module each, and the one registration of them.

* :class:`~.appearance.AppearanceTerm`: eqs. (4)-(5), the paper's likelihood;
* :class:`~.silhouette.SilhouetteTerm`: two-sided silhouette against the foreground;
* :class:`~.ground.GroundTerm`: the feet's lowest point on the known floor;
* :class:`~.rows.FeetRowTerm`, :class:`~.rows.HeadRowTerm`: the body's lowest
  and highest image rows on the foreground's edges.

A term is on when its switch in :class:`~cyclic_motion.tracking.options.TrackerOptions`
is (the appearance term has none: it is on whenever the image is used), the
terms it requires are on, and the baseline allows it: the prior-only baseline
is the set of terms that do not read the image. Adding a term is a module
here and a line in :data:`TERMS`.
"""

import functools

from ..foreground import ForegroundModel
from .appearance import AppearanceTerm
from .base import Measurements, Term  # noqa: F401  (the interface)
from .ground import GroundTerm
from .rows import FeetRowTerm, HeadRowTerm
from .silhouette import SilhouetteTerm

#: Every term, in the order their log-densities are summed.
TERMS = (AppearanceTerm, SilhouetteTerm, GroundTerm, FeetRowTerm, HeadRowTerm)


def term_names(options):
    """Names of the terms that ``options`` turns on, in :data:`TERMS` order."""
    on = []
    for cls in TERMS:
        if cls.option and not getattr(options, cls.option):
            continue
        if cls.image and options.baseline == "prior-only":
            continue
        if any(r not in on for r in cls.requires):
            continue
        on.append(cls.name)
    return tuple(on)


class _Shared:
    """What several terms build on, made once (the clip's foreground)."""

    def __init__(self, problem, options):
        self.problem, self.options = problem, options

    @functools.lru_cache(maxsize=None)
    def foreground(self):
        if self.problem.foreground is not None:     # made by the walker search with the same options
            return self.problem.foreground
        return ForegroundModel(self.problem.frames, shadows=self.options.shadows, fps=self.problem.fps)


def build_terms(problem, options, geometry):
    """The terms ``options`` turns on, built for ``problem``: a tuple of :class:`Term`."""
    shared = _Shared(problem, options)
    names = term_names(options)
    return tuple(cls.build(problem, options, geometry, shared) for cls in TERMS if cls.name in names)
