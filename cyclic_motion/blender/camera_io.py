"""Blender camera objects to and from :class:`~cyclic_motion.core.camera.PinholeCamera`.

Blender's camera looks along its local -Z with +Y up; OpenCV's along +Z with
+Y down, hence ``R = diag(1, -1, -1) @ inv(rotation of matrix_world)``. The
intrinsics follow Blender's projection: the sensor's fitted dimension (sensor
fit AUTO: the larger of the aspect-corrected width and height) spans the lens'
field of view, ``shift_x/shift_y`` move the principal point in units of that
dimension, and the pixel aspect ratio scales fy. Only perspective cameras are
supported. The size is the rendered one: a resolution percentage that makes it
fractional is rounded down as Blender's renderer does (``world_to_camera_view``
keeps the unrounded aspect there, and differs by a fraction of a pixel).
"""

import numpy as np

from ..core.camera import PinholeCamera
from ..core.errors import CyclicMotionError

#: Blender camera axes (x right, y up, z backwards) to OpenCV's (x right, y down, z forward).
BLENDER_TO_CV = np.diag([1.0, -1.0, -1.0])


def _render_size(scene):
    r = scene.render
    # Blender's integer arithmetic (BKE_render_resolution), not rounding.
    return r.resolution_x * r.resolution_percentage // 100, r.resolution_y * r.resolution_percentage // 100


def _fit(cam_data, width, height, aspect_x, aspect_y):
    """(sensor size in mm, pixels the sensor spans), as Blender's view-plane computation has them."""
    # The sensor size follows the *setting* (AUTO uses the width), the spanned
    # dimension the fit after AUTO is resolved.
    sensor = cam_data.sensor_height if cam_data.sensor_fit == "VERTICAL" else cam_data.sensor_width
    fit = cam_data.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if aspect_x * width >= aspect_y * height else "VERTICAL"
    return sensor, (float(width) if fit == "HORIZONTAL" else float(height) * aspect_y / aspect_x)


def scene_camera(scene):
    """The scene's active camera object; CyclicMotionError if there is none or it is not perspective."""
    cam = scene.camera
    if cam is None or cam.type != "CAMERA":
        raise CyclicMotionError(f"scene {scene.name!r} has no camera; add one and make it the scene camera")
    if cam.data.type != "PERSP":
        raise CyclicMotionError(f"camera {cam.name!r} is {cam.data.type}, only perspective cameras are supported")
    return cam


def pinhole_from_blender(scene, cam_obj=None):
    """The pinhole model of a Blender camera, for the scene's render resolution.

    Parameters
    ----------
    scene : bpy.types.Scene
    cam_obj : bpy.types.Object, optional
        The scene camera by default.

    Returns
    -------
    PinholeCamera
    """
    cam_obj = scene_camera(scene) if cam_obj is None else cam_obj
    cd = cam_obj.data
    w, h = _render_size(scene)
    ax, ay = scene.render.pixel_aspect_x, scene.render.pixel_aspect_y
    sensor, span = _fit(cd, w, h, ax, ay)
    fx = cd.lens / sensor * span
    fy = fx * ax / ay
    cx = w / 2.0 - cd.shift_x * span - 0.5
    cy = h / 2.0 + cd.shift_y * span * ax / ay - 0.5
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    M = np.array(cam_obj.matrix_world, dtype=np.float64)
    rot = M[:3, :3] / np.linalg.norm(M[:3, :3], axis=0)  # drop object scale
    R = BLENDER_TO_CV @ rot.T
    return PinholeCamera(K, R, -R @ M[:3, 3], (w, h))


def pinhole_to_blender(pinhole, scene, cam_obj):
    """Set a Blender camera and the scene's resolution to reproduce a pinhole camera.

    Square-pixel cameras only (``fx == fy``); the sensor is fitted horizontally
    with Blender's default 36 mm width.

    Parameters
    ----------
    pinhole : PinholeCamera
    scene : bpy.types.Scene
    cam_obj : bpy.types.Object
    """
    from mathutils import Matrix

    K = pinhole.K
    if abs(K[0, 0] - K[1, 1]) > 1e-6 * K[0, 0] or abs(K[0, 1]) > 1e-9:
        raise CyclicMotionError("only square pixels without skew can be set on a Blender camera")
    w, h = pinhole.resolution
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    cd = cam_obj.data
    cd.type = "PERSP"
    cd.sensor_fit = "HORIZONTAL"
    cd.sensor_width = 36.0
    cd.lens = K[0, 0] * cd.sensor_width / w
    cd.shift_x = (w / 2.0 - 0.5 - K[0, 2]) / w
    cd.shift_y = (K[1, 2] - (h / 2.0 - 0.5)) / w
    M = np.eye(4)
    M[:3, :3] = (BLENDER_TO_CV @ pinhole.R).T
    M[:3, 3] = pinhole.centre
    cam_obj.matrix_world = Matrix(M.tolist())
