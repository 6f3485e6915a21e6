"""Synthetic footage: a textured body on a mocap-driven armature, a cluttered room, a static camera.

:func:`render_footage` is the whole job (the ``render`` command and the Render
Footage operator): plan (core), build the scene, render PNG frames, add noise,
encode the movie, put it in the Video Sequencer, write ``truth.npz`` and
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

from ..core.errors import CyclicMotionError
from ..core.footage_plan import plan_footage
from ..core.mocap_io import read_sequence
from ..core.retarget import BVH_TO_BLENDER
from ..core.textures import clutter_texture, limb_texture
from ..core.truth import truth_arrays, write_truth
from .camera_io import pinhole_from_blender, pinhole_to_blender
from .mocap_import import import_mocap

ENGINES = {"workbench": "BLENDER_WORKBENCH", "cycles": "CYCLES"}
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

    def validate(self):
        """Raise CyclicMotionError for values no scene can be built with."""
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


# ----------------------------------------------------------------------------- scene building


def _image(name, pixels):
    """A packed Blender image from float RGB (H, W, 3), top row first."""
    h, w = pixels.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=False)
    rgba = np.ones((h, w, 4), dtype=np.float32)
    rgba[..., :3] = pixels[::-1]  # Blender stores the bottom row first
    img.pixels.foreach_set(rgba.ravel())
    img.pack()
    return img


def _material(name, image):
    """A material showing ``image`` (Workbench's TEXTURE colour uses the active image node)."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Linear"
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.8
    nodes.active = tex
    return mat


def _mesh_object(scene, name, verts, faces, uvs, material):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    layer = mesh.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", np.concatenate(uvs).astype(np.float32).ravel())
    mesh.materials.append(material)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj


def _box(size, uv_scale=1.0):
    """Vertices (8 per face set, UV-mapped) and faces of a box of ``size`` (3,) centred at 0, floor at z=0."""
    sx, sy, sz = np.asarray(size) / 2
    corners = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (0, 2 * sz)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float) * uv_scale
    return corners, quads, [uv] * len(quads)


def _quad(width, height, uv_scale):
    verts = np.array([[-width / 2, 0, 0], [width / 2, 0, 0], [width / 2, 0, height], [-width / 2, 0, height]])
    uv = np.array([[0, 0], [width, 0], [width, height], [0, height]], dtype=float) / uv_scale
    return verts, [(0, 1, 2, 3)], [uv]


def _placed(verts, centre, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return verts @ Rz.T + centre


def _dress_body(scene, plan, arm_obj, rng):
    """One textured mesh per limb, parented to its bone so it moves rigidly with it."""
    from mathutils import Matrix

    C = BVH_TO_BLENDER
    heads = plan.sequence.skeleton.rest_positions() @ C.T
    objs = []
    for i, limb in enumerate(plan.body.limbs):
        verts, faces, uvs = plan.body.mesh(i)
        bone = plan.sequence.skeleton.names[limb.joint]
        world = verts @ C.T + heads[limb.joint]
        mat = _material(f"limb_{limb.name}", _image(f"limb_{limb.name}", limb_texture(rng, i)))
        obj = _mesh_object(scene, f"limb_{limb.name}", world, faces, uvs, mat)
        obj.parent = arm_obj
        obj.parent_type = "BONE"
        obj.parent_bone = bone
        b = arm_obj.data.bones[bone]
        # Bone parenting is relative to the bone's tail; undo the rest transform
        # so armature-space vertices follow pose @ inv(rest), as the core places them.
        tail = Matrix.Translation((0.0, b.length, 0.0))
        obj.matrix_parent_inverse = (b.matrix_local @ tail).inverted()
        objs.append(obj)
    return objs


def _view_basis(plan):
    """Camera centre, horizontal forward and right directions, and the walk's depth range."""
    cam = plan.camera
    eye = cam.centre
    fwd = cam.R[2].copy()
    fwd[2] = 0.0
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, (0.0, 0.0, 1.0))
    depth = (plan.surface.reshape(-1, 3) - eye) @ fwd
    return eye, fwd, right, float(depth.min()), float(depth.max())


