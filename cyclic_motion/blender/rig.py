"""Armatures as the core sees them: rest matrices out, skeletons in."""

import bpy
import numpy as np

from ..core.errors import RetargetError
from ..core.retarget import BVH_TO_BLENDER, RigRest
from ..core.rotations import blender_mode


def _topological(bones):
    order, seen = [], set()
    pending = list(bones)
    while pending:
        rest = []
        for b in pending:
            if b.parent is None or b.parent.name in seen:
                order.append(b)
                seen.add(b.name)
            else:
                rest.append(b)
        if len(rest) == len(pending):  # pragma: no cover - Blender forbids cycles
            raise RetargetError("armature hierarchy has a cycle")
        pending = rest
    return order


def rig_rest(obj):
    """The rest pose of an armature object, in armature space.

    Returns
    -------
    RigRest
        Bones in an order with parents first.
    """
    if obj is None or obj.type != "ARMATURE":
        raise RetargetError("the target is not an armature")
    bones = _topological(obj.data.bones)
    if not bones:
        raise RetargetError(f"armature {obj.name!r} has no bones")
    names = tuple(b.name for b in bones)
    index = {n: i for i, n in enumerate(names)}
    parents = np.array([index[b.parent.name] if b.parent else -1 for b in bones])
    M = np.array([np.array(b.matrix_local) for b in bones], dtype=np.float64)
    # Blender stores rest matrices in float32: make the rotations exactly orthonormal
    # (nearest rotation, by SVD) so that inverting them by transposition is exact.
    U, _, Vt = np.linalg.svd(M[:, :3, :3])
    M[:, :3, :3] = U @ Vt
    tails = np.array([tuple(b.tail_local) for b in bones], dtype=np.float64)
    return RigRest(names, parents, M, tails)


def ensure_object_mode(context):
    """Leave edit/pose mode of the active object (operators that build data need object mode)."""
    obj = context.view_layer.objects.active
    if obj is not None and obj.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")


def build_armature(context, skeleton, name, axes=BVH_TO_BLENDER, rotation_mode="NATIVE"):
    """Create an armature object for a skeleton, bones laid out as Blender's BVH importer does.

    Heads at the rest joint positions (converted by ``axes``), tails at the child
    (mean of children, or End Site), roll 0, bones connected where the parent's
    tail is the child's head; rotation modes the joints' native Euler orders.

    Parameters
    ----------
    context : bpy.types.Context
    skeleton : Skeleton
    name : str
    axes : ndarray, shape (3, 3)
    rotation_mode : str
        ``"NATIVE"`` (each joint's Euler order from the file) or a Blender
        rotation mode for every bone (``"QUATERNION"``, ``"XYZ"``, ...).

    Returns
    -------
    bpy.types.Object
        Linked to the context's collection and made active.
    """
    heads = skeleton.rest_positions() @ axes.T
    tails = skeleton.rest_tails() @ axes.T
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    context.collection.objects.link(obj)
    ensure_object_mode(context)
    for o in context.view_layer.objects.selected:
        o.select_set(False)
    context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        ebs = []
        for j, jname in enumerate(skeleton.names):
            eb = arm.edit_bones.new(jname)
            eb.head = heads[j]
            eb.tail = tails[j]
            eb.roll = 0.0
            p = skeleton.parents[j]
            if p >= 0:
                eb.parent = ebs[p]
                eb.use_connect = bool(np.linalg.norm(tails[p] - heads[j]) < 1e-6)
            ebs.append(eb)
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
    for j, jname in enumerate(skeleton.names):
        order = skeleton.orders[j]
        pb = obj.pose.bones[jname]
        if rotation_mode != "NATIVE":
            pb.rotation_mode = rotation_mode
        else:
            pb.rotation_mode = blender_mode(order) if len(order) == 3 else "XYZ"
    return obj
