"""Synthetic footage: a textured body on a mocap-driven armature, a cluttered room, a static camera.

:func:`footage_job` is the whole job (the ``render`` command and the Render
Footage operator; :func:`render_footage` runs it to the end): plan (core),
build the scene (:mod:`.footage_scene`), render PNG frames, add noise, encode
the movie, put it in the Video Sequencer, write ``truth.npz`` and
``scene.blend``. Everything is written into a temporary directory beside the
output and renamed into place at the end, so a failure leaves nothing behind.
docs/FOOTAGE.md has the decisions.
"""

import contextlib
import os
import shutil
import tempfile
import time
from dataclasses import dataclass

import bpy
import numpy as np

from ..core.bone_maps import load_bone_map
from ..core.errors import CyclicMotionError
from ..core.footage_plan import plan_footage
from ..core.joints import with_bone_map
from ..core.mocap_io import read_sequence
from ..core.outfits import check_body, outfit, skin_tree
from ..core.subject import check_subject, subject_proportions
from ..core.retarget import BVH_TO_BLENDER
from ..core.truth import truth_arrays, write_truth
from .camera_io import pinhole_from_blender
from .footage_scene import ENGINES, build_scene, movie_output, png_output

FORMATS = ("mp4", "png")
MOVIE = "footage.mp4"
FRAMES = "frames"
FRAME_PREFIX = "frame_"


@dataclass
class FootageOptions:
    """Options of :func:`render_footage` (the ``render`` command's flags).

    Parameters
    ----------
    fps : float
    resolution : tuple of int
        (width, height).
    frames : int, optional
        Number of frames (all from ``start`` when None).
    start : int
        First frame in the mocap resampled to ``fps`` (0-based).
    seed : int
        Textures, clutter, occluders and noise.
    azimuth, distance : float, optional
        Camera placement (chosen from the walk when None).
    engine : {"workbench", "cycles"}
    format : {"mp4", "png"}
    occluders : int
        Number of poles between the camera and the walk.
    noise : float
        Standard deviation of Gaussian image noise, in 8-bit grey levels.
    overwrite : bool
        Replace a non-empty output directory.
    samples : int
        Cycles samples per pixel.
    body : {"cylinders", "casual", "dress", "coat"}
        The tracker's own body model, or a clothed skinned body
        (:mod:`~cyclic_motion.core.outfits`).
    scale : float
        Subject scale S in [0.9, 1.1]: the person is S times the file's skeleton.
    proportion_jitter : float
        Segment lengths drawn in [1 - j, 1 + j] (seeded), j in [0, 0.15].
    shadows : bool
        Cast shadows on the floor (Workbench: its shadow pass; Cycles: the sun's).
    light_azimuth : float, optional
        Direction the light comes from, degrees counter-clockwise (seen from
        above) from the direction towards the camera: 0 frontal, 90 from the
        camera's right, 180 from behind the walker. None: the default lighting
        (Workbench's frontal studio light, Cycles' fixed sun).
    light_elevation : float
        Degrees above the horizon, (0, 90].
    bone_map : str
        A bone-map JSON file naming the mocap skeleton's canonical joints
        ('' to detect them from the names); kept with the skeleton in truth.npz.
    """

    fps: float = 30.0
    resolution: tuple = (640, 480)
    frames: int = None
    start: int = 0
    seed: int = 0
    azimuth: float = None
    distance: float = None
    engine: str = "workbench"
    format: str = "mp4"
    occluders: int = 0
    noise: float = 0.0
    overwrite: bool = False
    samples: int = 16
    body: str = "cylinders"
    scale: float = 1.0
    proportion_jitter: float = 0.0
    shadows: bool = False
    light_azimuth: float = None
    light_elevation: float = 50.0
    bone_map: str = ""

    def validate(self):
        """Raise CyclicMotionError for values no scene can be built with."""
        check_body(self.body)
        check_subject(self.scale, self.proportion_jitter)
        if not (np.isfinite(self.light_elevation) and 0.0 < self.light_elevation <= 90.0):
            raise CyclicMotionError(f"light elevation must be in (0, 90] degrees, got {self.light_elevation:g}")
        if self.light_azimuth is not None and not np.isfinite(self.light_azimuth):
            raise CyclicMotionError(f"light azimuth must be finite, got {self.light_azimuth}")
        if self.engine not in ENGINES:
            raise CyclicMotionError(f"engine must be one of {sorted(ENGINES)}, got {self.engine!r}")
        if self.format not in FORMATS:
            raise CyclicMotionError(f"format must be one of {FORMATS}, got {self.format!r}")
        w, h = self.resolution
        if self.format == "mp4" and (w % 2 or h % 2):
            raise CyclicMotionError(f"an mp4 needs an even width and height, got {w}x{h}")
        if self.occluders < 0 or not np.isfinite(self.noise) or self.noise < 0:
            raise CyclicMotionError("occluders and noise must not be negative")


