"""``track``: the tracker as one function call, for pipeline authors (``cyclic_motion.track``)."""

import dataclasses
import os

from ..core.errors import TrackingError
from .engine import Tracker
from .options import TrackerOptions
from .problem import FootageOptions, load_problem
from .refind import follow
from .walker_search import with_start


def track(footage, model, init=None, particles=TrackerOptions.particles, seed=0, frames=None, options=None,
          footage_options=FootageOptions(), progress=None, auto_init=False, **settings):
    """Track the walker of a clip; its :class:`~cyclic_motion.tracking.result.TrackingResult`.

    Parameters
    ----------
    footage : str, os.PathLike or ndarray
        A footage directory (``footage.mp4`` or ``frames/``, with ``truth.npz``
        unless ``init`` is given), a video file, an image folder, or the
        frames, shape (F, H, W, 3) BGR uint8.
    model : CyclicMotionModel or str or os.PathLike
        The model, or its ``.npz``.
    init : str, os.PathLike or mapping, optional
        The camera, skeleton and floor (:data:`~cyclic_motion.tracking.problem.INIT_KEYS`), and the
        frame-0 pose (:data:`~cyclic_motion.tracking.problem.POSE_KEYS`) or not (the walker search
        finds it, :mod:`~cyclic_motion.tracking.walker_search`), as an init file or its arrays; by
        default the footage's ``truth.npz``.
    particles, seed : int
    frames : int, optional
        Track only the first ``frames`` frames.
    options : TrackerOptions, optional
        Every other setting; ``particles``, ``seed`` and ``settings`` override its fields.
    footage_options : FootageOptions
    progress : callable, optional
        Called with each frame's :class:`~cyclic_motion.tracking.engine.Progress`.
    auto_init : bool
        Find the walker even when the init has a pose (which is then not read).
    **settings
        Fields of :class:`TrackerOptions` (e.g. ``baseline="prior-only"``, ``ground=False``).

    Returns
    -------
    TrackingResult
        With the search's ``init_*`` keys when it ran.
    """
    from ..core.model import CyclicMotionModel

    if isinstance(model, (str, os.PathLike)):
        model = CyclicMotionModel.load(model)
    names = {f.name for f in dataclasses.fields(TrackerOptions)}
    unknown = sorted(set(settings) - names)
    if unknown:
        raise TrackingError(f"unknown tracker settings {unknown}; see TrackerOptions")
    options = dataclasses.replace(options or TrackerOptions(), particles=particles, seed=seed, **settings).check()
    problem = load_problem(footage, model, init=init, n_frames=frames, footage_options=footage_options,
                           noise=options.noise, seed=seed, auto_init=auto_init)
    problem, found = with_start(problem, options)
    with Tracker(problem, options) as tracker:
        for step in follow(tracker):
            if progress is not None:
                progress(step)
        result = tracker.result()
    result.arrays.update(found)
    return result
