"""The ``render`` command: synthetic footage of a mocap walk with ground truth (needs bpy)."""

from ..core.errors import CyclicMotionError


def parse_resolution(text):
    import argparse

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"resolution must be WIDTHxHEIGHT, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"resolution must be positive, got {text!r}")
    return w, h


def add_parser(subparsers):
    """Add ``render`` to the top-level parser."""
    p = subparsers.add_parser("render", help="render synthetic footage of a mocap file, with ground truth")
    p.add_argument("mocap", metavar="MOCAP", help="BVH file (or NPZ with a skeleton) driving the walker")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: footage.mp4 or frames/, truth.npz, scene.blend")
    p.add_argument("--fps", type=float, default=30.0, help="footage frame rate (default 30)")
    p.add_argument("--resolution", type=parse_resolution, default=(640, 480), metavar="WxH", help="default 640x480")
    p.add_argument("--frames", type=int, metavar="N", help="number of frames (default: all from --start)")
    p.add_argument("--start", type=int, default=0, metavar="F",
                   help="first frame, counted at the footage fps from the mocap's first frame (default 0)")
    p.add_argument("--seed", type=int, default=0, metavar="K", help="textures, clutter, occluders, noise")
    p.add_argument("--azimuth", type=float, metavar="DEG",
                   help="camera direction from the walking direction, counter-clockwise from above "
                        "(90: side view; default: chosen from the walk)")
    p.add_argument("--distance", type=float, metavar="M",
                   help="horizontal camera distance from the walk's centre (default: from the walk)")
    p.add_argument("--engine", choices=("workbench", "cycles"), default="workbench")
    p.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel (default 16)")
    p.add_argument("--format", choices=("mp4", "png"), default="mp4", help="movie or PNG frames (default mp4)")
    p.add_argument("--occluders", type=int, default=0, metavar="N", help="poles between camera and walker")
    p.add_argument("--noise", type=float, default=0.0, metavar="SIGMA", help="Gaussian noise, 8-bit grey levels")
    p.add_argument("--body", default="cylinders", metavar="NAME",
                   help="the walker's body: cylinders (the tracker's own body model), casual (loose shirt, wide "
                        "trousers, shoes, hair), dress (short sleeves, skirt, long hair) or coat (padded coat to above the "
                        "knee, trousers, boots, knitted hat); default cylinders")
    p.add_argument("--scale", type=float, default=1.0, metavar="S",
                   help="the person is S times the file's skeleton, 0.9-1.1 (default 1); truth.npz keeps the "
                        "file's skeleton")
    p.add_argument("--proportion-jitter", type=float, default=0.0, metavar="J",
                   help="segment lengths drawn in [1-J, 1+J] from the seed, J in 0-0.15 (default 0)")
    p.add_argument("--shadows", action="store_true", help="cast shadows on the floor")
    p.add_argument("--light-azimuth", type=float, metavar="DEG",
                   help="light direction, counter-clockwise from above from the camera's side (0: frontal, "
                        "90: from the camera's right); default: the frontal studio light")
    p.add_argument("--light-elevation", type=float, default=50.0, metavar="DEG",
                   help="light elevation above the horizon (default 50)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty output directory")
    p.add_argument("--bone-map", metavar="JSON", default="",
                   help="the skeleton's canonical joints, {\"bones\": {\"LeftUpLeg\": \"<joint>\", ...}} "
                        "(default: detected from the names); kept in truth.npz for track")
    p.set_defaults(func=run_render)


def options_from_args(args):
    """FootageOptions from parsed arguments."""
    from ..blender.footage import FootageOptions

    return FootageOptions(fps=args.fps, resolution=tuple(args.resolution), frames=args.frames, start=args.start,
                          seed=args.seed, azimuth=args.azimuth, distance=args.distance, engine=args.engine,
                          format=args.format, occluders=args.occluders, noise=args.noise,
                          overwrite=args.overwrite, samples=args.samples, body=args.body, scale=args.scale,
                          proportion_jitter=args.proportion_jitter, shadows=args.shadows,
                          light_azimuth=args.light_azimuth, light_elevation=args.light_elevation,
                          bone_map=args.bone_map)


def run_render(args):
    """Build, render and save the footage in a new, empty Blender file."""
    try:
        import bpy
    except ImportError:
        raise CyclicMotionError("render needs Blender: run it with 'blender -b -c cyclic_motion render' "
                                "or a Python with the bpy module") from None
    from ..blender.footage import check_output_dir, render_footage

    options = options_from_args(args)
    options.validate()
    check_output_dir(args.out, options.overwrite)  # before resetting Blender's file
    # The factory startup file, emptied; unlike read_factory_settings it keeps the
    # preferences, so under `blender -c` the add-on stays enabled.
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    info = render_footage(args.mocap, args.out, options, scene=bpy.context.scene)
    print(f"wrote {info['out']}: {info['frames']} frames, rendered in {info['seconds_render']:.1f} s "
          f"(total {info['seconds_total']:.1f} s); camera azimuth {info['azimuth']:g} deg, "
          f"distance {info['distance']:.2f} m, walker >= {100 * info['min_height_fraction']:.0f} % of the height, "
          f"floor levelled by {info['tilt_deg']:.2f} deg, at z = {info['floor']:.3f} m; body {options.body} "
          f"at scale {options.scale:g}")
    return 0
