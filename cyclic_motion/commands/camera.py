"""``camera``: the camera part of an init file, from what a person knows of the shot (no bpy needed).

A user with only a video knows roughly the field of view (or the focal length),
how high the camera stood and how much it looked down (or where the horizon
is in the image). ``camera`` turns that into the init keys the tracker reads:
``K``, ``R``, ``t`` and ``resolution`` in the project's world axes (Z up, the
floor at Z = 0, so ``floor`` is 0) and, from a video, its ``fps``. A user with a calibration from
another tool (Pose2Sim, Sports2D: a TOML with K, a Rodrigues rotation and a
translation) gives that instead, scaled to the video's size. A pose for
the init's ``root_position`` is in the skeleton file's axes (BVH: Y up), not
the world's: ``docs/TRACKING.md``.
"""

import numpy as np

from ..core.atomic import atomic_write
from ..core.camera import camera_from_view
from ..core.camera_calibration import read_calibration_toml
from ..core.errors import TrackingError
from .footage import parse_resolution


def add_parser(subparsers):
    p = subparsers.add_parser("camera", help="write an init file's camera part from field of view, height and tilt")
    p.add_argument("--out", required=True, metavar="CAMERA.npz")
    size = p.add_mutually_exclusive_group(required=True)
    size.add_argument("--video", metavar="VIDEO", help="take the resolution and fps from this video")
    size.add_argument("--resolution", type=parse_resolution, metavar="WxH")
    p.add_argument("--calibration", metavar="FILE.toml",
                   help="a calibration TOML (Pose2Sim/Sports2D: matrix, rotation, translation, size; world Z up, "
                        "floor at Z = 0) instead of --fov, --height and --tilt")
    p.add_argument("--calibration-camera", metavar="NAME", help="the camera's table, when the TOML holds several")
    focal = p.add_mutually_exclusive_group()
    focal.add_argument("--fov", type=float, metavar="DEG", help="horizontal field of view, degrees")
    focal.add_argument("--focal-px", type=float, metavar="F", help="focal length in pixels")
    p.add_argument("--height", type=float, metavar="M", help="camera height above the floor, metres")
    tilt = p.add_mutually_exclusive_group()
    tilt.add_argument("--tilt", type=float, metavar="DEG", help="degrees the camera looks down (negative: up)")
    tilt.add_argument("--horizon-row", type=float, metavar="V", help="image row of the horizon")
    p.add_argument("--roll", type=float, default=0.0, metavar="DEG")
    p.add_argument("--fps", type=float, metavar="F", help="frame rate (with --resolution)")
    p.set_defaults(func=run_camera)


def _video_format(path):
    import cv2

    cap = cv2.VideoCapture(path)
    try:
        if not cap.isOpened():
            raise TrackingError(f"{path}: cannot be opened as a video")
        w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
    finally:
        cap.release()
    if w <= 0 or h <= 0:
        raise TrackingError(f"{path}: no frame size could be read")
    return (w, h), fps


def _camera(args, resolution):
    """The camera from a calibration file or from field of view, height and tilt."""
    view = {"--fov/--focal-px": args.fov is not None or args.focal_px is not None, "--height": args.height is not None,
            "--tilt/--horizon-row": args.tilt is not None or args.horizon_row is not None}
    if args.calibration:
        given = [k for k, v in view.items() if v]
        if given:
            raise TrackingError(f"--calibration gives the whole camera; drop {', '.join(given)}")
        cam = read_calibration_toml(args.calibration, args.calibration_camera, resolution)
        if cam.centre[2] <= 0.0:
            raise TrackingError(f"{args.calibration}: the camera is {cam.centre[2]:.2f} m, not above the floor "
                                "(Z = 0): its world must be Z up with the ground at Z = 0")
        return cam
    missing = [k for k, v in view.items() if not v]
    if missing:
        raise TrackingError(f"camera: give {', '.join(missing)} (or --calibration FILE.toml)")
    try:
        return camera_from_view(resolution, args.height, fov=args.fov, focal_px=args.focal_px, tilt=args.tilt,
                                horizon_row=args.horizon_row, roll=args.roll)
    except ValueError as exc:
        raise TrackingError(str(exc)) from None


def run_camera(args):
    resolution, fps = (_video_format(args.video) if args.video else (args.resolution, args.fps))
    cam = _camera(args, resolution)
    arrays = {**cam.to_arrays(), "floor": np.float64(0.0)}
    if fps is not None and fps > 0:
        arrays["fps"] = np.float64(fps)
    with atomic_write(args.out, "wb") as fh:
        np.savez(fh, **arrays)
    # The horizon where the camera's heading meets it: a horizontal direction at infinity.
    ahead = np.array([cam.R[2, 0], cam.R[2, 1], 0.0])
    u, v, z = cam.K @ cam.R @ (ahead / np.linalg.norm(ahead))
    horizon = v / z
    print(f"wrote {args.out}: {resolution[0]}x{resolution[1]}, focal {cam.K[0, 0]:.1f} px, camera {cam.centre[2]:.2f} m "
          f"above the floor, horizon at row {horizon:.1f}" + (f", {fps:.3g} fps" if fps else ""))
    return 0