def _room(scene, plan, rng, n_clutter=14):
    """Floor, back wall and clutter objects behind the walk, all textured."""
    eye, fwd, right, near, far = _view_basis(plan)
    floor_z = plan.floor
    objs = []
    ground = eye + fwd * (far + 2.0)
    ground[2] = floor_z
    tex = _material("floor", _image("floor", clutter_texture(rng, 256, "floor")))
    v, f, uv = _quad(60.0, 60.0, 1.5)
    v = v[:, [0, 2, 1]] - np.array([0, 30.0, 0])  # lie flat, centred
    objs.append(_mesh_object(scene, "floor", v + ground, f, uv, tex))
    wall_d = far + 2.5
    yaw = np.arctan2(fwd[1], fwd[0]) - np.pi / 2
    wall_c = eye + fwd * wall_d
    wall_c[2] = floor_z
    tex = _material("wall", _image("wall", clutter_texture(rng, 256, "wall")))
    v, f, uv = _quad(8.0 * wall_d, 8.0, 2.0)
    objs.append(_mesh_object(scene, "wall", _placed(v, wall_c, yaw), f, uv, tex))
    half = np.tan(0.5 * _hfov(plan)) * wall_d
    for k in range(n_clutter):
        d = rng.uniform(far + 0.4, wall_d - 0.2)
        lateral = rng.uniform(-half, half) * d / wall_d
        size = rng.uniform(0.2, 0.9, size=3) * (1.0, 1.0, rng.uniform(0.6, 2.2))
        centre = eye + fwd * d + right * lateral
        centre[2] = floor_z
        v, f, uv = _box(size)
        tex = _material(f"clutter_{k}", _image(f"clutter_{k}", clutter_texture(rng, 64, "object")))
        objs.append(_mesh_object(scene, f"clutter_{k}", _placed(v, centre, rng.uniform(0, np.pi)), f, uv, tex))
    return objs


def _hfov(plan):
    cam = plan.camera
    return 2 * np.arctan(0.5 * cam.resolution[0] / cam.K[0, 0]) * 1.2


def _occluders(scene, plan, rng, n):
    """Vertical poles between the camera and the walk, where they cross the walker's image."""
    eye, fwd, right, near, far = _view_basis(plan)
    mid = plan.joints[:, 0]
    objs = []
    for k in range(n):
        target = mid[rng.integers(len(mid))]
        # Near the walker: a pole near the camera would hide most of the frame.
        frac = rng.uniform(0.75, 0.9)
        centre = eye + (target - eye) * frac
        centre[2] = plan.floor
        size = (rng.uniform(0.05, 0.12), rng.uniform(0.05, 0.12), rng.uniform(1.0, 2.4))
        v, f, uv = _box(size)
        tex = _material(f"occluder_{k}", _image(f"occluder_{k}", clutter_texture(rng, 64, "object")))
        objs.append(_mesh_object(scene, f"occluder_{k}", _placed(v, centre, 0.0), f, uv, tex))
    return objs


def _render_settings(scene, options, n_frames):
    r = scene.render
    r.engine = ENGINES[options.engine]
    w, h = options.resolution
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    fps = float(options.fps)
    r.fps = max(1, int(round(fps)))
    r.fps_base = r.fps / fps
    scene.frame_start, scene.frame_end = 1, n_frames
    sh = scene.display.shading
    sh.light = "STUDIO"
    sh.color_type = "TEXTURE"
    scene.display.render_aa = "8"
    if options.engine == "cycles":
        scene.cycles.samples = int(options.samples)
        scene.cycles.use_denoising = False
        scene.cycles.device = "CPU"
    _png_output(scene)
    if scene.world is None:
        scene.world = bpy.data.worlds.new("footage")
    scene.world.color = (0.5, 0.5, 0.5)


def _png_output(scene):
    im = scene.render.image_settings
    if hasattr(im, "media_type"):  # Blender 5.x splits media type from file format
        im.media_type = "IMAGE"
    im.file_format = "PNG"
    im.color_mode = "RGB"
    im.color_depth = "8"


def _movie_output(scene):
    im = scene.render.image_settings
    if hasattr(im, "media_type"):
        im.media_type = "VIDEO"
    im.file_format = "FFMPEG"
    ff = scene.render.ffmpeg
    ff.format = "MPEG4"
    ff.codec = "H264"
    ff.constant_rate_factor = "HIGH"
    ff.gopsize = 10
    ff.audio_codec = "NONE"


@dataclass
class FootageScene:
    """What :func:`build_scene` made.

    Parameters
    ----------
    scene : bpy.types.Scene
    armature : bpy.types.Object
    limbs : list of bpy.types.Object
        One per limb of the plan's body, in order.
    background : list of bpy.types.Object
        Floor, wall, clutter, occluders.
    camera : bpy.types.Object
    """

    scene: object
    armature: object
    limbs: list
    background: list
    camera: object


@contextlib.contextmanager
def _active_scene(scene):
    """Make ``scene`` the window's scene for a while (edit-mode operators work on the window's)."""
    window = bpy.context.window or next(iter(bpy.context.window_manager.windows), None)
    if window is None or window.scene == scene:
        yield
        return
    old = window.scene
    window.scene = scene
    try:
        with bpy.context.temp_override(window=window):
            yield
    finally:
        window.scene = old


