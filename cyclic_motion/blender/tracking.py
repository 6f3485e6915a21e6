"""Tracking a Video Sequencer strip with the particle filter, in Blender.

The steps the Track operator drives (modal with ESC in the UI, all at once in
background mode): read the strip's footage, initialise from the walker search
(*Find Walker*, on by default: the armature's pose is not read) or from the
armature's pose at the strip's first frame (projected onto the model by the
tracker), run the filter one frame per step, bake the posterior mean onto a
new action with the per-frame spread as an F-curve, and add the overlay movie
above the strip. The Find Walker operator runs the search alone and poses the
armature at the strip's first frame with what it found, for the user to look
at and correct.
"""

import dataclasses
import os
import tempfile

import bpy
import numpy as np

from ..core.errors import TrackingError
from ..core.retarget import BVH_TO_BLENDER
from ..core.rotations import euler_to_matrix, matrix_to_euler
from ..core.sequence import MotionSequence
from ..tracking.engine import Tracker
from ..tracking.options import TrackerOptions
from ..tracking.problem import POSE_KEYS, load_problem
from ..tracking.refind import follow
from ..tracking.walker_search import search_steps
from .action_io import current_pose
from .actions import channelbag_of, write_curves
from .camera_io import pinhole_from_blender
from .mocap_import import key_sequence, scene_fps
from .model_store import load_model
from .strips import strip_length, strip_start

SPREAD_PROP = "tracking_spread"


def strip_footage(strip):
    """The file or image folder a strip plays, checked.

    Raises
    ------
    TrackingError
        Not a movie or image strip, or its file is missing.
    """
    if strip is None:
        raise TrackingError("choose the movie or image-sequence strip to track")
    if strip.type == "MOVIE":
        path = bpy.path.abspath(strip.filepath)
        if not os.path.isfile(path):
            raise TrackingError(f"strip {strip.name!r}: its movie {path} is missing")
        return path
    if strip.type == "IMAGE":
        folder = bpy.path.abspath(strip.directory)
        if not os.path.isdir(folder):
            raise TrackingError(f"strip {strip.name!r}: its image folder {folder} is missing")
        return folder
    raise TrackingError(f"strip {strip.name!r} is a {strip.type.lower()} strip; choose a movie or image strip")


def init_arrays(context, armature, camera_obj, frame, floor=None):
    """The tracker's init file content from the armature's pose at ``frame`` and the camera.

    The pose is taken in world space (the object's transform included) and
    expressed in the file axes the tracker uses (world = file @ BVH_TO_BLENDER.T).
    With ``floor`` (world Z) the init has no pose but the floor: the walker
    search finds the start.

    Returns
    -------
    dict of str to ndarray
    """
    scene = context.scene
    keep = scene.frame_current
    scene.frame_set(frame)
    try:
        pose = current_pose(armature, scene_fps(scene))
    finally:
        scene.frame_set(keep)
    cam = pinhole_from_blender(scene, camera_obj)
    C = BVH_TO_BLENDER
    M = np.array(armature.matrix_world)
    Rw = C.T @ _rotation_of(M) @ C  # the object's rotation in file axes
    order = pose.rotation_order
    root = (M[:3, :3] @ (C @ pose.root_position[0]) + M[:3, 3]) @ C
    rot = matrix_to_euler(Rw @ euler_to_matrix(pose.root_rotation[0], order), order)
    # A scaled armature object (e.g. a size the tracker found) is a person of that size: its skeleton too.
    size = float(np.cbrt(abs(np.linalg.det(M[:3, :3]))))
    skeleton = pose.skeleton
    if abs(size - 1.0) > 1e-6:
        skeleton = dataclasses.replace(skeleton, offsets=skeleton.offsets * size,
                                       end_offsets=skeleton.end_offsets * size)
    arrays = {"angles": pose.angles[0], "channels": np.array(pose.channels, dtype=str), "root_position": root,
              "root_rotation": rot, "rotation_order": np.array(order), "fps": np.float64(scene_fps(scene)),
              **cam.to_arrays(), **skeleton.to_arrays()}
    if floor is not None:
        arrays = {k: v for k, v in arrays.items() if k not in POSE_KEYS}
        arrays["floor"] = np.float64(floor)
    return arrays