# ----------------------------------------------------------------------------- output directory


def check_output_dir(out_dir, overwrite):
    """Refuse an output directory that cannot be (re)placed; nothing is created.

    Returns
    -------
    str
        The absolute path.
    """
    out = os.path.abspath(os.fspath(out_dir))
    parent = os.path.dirname(out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise CyclicMotionError(f"{out}: exists and is not a directory")
    if os.path.isdir(out) and os.listdir(out) and not overwrite:
        raise CyclicMotionError(f"{out}: exists and is not empty (use --overwrite to replace it)")
    if not os.path.isdir(parent):
        raise CyclicMotionError(f"{out}: parent directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CyclicMotionError(f"{out}: cannot write in {parent} (permission denied)")
    return out


@contextlib.contextmanager
def staging_dir(out):
    """A temporary directory beside ``out``, renamed to ``out`` if the block succeeds."""
    parent = os.path.dirname(out)
    try:
        tmp = tempfile.mkdtemp(prefix=".tmp-footage-", dir=parent)
    except OSError as exc:
        raise CyclicMotionError(f"{out}: cannot write in {parent} ({exc.strerror})") from None
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's 0700 would make the footage private
    try:
        yield tmp
        old = None
        if os.path.isdir(out):
            old = tempfile.mkdtemp(prefix=".old-footage-", dir=parent)
            os.rename(out, os.path.join(old, "d"))
        os.rename(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


# ----------------------------------------------------------------------------- rendering


def frame_files(scene, directory):
    """The PNG files of the scene's frame range: ``frame_0001.png``... (scene frame numbers)."""
    frames = range(scene.frame_start, scene.frame_end + 1)
    return [os.path.join(directory, f"{FRAME_PREFIX}{f:04d}.png") for f in frames]


def render_frames(scene, directory, chunk=10):
    """Render the scene's frame range as PNG files, a few frames at a time.

    Chunks (short animation renders) give progress and a chance to cancel
    between them at little cost; a render call per frame is about 25 % slower.

    Yields
    ------
    int
        Frames rendered so far.

    Returns
    -------
    list of str
        The files (:func:`frame_files`), as the generator's return value.
    """
    png_output(scene)
    scene.render.filepath = os.path.join(directory, FRAME_PREFIX)
    scene.render.use_file_extension = True
    first, last = scene.frame_start, scene.frame_end
    try:
        for a in range(first, last + 1, chunk):
            scene.frame_start, scene.frame_end = a, min(a + chunk - 1, last)
            bpy.ops.render.render(animation=True, scene=scene.name)
            yield scene.frame_end - first + 1
    finally:
        scene.frame_start, scene.frame_end = first, last
    files = frame_files(scene, directory)
    missing = [f for f in files if not os.path.isfile(f)]
    if missing:
        raise CyclicMotionError(f"rendering wrote no {os.path.basename(missing[0])}")
    return files


def add_noise(files, sigma, rng):
    """Add Gaussian noise of ``sigma`` grey levels to PNG files, in place."""
    import cv2

    for path in files:
        img = cv2.imread(path, cv2.IMREAD_COLOR).astype(np.float32)
        img += rng.normal(0.0, sigma, img.shape).astype(np.float32)
        cv2.imwrite(path, np.clip(np.rint(img), 0, 255).astype(np.uint8))


def encode_movie(files, path, fps, resolution):
    """Encode PNG frames as an H.264 mp4 with Blender's own encoder (a Video Sequencer scene)."""
    enc = bpy.data.scenes.new("cyclic_motion_encode")
    try:
        r = enc.render
        r.resolution_x, r.resolution_y = resolution
        r.resolution_percentage = 100
        r.fps = max(1, int(round(fps)))
        r.fps_base = r.fps / fps
        sed = enc.sequence_editor_create()
        strip = sed.strips.new_image("frames", files[0], 1, 1)
        for f in files[1:]:
            strip.elements.append(os.path.basename(f))
        enc.frame_start, enc.frame_end = 1, len(files)
        r.use_sequencer = True
        movie_output(enc)
        r.filepath = path
        r.use_file_extension = False
        bpy.ops.render.render(animation=True, scene=enc.name)
    finally:
        bpy.data.scenes.remove(enc)
    if not os.path.isfile(path):
        raise CyclicMotionError(f"{path}: the movie was not written")


def add_strip(scene, files, movie):
    """Put the footage in the scene's Video Sequencer, channel 1, from the scene's first frame."""
    sed = scene.sequence_editor or scene.sequence_editor_create()
    if movie is not None:
        strip = sed.strips.new_movie("footage", movie, 1, scene.frame_start)
    else:
        strip = sed.strips.new_image("footage", files[0], 1, scene.frame_start)
        for f in files[1:]:
            strip.elements.append(os.path.basename(f))
    # Re-rendering the scene should render the 3D scene, not the strip.
    scene.render.use_sequencer = False
    return strip


# ----------------------------------------------------------------------------- the whole job


def _ids():
    cols = (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.images, bpy.data.armatures,
            bpy.data.actions, bpy.data.cameras, bpy.data.lights, bpy.data.worlds, bpy.data.scenes)
    return {idb for col in cols for idb in col}


def footage_job(mocap_path, out_dir, options=None, scene=None):
    """Render synthetic footage of a mocap file with ground truth, step by step.

    Parameters
    ----------
    mocap_path : str
        BVH (or NPZ with skeleton).
    out_dir : str
        Created; holds ``footage.mp4`` or ``frames/``, ``truth.npz`` and ``scene.blend``.
    options : FootageOptions
    scene : bpy.types.Scene, optional
        Build into this scene and save the whole file (the command line, in a
        new empty file). When None, a new scene is built, saved on its own,
        and everything made is removed again: the current file is unchanged.

    Yields
    ------
    done, total : int
        Progress in steps (scene, chunks of frames, noise, movie, files).
    message : str

    Returns
    -------
    dict
        As the generator's return value: ``out``, ``frames``, ``seconds_render``,
        ``seconds_total``, ``azimuth``, ``distance``, ``min_height_fraction``,
        ``tilt_deg`` (:attr:`~cyclic_motion.core.footage_plan.FootagePlan.tilt_deg`), ``floor``.

    Raises
    ------
    CyclicMotionError
        For bad input, before anything is written. Closing the generator
        (cancelling) removes what it wrote and made.
    """
    t0 = time.perf_counter()
    options = options or FootageOptions()
    options.validate()
    out = check_output_dir(out_dir, options.overwrite)
    seq = read_sequence(mocap_path)
    if options.bone_map:
        seq.skeleton = with_bone_map(seq.skeleton, load_bone_map(options.bone_map), seq.source)
    # Own stream for the build, so that the textures and clutter of a seed do not depend on it.
    proportions = subject_proportions(seq.skeleton, options.proportion_jitter,
                                      np.random.default_rng([options.seed, 2])) if seq.skeleton else None
    plan = plan_footage(seq, options.fps, options.frames, options.start, tuple(options.resolution),
                        options.azimuth, options.distance, scale=options.scale, proportions=proportions)
    if options.body != "cylinders":
        skin_tree(plan.sequence.skeleton, outfit(options.body))  # a skeleton it cannot dress fails here
    F = plan.n_frames
    total = 4 + F
    yield 0, total, plan.levelling
    if plan.framing.min_height_fraction < 0.4:
        yield 0, total, f"note: the walker is only {100 * plan.framing.min_height_fraction:.0f} % of the frame height"
    before = None if scene is not None else _ids()
    with staging_dir(out) as tmp:
        target = scene if scene is not None else bpy.data.scenes.new("Footage")
        try:
            plan = build_scene(target, mocap_path, plan, options).plan
            camera = pinhole_from_blender(target)
            frames_dir = os.path.join(tmp, FRAMES)
            os.makedirs(frames_dir)
            w, h = options.resolution
            yield 1, total, f"rendering {F} frames at {w}x{h} ({options.engine})"
            t1 = time.perf_counter()
            for done in render_frames(target, frames_dir):
                yield 1 + done, total, f"rendered {done} of {F} frames"
            files = frame_files(target, frames_dir)
            if options.noise > 0:
                add_noise(files, options.noise, np.random.default_rng([options.seed, 1]))
            movie = None
            if options.format == "mp4":
                yield 2 + F, total, "encoding the movie"
                movie = os.path.join(tmp, MOVIE)
                encode_movie(files, movie, options.fps, options.resolution)
            t_render = time.perf_counter() - t1
            yield 3 + F, total, "writing truth.npz and scene.blend"
            add_strip(target, files, movie)
            target.render.filepath = "//" + FRAMES + "/" + FRAME_PREFIX
            arrays = truth_arrays(plan.sequence, plan.joints, plan.joint_names, camera, BVH_TO_BLENDER,
                                  target.frame_start, plan.source_times, plan.levelling_transform,
                                  floor=plan.floor, subject=subject_info(plan, options.body))
            write_truth(os.path.join(tmp, "truth.npz"), arrays)
            blend = os.path.join(tmp, "scene.blend")
            if scene is not None:
                bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True, relative_remap=True, compress=True)
            else:
                bpy.data.libraries.write(blend, {target}, path_remap="RELATIVE", fake_user=True, compress=True)
            if movie is not None:
                shutil.rmtree(frames_dir)
        finally:
            if before is not None:
                bpy.data.batch_remove([idb for idb in _ids() - before])
    return {"out": out, "frames": F, "seconds_render": t_render,
            "seconds_total": time.perf_counter() - t0, "azimuth": plan.framing.azimuth,
            "distance": plan.framing.distance, "min_height_fraction": plan.framing.min_height_fraction,
            "tilt_deg": plan.tilt_deg, "floor": plan.floor}


def subject_info(plan, body):
    """What truth.npz says of the person rendered (:func:`~cyclic_motion.core.truth.truth_arrays`)."""
    return {"nominal_skeleton": plan.nominal_skeleton, "scale": plan.scale, "proportions": plan.proportions,
            "root_scale": plan.root_scale, "body": body}


def render_footage(mocap_path, out_dir, options=None, scene=None, log=print):
    """Run :func:`footage_job` to the end, passing its messages (not the per-chunk ones) to ``log``.

    Returns
    -------
    dict
        See :func:`footage_job`.
    """
    job = footage_job(mocap_path, out_dir, options, scene)
    while True:
        try:
            _, _, message = next(job)
        except StopIteration as stop:
            return stop.value
        if not message.startswith("rendered "):
            log(message)