def build_scene(scene, mocap_path, plan, options):
    """Build the footage scene into ``scene``: armature, body, room, camera, light, render settings.

    Parameters
    ----------
    scene : bpy.types.Scene
        Built into (the CLI: the factory-empty file's scene; the operator: a new scene).
    mocap_path : str
    plan : FootagePlan
    options : FootageOptions

    Returns
    -------
    FootageScene
    """
    rng = np.random.default_rng(options.seed)
    _render_settings(scene, options, plan.n_frames)
    with _active_scene(scene):
        arm, _, _ = import_mocap(bpy.context, mocap_path, fps_mode="RESAMPLE", frame_start=1 - plan.start,
                                 update_scene=False)
    arm.hide_render = True
    limbs = _dress_body(scene, plan, arm, rng)
    background = _room(scene, plan, rng) + _occluders(scene, plan, rng, options.occluders)
    cam_data = bpy.data.cameras.new("footage_camera")
    cam_data.clip_start, cam_data.clip_end = 0.05, 200.0
    cam = bpy.data.objects.new("footage_camera", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    pinhole_to_blender(plan.camera, scene, cam)
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.7, 0.2, 0.6)
    scene.collection.objects.link(sun)
    scene.frame_set(scene.frame_start)
    return FootageScene(scene, arm, limbs, background, cam)


# ----------------------------------------------------------------------------- rendering


def render_frames(scene, directory):
    """Render the scene's frame range as PNG files ``frame_0001.png``... (scene frame numbers).

    Returns
    -------
    list of str
        The files, in frame order.
    """
    _png_output(scene)
    scene.render.filepath = os.path.join(directory, FRAME_PREFIX)
    scene.render.use_file_extension = True
    bpy.ops.render.render(animation=True, scene=scene.name)
    files = [os.path.join(directory, f"{FRAME_PREFIX}{f:04d}.png") for f in range(scene.frame_start, scene.frame_end + 1)]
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
        _movie_output(enc)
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


def render_footage(mocap_path, out_dir, options=None, scene=None, log=print):
    """Render synthetic footage of a mocap file with ground truth.

    Parameters
    ----------
    mocap_path : str
        BVH (or NPZ with skeleton).
    out_dir : str
        Created; holds ``footage.mp4`` or ``frames/``, ``truth.npz`` and ``scene.blend``.
    options : FootageOptions
    scene : bpy.types.Scene, optional
        Build into this scene and save the whole file (the command line, in a
        factory-empty file). When None, a new scene is built, saved on its own,
        and everything made is removed again: the current file is unchanged.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        ``out``, ``frames``, ``seconds_render``, ``seconds_total``, ``azimuth``,
        ``distance``, ``min_height_fraction``.

    Raises
    ------
    CyclicMotionError
        For bad input; nothing is written then.
    """
    t0 = time.perf_counter()
    options = options or FootageOptions()
    options.validate()
    out = check_output_dir(out_dir, options.overwrite)
    seq = read_sequence(mocap_path)
    plan = plan_footage(seq, options.fps, options.frames, options.start, tuple(options.resolution),
                        options.azimuth, options.distance)
    if plan.framing.min_height_fraction < 0.4:
        log(f"note: the walker is only {100 * plan.framing.min_height_fraction:.0f} % of the frame height")
    before = None if scene is not None else _ids()
    with staging_dir(out) as tmp:
        target = scene if scene is not None else bpy.data.scenes.new("Footage")
        try:
            build_scene(target, mocap_path, plan, options)
            camera = pinhole_from_blender(target)
            frames_dir = os.path.join(tmp, FRAMES)
            os.makedirs(frames_dir)
            log(f"rendering {plan.n_frames} frames at {options.resolution[0]}x{options.resolution[1]} ({options.engine})")
            t1 = time.perf_counter()
            files = render_frames(target, frames_dir)
            if options.noise > 0:
                add_noise(files, options.noise, np.random.default_rng([options.seed, 1]))
            movie = None
            if options.format == "mp4":
                movie = os.path.join(tmp, MOVIE)
                encode_movie(files, movie, options.fps, options.resolution)
            t_render = time.perf_counter() - t1
            add_strip(target, files, movie)
            target.render.filepath = "//" + FRAMES + "/" + FRAME_PREFIX
            arrays = truth_arrays(plan.sequence, plan.joints, plan.joint_names, camera, BVH_TO_BLENDER,
                                  target.frame_start, plan.source_times)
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
    return {"out": out, "frames": plan.n_frames, "seconds_render": t_render,
            "seconds_total": time.perf_counter() - t0, "azimuth": plan.framing.azimuth,
            "distance": plan.framing.distance, "min_height_fraction": plan.framing.min_height_fraction}