def _rotation_of(M):
    """The rotation of an object's 4 x 4 world matrix (its scale divided out of the columns)."""
    A = np.asarray(M, dtype=np.float64)[:3, :3]
    return A / np.linalg.norm(A, axis=0)


def _world_to_armature(armature, root, rotation, order):
    """Tracker root (file axes, world) back into the armature object's space."""
    C = BVH_TO_BLENDER
    M = np.array(armature.matrix_world)
    Minv = np.linalg.inv(M)
    Rw = C.T @ _rotation_of(M) @ C
    local_root = ((root @ C.T) @ Minv[:3, :3].T + Minv[:3, 3]) @ C
    local_rot = matrix_to_euler(Rw.T @ euler_to_matrix(rotation, order), order)
    return local_root, local_rot


def tracker_options(settings):
    """:class:`TrackerOptions` from the Track settings (their properties are its fields: :func:`.option_props.option_properties`)."""
    from .option_props import options_from_settings

    return options_from_settings(settings, TrackerOptions)


def check_settings(context, settings):
    """Validate the Track panel's settings before any work; return (strip, armature, camera, model, footage)."""
    scene = context.scene
    ed = scene.sequence_editor
    strip = ed.strips_all.get(settings.strip) if ed is not None and settings.strip else None
    footage = strip_footage(strip)
    arm = settings.armature
    if arm is None or arm.type != "ARMATURE":
        raise TrackingError("choose the armature to track (it must hold a learned model)")
    model = load_model(arm)
    cam = settings.camera or scene.camera
    if cam is None or cam.type != "CAMERA":
        raise TrackingError("the scene has no camera: choose the camera the footage was shot with")
    n = settings.frames or strip_length(strip)
    if n < 2 or n > strip_length(strip):
        raise TrackingError(f"frame range: {n} frames asked, strip {strip.name!r} has {strip_length(strip)}")
    tracker_options(settings).check()
    return strip, arm, cam, model, footage, n


def track_steps(context, settings, state):
    """Track, bake and add the overlay; a generator of (fraction, message).

    ``state`` (a dict) receives the ``tracker`` as soon as the run starts, so
    that a cancelled run's frames can be baked by :func:`bake_result` from
    its partial :meth:`~cyclic_motion.tracking.engine.Tracker.result`.
    """
    strip, arm, cam, model, footage, n = check_settings(context, settings)
    options = tracker_options(settings)
    yield 0.0, "reading footage"
    init = init_arrays(context, arm, cam, strip_start(strip), settings.floor if settings.find_walker else None)
    problem = load_problem(footage, model, init=init, n_frames=n, noise=options.noise, seed=options.seed)
    found = {}
    if problem.start is None:
        search = search_steps(problem, options)
        found = yield from _scaled(search, 0.02, 0.1, "finding the walker")
        problem = dataclasses.replace(problem, start=found.start, foreground=found.foreground)
        found = found.report
    tracker = Tracker(problem, options)
    state.update(tracker=tracker, problem=problem, strip=strip, armature=arm)
    for p in follow(tracker):
        fps = 1.0 / p.seconds if p.seconds > 0 else 0.0
        yield 0.1 + 0.8 * (p.frame + 1) / p.n_frames, f"frame {p.frame + 1}/{p.n_frames}, {fps:.1f} frames/s"
    result = tracker.result()
    result.arrays.update(found)
    action = bake_result(context, state, result, partial=False)
    state["action"] = action
    if settings.overlay:
        yield 0.95, "overlay"
        state["overlay"] = add_overlay(context, state, result)
    yield 1.0, (f"Tracked {result.n_frames} frames at {1.0 / max(result['seconds_per_frame'], 1e-9):.1f} "
                f"frames/s with {options.particles} particles: action '{action.name}'")


def _scaled(steps, start, end, what):
    """Yield a sub-job's (fraction, message) mapped into [start, end]; return its return value."""
    while True:
        try:
            fraction, message = next(steps)
        except StopIteration as done:
            return done.value
        yield start + (end - start) * fraction, f"{what}: {message}"


