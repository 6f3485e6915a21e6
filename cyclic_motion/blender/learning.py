"""Learning a model from armature actions in Blender: the steps the Learn operator drives."""

import numpy as np

from ..core.bvh import trim_calibration
from ..core.errors import CyclicMotionError, SequenceError
from ..core.model import CyclicMotionModel
from . import plot_images
from .action_io import action_to_sequence, keys_fps
from .model_store import store_model


def training_sources(context, settings):
    """(armature, action) pairs to learn from.

    Raises
    ------
    CyclicMotionError
        If there is nothing to learn from.
    """
    if settings.use_list:
        arm = context.view_layer.objects.active
        if arm is None or arm.type != "ARMATURE":
            raise CyclicMotionError("the action list is read through the active armature: make an armature active")
        pairs = [(arm, item.action) for item in settings.actions if item.action is not None]
        if not pairs:
            raise CyclicMotionError("the action list is empty: add the training actions")
        return pairs
    arms = [o for o in context.selected_objects if o.type == "ARMATURE"]
    pairs = [(o, o.animation_data.action) for o in arms if o.animation_data and o.animation_data.action]
    if not pairs:
        raise CyclicMotionError("select armatures with actions to learn from (or use the action list)")
    return pairs


def learn_steps(context, settings, target):
    """Learn a model, yielding progress; store it on ``target`` at the end, under ``settings.model_name``.

    A generator: each ``next`` does one step and yields ``(fraction, message)``;
    it stores nothing until the last step, so stopping early (ESC) changes nothing.

    Parameters
    ----------
    context : bpy.types.Context
    settings : CyclicMotionLearnSettings
    target : bpy.types.Object
        The armature that will hold the model.

    Yields
    ------
    fraction : float
    message : str
    """
    if target is None or target.type != "ARMATURE":
        raise CyclicMotionError("make the armature that will hold the model active")
    if not settings.model_name.strip():
        raise CyclicMotionError("give the model a name (Model Name), e.g. walk or run")
    pairs = training_sources(context, settings)
    sequences = []
    # Reading takes a fifth of the bar, fitting (the model's own progress) most of the rest.
    for i, (arm, action) in enumerate(pairs):
        seq, _ = action_to_sequence(arm, keys_fps(action, context.scene), action=action)
        # an action from Blender's own BVH importer keeps the file's calibration T-pose
        seq = trim_calibration(seq)
        seq.source = action.name
        sequences.append(seq)
        yield 0.2 * (i + 1) / len(pairs), f"read {action.name}"
    channels = set(sequences[0].channels)
    for s in sequences[1:]:
        if set(s.channels) != channels:
            diff = sorted(channels ^ set(s.channels))[:4]
            raise SequenceError(f"actions {sequences[0].source!r} and {s.source!r} key different bones ({diff})")
    model = CyclicMotionModel(
        n_components=settings.components or None,
        n_fourier=settings.n_fourier,
        min_period=settings.min_period or None,
        max_period=settings.max_period or None,
    )
    for fraction, message in model.iter_fit(sequences):
        yield 0.2 + 0.75 * fraction, message
    # one set of plot images per (armature, model): a second model must not replace the first's
    tag = f" ({target.name}: {settings.model_name.strip()})"
    images = [plot_images.snr_image(model, name="CM SNR" + tag),
              plot_images.aligned_image(model, sequences, name="CM Aligned Cycles" + tag),
              plot_images.eigencurve_image(model, name="CM Eigen-curves" + tag),
              plot_images.scores_image(model, name="CM Cycle Scores" + tag)]
    store_model(target, model, settings.model_name, plots=[im.name for im in images if im is not None])
    yield 1.0, learn_report(model)


def learn_report(model):
    """str: one line on what was learnt."""
    per = ", ".join(f"{s} {p:.1f}f@{o:.1f}" for s, p, o in zip(model.sources_, model.periods_, model.offsets_))
    ev = float(np.sum(model.explained_variance_ratio_[: model.n_components_]))
    return (f"Learnt {model.n_components_} components ({100 * ev:.1f}% of the variance) from "
            f"{len(model.sources_)} actions; periods and offsets: {per}; "
            f"FPCA {'converged' if model.converged_ else 'did NOT converge'} in {model.n_iter_} iterations")
