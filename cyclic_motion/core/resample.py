"""Change the frame rate of a motion sequence."""

from dataclasses import replace

import numpy as np

from .errors import SequenceError


def _lerp(x, idx, frac):
    a = x[idx]
    b = x[np.minimum(idx + 1, len(x) - 1)]
    # Where the new sample falls on an old frame, take it as is: a missing
    # neighbour must not make it missing.
    exact = frac == 0.0
    out = a * (1.0 - frac[:, None]) + b * frac[:, None]
    out[exact] = a[exact]
    return out


def resample(sequence, fps):
    """Resample a sequence to ``fps`` by linear interpolation of the unwrapped angles.

    A new frame between two old ones is missing (NaN) if either is; a new frame
    falling on an old frame copies it. The duration is kept: the last new frame
    is at or before the last old one.

    Parameters
    ----------
    sequence : MotionSequence
    fps : float
        Target frame rate.

    Returns
    -------
    MotionSequence
        ``n_frames = floor((T - 1) * fps / sequence.fps) + 1``.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise SequenceError(f"target fps must be positive, got {fps}")
    if abs(fps - sequence.fps) < 1e-9:
        return sequence.copy()
    T = sequence.n_frames
    n = int(np.floor((T - 1) * fps / sequence.fps + 1e-9)) + 1
    t = np.arange(n) * (sequence.fps / fps)
    idx = np.minimum(np.floor(t + 1e-9).astype(int), T - 1)
    frac = np.clip(t - idx, 0.0, 1.0)
    frac[np.abs(frac) < 1e-9] = 0.0

    def lerp_opt(x):
        return None if x is None else _lerp(x, idx, frac)

    return replace(
        sequence,
        angles=_lerp(sequence.angles, idx, frac),
        root_position=lerp_opt(sequence.root_position),
        root_rotation=lerp_opt(sequence.root_rotation),
        fps=float(fps),
        notes=list(sequence.notes) + [f"resampled from {sequence.fps:g} to {fps:g} fps"],
    )
