"""``track``: the tracker as one function call, for pipeline authors (``cyclic_motion.track``)."""

import dataclasses
import os

from ..core.errors import TrackingError
from .engine import Tracker
from .options import TrackerOptions
from .problem import FootageOptions, load_problem


def track(footage, model, init=None, particles=TrackerOptions.particles, seed=0, frames=None, options=None,
          footage_options=FootageOptions(), progress=None, **settings):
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
        The camera, skeleton and frame-0 pose (:data:`~cyclic_motion.tracking.problem.INIT_KEYS`),
        as an init file or its arrays; by default the footage's ``truth.npz``.
    particles, seed : int
    frames : int, optional
        Track only the first ``frames`` frames.
    options : TrackerOptions, optional
        Every other setting; ``particles``, ``seed`` and ``settings`` override its fields.
    footage_options : FootageOptions
    progress : callable, optional
        Called with each frame's :class:`~cyclic_motion.tracking.engine.Progress`.
    **settings
        Fields of :class:`TrackerOptions` (e.g. ``baseline="prior-only"``, ``ground=False``).

    Returns
    -------
    TrackingResult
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
                           noise=options.noise, seed=seed)
    with Tracker(problem, options) as tracker:
        for step in tracker.run():
            if progress is not None:
                progress(step)
        return tracker.result()