def _key_motion(context, state, angles, channels, root_position, root_rotation, scale, name):
    """Key frames of the tracker's kind (file axes, world) onto a new action of the armature, from the strip's start.

    ``scale`` (the person's size over the skeleton's) scales the armature
    object, so that the keyed walk overlays the footage (its bones are the
    skeleton's; the object carries the size).

    Returns
    -------
    bpy.types.Action
    """
    arm, problem, strip = state["armature"], state["problem"], state["strip"]
    order = problem.rotation_order
    if np.isfinite(scale) and abs(scale - 1.0) > 1e-6:
        arm.scale = tuple(float(scale) * v for v in arm.scale)
        context.view_layer.update()
    root, rot = _world_to_armature(arm, root_position, root_rotation, order)
    seq = MotionSequence(angles, tuple(str(c) for c in channels), scene_fps(context.scene),
                         root_position=root, root_rotation=rot, rotation_order=order, skeleton=problem.skeleton,
                         source=strip.name)
    _, action, _, _ = key_sequence(context, seq, arm, name, frame_start=strip_start(strip), align_rest=False,
                                   scale_root=False)
    return action


def find_steps(context, settings, state):
    """Find the walker and pose the armature at the strip's first frame; a generator of (fraction, message).

    The pose is keyed on a new action (the user's stays in the file); the
    search's report is ``state["found"]``.
    """
    strip, arm, cam, model, footage, n = check_settings(context, settings)
    options = tracker_options(settings)
    yield 0.0, "reading footage"
    init = init_arrays(context, arm, cam, strip_start(strip), settings.floor)
    problem = load_problem(footage, model, init=init, n_frames=n, noise=options.noise, seed=options.seed)
    state.update(problem=problem, strip=strip, armature=arm)
    found = yield from _scaled(search_steps(problem, options), 0.05, 0.95, "finding the walker")
    start = found.start
    angles = model.evaluate(np.array([start.phase]), start.coeffs)
    state["found"] = found.report
    action = _key_motion(context, state, angles, model.channels_, start.root[None],
                         matrix_to_euler(start.rotation[None], problem.rotation_order), start.scale,
                         f"Found walker {strip.name}")
    r = found.report
    yield 1.0, (f"Found the walker: heading {float(r['init_heading']):.0f} deg, size {float(r['init_scale']):.2f}, "
                f"in {float(r['init_seconds']):.1f} s: action '{action.name}'")


def bake_result(context, state, result, partial):
    """Key the posterior mean onto a new action of the armature, with the spread as a curve.

    Returns
    -------
    bpy.types.Action
    """
    arm, strip = state["armature"], state["strip"]
    scale = np.asarray(result.get("scale", [1.0]), dtype=np.float64)
    size = float(np.median(scale)) if scale.size and np.all(np.isfinite(scale)) else 1.0
    name = f"Tracked {strip.name}" + (" (partial)" if partial else "")
    action = _key_motion(context, state, result["angles"], result["channels"], result["root_position"],
                         result["root_rotation"], size, name)
    arm[SPREAD_PROP] = 0.0
    arm.id_properties_ui(SPREAD_PROP).update(description="Tracking uncertainty: RMS spread of the particles' "
                                             "joints about their mean, metres (lower = more confident)")
    frames = strip_start(strip) + np.arange(len(result["spread"]), dtype=np.float64)
    write_curves(channelbag_of(arm), f'["{SPREAD_PROP}"]', frames, np.asarray(result["spread"])[:, None],
                 group="Confidence")
    action["cyclic_motion_tracking"] = {"particles": int(result["particles"]), "seed": int(result["seed"]),
                                        "scale": float(np.median(scale)) if scale.size else 1.0,
                                        "seconds_per_frame": float(result["seconds_per_frame"]),
                                        "frames": int(len(result["spread"])), "partial": bool(partial)}
    return action


def add_overlay(context, state, result):
    """Write the overlay movie beside the .blend (or in Blender's temp dir) and add it above the strip."""
    from ..tracking.overlay import write_overlay

    problem, strip = state["problem"], state["strip"]
    base = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else bpy.app.tempdir or tempfile.gettempdir()
    path = os.path.join(base, f"{bpy.path.clean_name(strip.name)}_overlay.mp4")
    write_overlay(path, problem.frames, result, problem.camera.K, problem.fps)
    ed = context.scene.sequence_editor
    return ed.strips.new_movie(name=f"{strip.name} overlay", filepath=path, channel=strip.channel + 1,
                               frame_start=strip_start(strip))
