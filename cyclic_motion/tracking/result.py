"""A tracking run's result: the posterior mean per frame, and its ``result.npz``.

:class:`TrackingResult` is what :func:`cyclic_motion.track`, the ``track``
command and the Blender operator produce. Its arrays (F frames, L limbs):

* ``angles`` (F, m) in ``channels`` (the model's; the tracked ones for the
  no-model baseline), ``tracked_channels``;
* ``root_position`` (F, 3) in the footage file's axes, ``root_rotation``
  (F, 3) Euler in the footage's rotation order;
* ``joints`` (F, 15, 3) world metres, ``joint_names`` (15,);
* ``phase`` (F,) cycles (NaN for no-model), ``speed`` (F,) cycles per frame;
* ``spread`` (F,) weighted RMS distance (m) of the particles' joints from
  their mean, ``ess`` (F,) effective sample size fraction before resampling;
* ``scale`` (F,) the body's estimated size over the skeleton's (1 without
  ``options.scale``), ``scale_spread`` (F,) its weighted sd;
* ``occluded`` (F, L) weighted fraction of particles counting each limb
  occluded, ``limb_names``, ``limb_axes`` (F, L, 2, 3) of the estimate in
  camera coordinates, ``limb_radii`` (L, 2);
* ``log_evidence`` (F,) the filter's estimate of log p(I_t | I_<t) (0 at frame 0);
* ``refind_frames`` (k,) and ``refind_headings`` (k,) degrees: where the filter was
  re-seeded by the walker search (:mod:`.refind`), and the heading found;
* from the walker search (:mod:`.walker_search`), when it ran: ``init_heading``
  (degrees, counter-clockwise from world +X), ``init_phase`` (cycles),
  ``init_position`` (3,) the root in world metres, ``init_scale``,
  ``init_score`` (the winning short filter's summed log-evidence),
  ``init_seconds`` (wall clock) and ``init_cpu_seconds``, ``init_frames`` (frames the search read), ``init_travel``
  (the footprints' heading of travel and its sd, degrees; NaN when not
  measured) and ``init_candidates`` (k, 4): each short filter's heading,
  phase, grid score and evidence;
* ``seconds_per_frame``, ``particles``, ``seed``, ``sigma0`` (NaN without the
  appearance term), ``baseline``, ``terms`` (the terms used), ``options``
  (JSON of the :class:`~cyclic_motion.tracking.options.TrackerOptions` used),
  ``partial`` (the run stopped before the clip's end).
"""

import os

import numpy as np

from ..core.atomic import atomic_write
from ..core.errors import TrackingError

#: The walker search's keys (:mod:`.walker_search`), in results whose start it found.
INIT_RESULT_KEYS = ("init_heading", "init_phase", "init_position", "init_scale", "init_score", "init_seconds",
                    "init_cpu_seconds", "init_frames", "init_travel", "init_candidates")

#: The keys every result.npz holds.
RESULT_KEYS = ("angles", "channels", "root_position", "root_rotation", "joints", "joint_names", "phase", "spread",
               "seconds_per_frame", "particles", "seed")


class TrackingResult:
    """Per-frame arrays of a tracking run; attribute or item access (``r.joints``, ``r["joints"]``).

    Parameters
    ----------
    arrays : dict of str to ndarray
        The keys of the module docstring.
    """

    def __init__(self, arrays):
        missing = [k for k in RESULT_KEYS if k not in arrays]
        if missing:
            raise TrackingError(f"a tracking result needs the keys {missing}")
        self.arrays = dict(arrays)

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, key):
        return self.arrays[key]

    def __contains__(self, key):
        return key in self.arrays

    def get(self, key, default=None):
        return self.arrays.get(key, default)

    def keys(self):
        return self.arrays.keys()

    @property
    def n_frames(self):
        return len(self.arrays["joints"])

    def __repr__(self):
        return (f"TrackingResult({self.n_frames} frames, {int(self.arrays['particles'])} particles, "
                f"seed {int(self.arrays['seed'])})")

    def save(self, path):
        """Write ``result.npz`` atomically: ``path`` is the file, or a directory to hold ``result.npz``.

        Returns
        -------
        str
            The file written.
        """
        path = os.fspath(path)
        if os.path.isdir(path):
            path = os.path.join(path, "result.npz")
        with atomic_write(path, "wb") as fh:
            np.savez_compressed(fh, **self.arrays)
        return path

    @classmethod
    def load(cls, path):
        """Read ``result.npz`` (or ``DIR/result.npz``), checked for :data:`RESULT_KEYS`."""
        from .problem import load_checked

        path = os.fspath(path)
        path = os.path.join(path, "result.npz") if os.path.isdir(path) else path
        return cls(load_checked(path, RESULT_KEYS, "tracking result"))
