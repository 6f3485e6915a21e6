"""One exactly periodic cycle of an eigen-walk, sampled for keyframes."""

import numpy as np

from .errors import ModelError
from .sequence import MotionSequence


def walk_cycle(model, coeffs_sigma, n_frames, root_motion=True):
    """A cycle of the model's walk sampled at ``n_frames + 1`` phases ``k / n_frames``.

    The last sample equals the first (phase 1 = phase 0), so keys at frames
    0..n_frames under a Cycles modifier loop without a jump.

    Parameters
    ----------
    model : CyclicMotionModel
    coeffs_sigma : array_like, shape (k,)
        Coefficients of the first k components in sigma units.
    n_frames : int
        Frames per cycle (the speed).
    root_motion : bool
        Move the root by what keeps the stance foot planted
        (:meth:`~cyclic_motion.core.model.CyclicMotionModel.root_path`): the
        last key is the first plus one cycle's travel. Otherwise in place (the
        root's height still follows the feet).

    Returns
    -------
    MotionSequence
        ``n_frames + 1`` frames, the model's skeleton.
    """
    if int(n_frames) < 2:
        raise ModelError(f"a cycle needs at least 2 frames, got {n_frames}")
    n_frames = int(n_frames)
    c = np.zeros(model.n_components_)
    given = np.asarray(coeffs_sigma, dtype=np.float64).ravel()[: model.n_components_]
    c[: given.size] = given
    phase = np.arange(n_frames + 1) / n_frames
    angles = model.evaluate(phase, c * model.sigma_)
    angles[-1] = angles[0]  # exact periodicity, not round-off
    root, rotation = model.root_path(c * model.sigma_, phase)
    root[-1, 1] = root[0, 1]  # exact periodicity of the height, as of the angles
    if not root_motion:
        root[:, [0, 2]] = 0.0
    fps = float(n_frames / model.period_seconds_)
    return MotionSequence(angles, model.channels_, fps, root_position=root, root_rotation=rotation,
                          rotation_order=model.rotation_order_, skeleton=model.skeleton_, source="eigen-walk")


def repeat_cycle(cycle, n_cycles):
    """A cycle (last frame = first one cycle on) played ``n_cycles`` times, as a Cycles modifier plays it.

    Parameters
    ----------
    cycle : MotionSequence
        ``N + 1`` frames; the root's offset per cycle is its last minus its first position.
    n_cycles : int

    Returns
    -------
    MotionSequence
        ``n_cycles N + 1`` frames.
    """
    n = cycle.n_frames - 1
    if n < 1 or int(n_cycles) < 1:
        raise ModelError(f"a cycle of {cycle.n_frames} frames cannot repeat {n_cycles} times")
    k = int(n_cycles)
    out = cycle.frames(0, n)
    out.angles = np.concatenate([cycle.angles[:n]] * k + [cycle.angles[:1]])
    if cycle.root_position is not None:
        step = cycle.root_position[-1] - cycle.root_position[0]
        out.root_position = np.concatenate([cycle.root_position[:n] + i * step for i in range(k)]
                                           + [cycle.root_position[:1] + k * step])
    if cycle.root_rotation is not None:
        out.root_rotation = np.concatenate([cycle.root_rotation[:n]] * k + [cycle.root_rotation[:1]])
    return out
