"""Building the synthetic-footage scene: armature, textured body, room, camera, light, render settings.

The ``cylinders`` body's meshes come from the core's body model (the tracker's
body is the rendered body); the clothed bodies from :mod:`.footage_body`. Every
random choice comes from one seeded generator. docs/FOOTAGE.md has the decisions.
"""

import contextlib
import functools
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.footage_plan import reframe
from ..core.retarget import BVH_TO_BLENDER
from ..core.subject import subject_sequence
from ..core.textures import clutter_texture, limb_texture
from .camera_io import pinhole_to_blender
from .footage_body import deformed_points, dress_outfit
from .mocap_import import import_mocap

ENGINES = {"workbench": "BLENDER_WORKBENCH", "cycles": "CYCLES"}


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
    if bpy.app.version < (5, 0, 0):  # always node-based (and the flag deprecated) from 5.0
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


def _box(size):
    """Corners, faces and face UVs of a box of ``size`` (3,), centred on the z axis, standing on z = 0."""
    sx, sy, sz = np.asarray(size) / 2
    corners = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (0, 2 * sz)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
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
    """Camera centre, horizontal forward and right directions, and the farthest body point's depth."""
    cam = plan.camera
    eye = cam.centre
    fwd = cam.R[2].copy()
    fwd[2] = 0.0
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, (0.0, 0.0, 1.0))
    depth = (plan.surface.reshape(-1, 3) - eye) @ fwd
    return eye, fwd, right, float(depth.max())


def _room(scene, plan, rng, n_clutter=14):
    """Floor, back wall and clutter objects behind the walk, all textured."""
    eye, fwd, right, far = _view_basis(plan)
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
    """The horizontal field of view, widened by 20 % so that clutter also stands at the edges."""
    cam = plan.camera
    return 2 * np.arctan(0.5 * cam.resolution[0] / cam.K[0, 0]) * 1.2


def _occluders(scene, plan, rng, n):
    """Vertical poles between the camera and the walk, where they cross the walker's image."""
    eye = plan.camera.centre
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
    png_output(scene)
    if scene.world is None:
        scene.world = bpy.data.worlds.new("footage")
    scene.world.color = (0.5, 0.5, 0.5)
    # Textures as authored: no filmic tone curve between the texture and the pixels.
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"


def png_output(scene):
    """Set the scene's output to 8-bit RGB PNG."""
    im = scene.render.image_settings
    if hasattr(im, "media_type"):  # Blender 5.x splits media type from file format
        im.media_type = "IMAGE"
    im.file_format = "PNG"
    im.color_mode = "RGB"
    im.color_depth = "8"


def movie_output(scene):
    """Set the scene's output to an H.264 mp4 (FFmpeg; 5.x needs media type VIDEO first)."""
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
        The body: one per limb of the plan's body, in order (cylinders), or
        the clothed body's skinned parts (body, hair, skirt).
    background : list of bpy.types.Object
        Floor, wall, clutter, occluders.
    camera : bpy.types.Object
    plan : FootagePlan
        The plan the scene shows: for a clothed body, framed and floored on
        its vertices (:func:`~cyclic_motion.core.footage_plan.reframe`).
    sun : bpy.types.Object
    """

    scene: object
    armature: object
    limbs: list
    background: list
    camera: object
    plan: object = None
    sun: object = None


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
    # The subject's size and build: the same angles on its skeleton (the plan's).
    subject = functools.partial(subject_sequence, scale=plan.scale, factors=plan.proportions)
    with _active_scene(scene):
        arm, _, _ = import_mocap(bpy.context, mocap_path, fps_mode="RESAMPLE", frame_start=1 - plan.start,
                                 update_scene=False, transform=subject)
        arm.hide_render = True
        if options.body == "cylinders":
            limbs = _dress_body(scene, plan, arm, rng)
        else:
            limbs = dress_outfit(scene, plan.sequence.skeleton, arm, options.body, rng, _textured)
    # The levelled walk of the truth: the file's motion, turned as a whole.
    arm.matrix_world = Matrix(plan.levelling_transform.tolist()) @ arm.matrix_world
    if options.body != "cylinders":
        # Frame and floor the clothed body itself: hair, clothes and shoes reach beyond the cylinders.
        frames = range(scene.frame_start, scene.frame_start + plan.n_frames)
        plan = reframe(plan, deformed_points(scene, limbs, frames), options.azimuth, options.distance)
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
    _lighting(scene, plan, options, sun)
    scene.frame_set(scene.frame_start)
    return FootageScene(scene, arm, limbs, background, cam, plan, sun)


def _textured(name, pixels):
    return _material(name, _image(name, pixels))


def light_direction(plan, azimuth, elevation):
    """Unit vector towards the light: ``azimuth`` degrees counter-clockwise (from above) from the camera's side.

    Parameters
    ----------
    plan : FootagePlan
    azimuth, elevation : float
        Degrees; azimuth 0 is the direction from the walk towards the camera.

    Returns
    -------
    ndarray, shape (3,)
    """
    _, fwd, _, _ = _view_basis(plan)
    a = np.radians(azimuth)
    c, s = np.cos(a), np.sin(a)
    to_cam = -fwd
    horizontal = np.array([c * to_cam[0] - s * to_cam[1], s * to_cam[0] + c * to_cam[1], 0.0])
    e = np.radians(elevation)
    return np.cos(e) * horizontal + np.array([0.0, 0.0, np.sin(e)])


def _lighting(scene, plan, options, sun):
    """The light's direction and cast shadows, when asked for; the default lighting otherwise."""
    if options.light_azimuth is None and not options.shadows:
        return
    d = light_direction(plan, options.light_azimuth or 0.0, options.light_elevation)
    # A sun shines along its -Z axis.
    sun.rotation_euler = Vector(tuple(-d)).to_track_quat("-Z", "Y").to_euler()
    sh = scene.display.shading
    # Workbench: the studio light fixed in the world and turned towards the light's side
    # (its lights turn the other way round as rotate_z grows, measured: docs/FOOTAGE.md).
    sh.use_world_space_lighting = True
    yaw = STUDIO_LIGHT_YAW - np.arctan2(d[1], d[0])
    sh.studiolight_rotate_z = float((yaw + np.pi) % (2 * np.pi) - np.pi)
    # The shadow pass reads this vector with its axes permuted: for shadows cast along -d it
    # must hold (x, z, -y) (measured on a sphere seen from above; a test checks the side).
    scene.display.light_direction = (float(d[0]), float(d[2]), float(-d[1]))
    sh.show_shadows = bool(options.shadows)
    sh.shadow_intensity = 0.6
    scene.display.shadow_focus = 0.1
    # Cycles: the sun casts shadows or not.
    if hasattr(sun.data, "use_shadow"):
        sun.data.use_shadow = bool(options.shadows)
    cyc = getattr(sun.data, "cycles", None)
    if cyc is not None and hasattr(cyc, "cast_shadow"):
        cyc.cast_shadow = bool(options.shadows)


#: Azimuth (from +X, counter-clockwise) the default studio light mainly comes from in world-space
#: lighting at rotate_z 0: -113 deg, measured on a sphere seen from above (docs/FOOTAGE.md).
STUDIO_LIGHT_YAW = np.radians(-113.0)
