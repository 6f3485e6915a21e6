"""Eigen-walk commands on .blend files (need bpy): the operators of the panel, headless.

    blend-learn SCENE.blend --holder ARM [--armatures A,B,...] [--name NAME] --out OUT.blend [--model-out M.npz]
    blend-bake SCENE.blend --armature ARM [--model NAME] --out OUT.blend [--coeffs 1,-0.5] [--cycle-frames N]
               [--cycles N] [--in-place] [--foot-lock auto|on|off]
    blend-retarget SCENE.blend --source SRC --target TGT --out OUT.blend [--foot-lock auto|on|off]
    blend-fill SCENE.blend --armature ARM --out OUT.blend [--model-from OBJ | --model M.npz]
"""

import os

from ..core.errors import CyclicMotionError


def _out(args):
    if os.path.exists(args.out) and not args.overwrite:
        raise CyclicMotionError(f"{args.out}: exists (use --overwrite to replace it)")


def _parse_coeffs(text):
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise CyclicMotionError(f"--coeffs must be numbers separated by commas, got {text!r}") from None


def run_learn(args):
    import bpy

    from ..blender.headless import armature, open_blend, run_operator, save_blend
    from ..blender.model_store import load_model

    _out(args)
    open_blend(args.blend)
    names = args.armatures.split(",") if args.armatures else [o.name for o in bpy.data.objects
                                                              if o.type == "ARMATURE" and o.animation_data
                                                              and o.animation_data.action]
    for o in bpy.data.objects:
        o.select_set(False)
    for n in names:
        armature(n)
    holder = armature(args.holder)
    bpy.context.scene.cyclic_motion_learn.model_name = args.name
    run_operator(bpy.ops.cyclic_motion.learn_model)
    if args.model_out:
        load_model(holder).save(args.model_out)
    save_blend(args.out)
    print(f"learnt from {len(names)} actions; model {args.name!r} on {holder.name!r} in {args.out}")
    return 0


def run_bake(args):
    import bpy

    from ..blender.headless import armature, open_blend, run_operator, save_blend

    _out(args)
    open_blend(args.blend)
    obj = armature(args.armature)
    if args.model:
        from ..blender.model_store import set_active_model

        set_active_model(obj, args.model)
    w = obj.cyclic_motion_walk
    coeffs = _parse_coeffs(args.coeffs) if args.coeffs else []
    if len(coeffs) > len(w.coeffs):
        raise CyclicMotionError(f"at most {len(w.coeffs)} coefficients")
    for k, c in enumerate(coeffs):
        if not -3.0 <= c <= 3.0:
            raise CyclicMotionError(f"coefficient {k + 1} = {c}: the sliders span -3..3 sigma")
        w.coeffs[k] = c
    w.cycle_frames = args.cycle_frames
    w.n_cycles = args.cycles
    w.root_motion = not args.in_place
    w.foot_lock = args.foot_lock.upper()
    run_operator(bpy.ops.cyclic_motion.bake_eigenwalk)
    save_blend(args.out)
    print(f"baked '{obj.animation_data.action.name}' in {args.out}")
    return 0


def run_retarget(args):
    import bpy

    from ..blender.headless import armature, open_blend, run_operator, save_blend

    _out(args)
    open_blend(args.blend)
    for o in bpy.data.objects:
        o.select_set(False)
    armature(args.source)
    target = armature(args.target)
    run_operator(bpy.ops.cyclic_motion.retarget, foot_lock=args.foot_lock.upper())
    save_blend(args.out)
    print(f"retargeted onto {target.name!r}: '{target.animation_data.action.name}' in {args.out}")
    return 0


def run_fill(args):
    import bpy

    from ..blender.headless import armature, open_blend, run_operator, save_blend
    from ..blender.model_store import store_model
    from ..core.model import CyclicMotionModel

    _out(args)
    open_blend(args.blend)
    obj = armature(args.armature)
    holder = args.model_from or ""
    if args.model:
        model = CyclicMotionModel.load(args.model)
        tmp = bpy.data.objects.new("cyclic_motion model", None)
        store_model(tmp, model)
        holder = tmp.name
    run_operator(bpy.ops.cyclic_motion.fill_gaps, model_object=holder)
    if args.model:
        bpy.data.objects.remove(bpy.data.objects[holder])
    save_blend(args.out)
    print(f"filled: '{obj.animation_data.action.name}' in {args.out}")
    return 0


def add_parser(sub):
    def common(p):
        p.add_argument("blend", metavar="SCENE.blend")
        p.add_argument("--out", required=True, metavar="OUT.blend")
        p.add_argument("--overwrite", action="store_true")

    def foot_lock(p):
        p.add_argument("--foot-lock", choices=("auto", "on", "off"), default="auto",
                       help="pin the stance foot with a hip-knee-ankle IK (auto: when the rig's legs differ "
                            "from the motion's skeleton)")

    p = sub.add_parser("blend-learn", help="learn a model from the actions of armatures in a .blend (needs bpy)")
    common(p)
    p.add_argument("--holder", required=True, help="armature that stores the model")
    p.add_argument("--armatures", help="comma-separated armatures to learn from (default: all with an action)")
    p.add_argument("--name", default="walk",
                   help="name of the model on the holder (default walk; a model of that name is replaced)")
    p.add_argument("--model-out", metavar="MODEL.npz")
    p.set_defaults(func=run_learn)

    p = sub.add_parser("blend-bake", help="bake an eigen-walk onto the armature holding the model (needs bpy)")
    common(p)
    p.add_argument("--armature", required=True)
    p.add_argument("--model", metavar="NAME", help="which model on the armature (default: the chosen one)")
    p.add_argument("--coeffs", help="component coefficients in sigma units, e.g. 1.5,-0.5")
    p.add_argument("--cycle-frames", type=int, default=0, help="frames per cycle (0: the model's at scene fps)")
    p.add_argument("--cycles", type=int, default=2)
    p.add_argument("--in-place", action="store_true")
    foot_lock(p)
    p.set_defaults(func=run_bake)

    p = sub.add_parser("blend-retarget", help="retarget one armature's action onto another (needs bpy)")
    common(p)
    p.add_argument("--source", required=True)
    p.add_argument("--target", required=True)
    foot_lock(p)
    p.set_defaults(func=run_retarget)

    p = sub.add_parser("blend-fill", help="fill the missing keys of an armature's action from a model (needs bpy)")
    common(p)
    p.add_argument("--armature", required=True)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--model-from", help="object in the file that holds the model")
    g.add_argument("--model", metavar="MODEL.npz")
    p.set_defaults(func=run_fill)
