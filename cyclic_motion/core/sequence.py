"""The motion sequence: the one in-memory form of mocap data in the core.

Conventions (docs/DATA.md has the full text):

* ``angles`` (T, m) float64, radians, unwrapped in time; NaN marks a missing value.
* ``channels``: m names ``"<bone>:<axis>rotation"`` (``"LeftUpLeg:Xrotation"``).
  Within one bone the channels stand in the order of composition, BVH style:
  channels ``Z, Y, X`` mean ``R = Rz(z) @ Ry(y) @ Rx(x)`` acting on column vectors
  in the parent's frame.
* ``root_position`` (T, 3) metres and ``root_rotation`` (T, 3) radians, in the
  file's axes (BVH: Y up). ``root_rotation[:, k]`` is the angle about axis
  ``rotation_order[k]``, composed in that order like a bone's channels.
* ``fps``: frames per second.
* ``skeleton``: the :class:`~cyclic_motion.core.skeleton.Skeleton`, when known.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from .errors import SequenceError

AXES = "XYZ"


def channel_name(bone, axis):
    """Return the channel name of a bone's rotation about ``axis`` ("X", "Y" or "Z")."""
    return f"{bone}:{axis}rotation"


def split_channel(name):
    """Split ``"<bone>:<axis>rotation"`` into ``(bone, axis)``.

    Raises
    ------
    SequenceError
        If the name is not of that form.
    """
    bone, sep, rest = name.rpartition(":")
    if not sep or not bone or len(rest) != 9 or rest[0] not in AXES or rest[1:] != "rotation":
        raise SequenceError(f"channel {name!r} is not of the form '<bone>:<X|Y|Z>rotation'")
    return bone, rest[0]


@dataclass
class MotionSequence:
    """A multivariate joint-angle time series.

    Parameters
    ----------
    angles : ndarray, shape (T, m)
        Joint angles in radians, NaN where missing.
    channels : tuple of str, length m
        Channel names, ``"<bone>:<axis>rotation"``.
    fps : float
        Frames per second.
    root_position : ndarray, shape (T, 3), optional
        Root translation in metres (file axes).
    root_rotation : ndarray, shape (T, 3), optional
        Root Euler angles in radians, in ``rotation_order``.
    rotation_order : str
        Axis order of ``root_rotation`` (e.g. ``"ZYX"``).
    skeleton : Skeleton, optional
        Rest skeleton the angles drive.
    source : str
        Where the data came from (file name), for reports.
    notes : list of str
        Things the reader did that a user should know (frames trimmed, ...).
    """

    angles: np.ndarray
    channels: tuple
    fps: float
    root_position: np.ndarray = None
    root_rotation: np.ndarray = None
    rotation_order: str = "ZYX"
    skeleton: object = None
    source: str = ""
    notes: list = field(default_factory=list)

    def __post_init__(self):
        self.angles = np.asarray(self.angles, dtype=np.float64)
        self.channels = tuple(str(c) for c in self.channels)
        if self.angles.ndim != 2:
            raise SequenceError(f"{self.source or 'sequence'}: angles must be (T, m), got shape {self.angles.shape}")
        if self.angles.shape[1] != len(self.channels):
            raise SequenceError(
                f"{self.source or 'sequence'}: {self.angles.shape[1]} angle columns but {len(self.channels)} channel names"
            )
        if len(set(self.channels)) != len(self.channels):
            dup = sorted({c for c in self.channels if self.channels.count(c) > 1})
            raise SequenceError(f"{self.source or 'sequence'}: duplicate channels {dup}")
        for c in self.channels:
            split_channel(c)
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise SequenceError(f"{self.source or 'sequence'}: fps must be positive, got {self.fps}")
        self.fps = float(self.fps)
        T = self.angles.shape[0]
        for key in ("root_position", "root_rotation"):
            value = getattr(self, key)
            if value is not None:
                value = np.asarray(value, dtype=np.float64)
                if value.shape != (T, 3):
                    raise SequenceError(f"{self.source or 'sequence'}: {key} must be ({T}, 3), got {value.shape}")
                setattr(self, key, value)
        if len(self.rotation_order) != 3 or set(self.rotation_order) != set(AXES):
            raise SequenceError(f"{self.source or 'sequence'}: rotation_order {self.rotation_order!r} is not a permutation of XYZ")
        finite = np.isfinite(self.angles) | np.isnan(self.angles)
        if not finite.all():
            t, j = np.argwhere(~finite)[0]
            raise SequenceError(f"{self.source or 'sequence'}: infinite value at frame {t}, channel {self.channels[j]}")

    @property
    def n_frames(self):
        """int: number of frames T."""
        return self.angles.shape[0]

    @property
    def n_channels(self):
        """int: number of angle channels m."""
        return self.angles.shape[1]

    @property
    def bones(self):
        """list of str: the bones that have channels, in first-appearance order."""
        seen = {}
        for c in self.channels:
            seen.setdefault(split_channel(c)[0], None)
        return list(seen)

    def missing_fraction(self):
        """float: fraction of NaN entries in ``angles``."""
        return float(np.isnan(self.angles).mean()) if self.angles.size else 0.0

    def bone_channels(self, bone):
        """Return the channel indices and axes of ``bone`` in composition order.

        Returns
        -------
        indices : list of int
        axes : str
            e.g. ``"ZYX"``.
        """
        idx, axes = [], ""
        for i, c in enumerate(self.channels):
            b, a = split_channel(c)
            if b == bone:
                idx.append(i)
                axes += a
        return idx, axes

    def select(self, channels):
        """Return a copy restricted to ``channels`` (in that order).

        Raises
        ------
        SequenceError
            If a channel is absent.
        """
        index = {c: i for i, c in enumerate(self.channels)}
        missing = [c for c in channels if c not in index]
        if missing:
            raise SequenceError(f"{self.source or 'sequence'}: channels not present: {missing[:5]}")
        cols = [index[c] for c in channels]
        return replace(self, angles=self.angles[:, cols].copy(), channels=tuple(channels), notes=list(self.notes))

    def frames(self, start, stop):
        """Return a copy holding frames ``start:stop``."""
        sl = slice(start, stop)
        return replace(
            self,
            angles=self.angles[sl].copy(),
            root_position=None if self.root_position is None else self.root_position[sl].copy(),
            root_rotation=None if self.root_rotation is None else self.root_rotation[sl].copy(),
            notes=list(self.notes),
        )

    def copy(self):
        """Return a deep copy of the arrays (the skeleton is shared: it is immutable)."""
        return self.frames(0, self.n_frames)
