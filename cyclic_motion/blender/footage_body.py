"""Clothed, skinned bodies for synthetic footage (the ``casual`` and ``dress`` bodies).

The outfit's skin tree (:mod:`cyclic_motion.core.outfits`) becomes one closed
mesh through Blender's Skin and Subdivision modifiers, applied; the armature
deforms it with automatic (bone heat) weights, kept to each vertex's own limb.
Hair and skirt are separate meshes with weights of their own (rigid on the
head; the pelvis blending into the thighs, which the skirt follows in part). Every part gets a cylindrical UV around its nearest tree edge and a
texture per region, so Workbench shows it in TEXTURE colour.
"""

import bpy
import numpy as np
from mathutils import Matrix

from ..core.outfits import hair_mesh, outfit, restrict_weights, skin_tree, skirt_mesh, surface_regions_and_uvs
from ..core.retarget import BVH_TO_BLENDER
from ..core.textures import outfit_texture


def _tree_mesh(tree):
    """The skin mesh of a tree: Skin + Subdivision modifiers evaluated into a new mesh (Blender axes)."""
    C = BVH_TO_BLENDER
    src = bpy.data.meshes.new("outfit_tree")
    src.from_pydata([tuple(p) for p in tree.points @ C.T], [tuple(e) for e in tree.edges.tolist()], [])
    obj = bpy.data.objects.new("outfit_tree", src)
    bpy.context.scene.collection.objects.link(obj)
    try:
        skin = obj.modifiers.new("skin", "SKIN")
        skin.branch_smoothing = 0.6
        data = src.skin_vertices[0].data
        for k, r in enumerate(tree.radii):
            data[k].radius = (float(r), float(r))
        data[0].use_root = True
        sub = obj.modifiers.new("subdivision", "SUBSURF")
        sub.levels = sub.render_levels = 1
        dg = bpy.context.evaluated_depsgraph_get()
        mesh = bpy.data.meshes.new_from_object(obj.evaluated_get(dg))
    finally:
        bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(src)
    return mesh


def _mesh(name, verts, faces):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    mesh.update()
    return mesh


def _set_uvs_and_materials(mesh, uvs, material_index, materials):
    for m in materials:
        mesh.materials.append(m)
    layer = mesh.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", np.concatenate(uvs).astype(np.float32).ravel())
    mesh.polygons.foreach_set("material_index", np.asarray(material_index, dtype=np.int32))
    for p in mesh.polygons:
        p.use_smooth = True
    mesh.update()


def _mesh_arrays(mesh):
    co = np.empty(3 * len(mesh.vertices), dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    faces = [tuple(p.vertices) for p in mesh.polygons]
    return co.reshape(-1, 3), faces


def _skin_to(obj, arm_obj):
    """Parent to the armature with an Armature modifier on the mesh's vertex groups."""
    obj.parent = arm_obj
    obj.matrix_parent_inverse = Matrix.Identity(4)  # the mesh is in the armature's rest space
    mod = obj.modifiers.new("armature", "ARMATURE")
    mod.object = arm_obj
    mod.use_vertex_groups = True


def _auto_weights(body, arm_obj, skeleton, tree):
    """Bone heat weights (Ctrl+P > With Automatic Weights), kept to each vertex's own limb.

    Heat weighting can also leave a vertex without weights, or let a bone reach
    across to a limb it does not move (a hanging hand onto the thigh):
    :func:`~cyclic_motion.core.outfits.restrict_weights` keeps every vertex to
    the bones of its nearest tree edge.
    """
    view_layer = bpy.context.view_layer
    for o in view_layer.objects.selected:
        o.select_set(False)
    body.select_set(True)
    arm_obj.select_set(True)
    view_layer.objects.active = arm_obj
    pose_position = arm_obj.data.pose_position
    arm_obj.data.pose_position = "REST"
    try:
        bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    finally:
        arm_obj.data.pose_position = pose_position
        body.select_set(False)
        arm_obj.select_set(False)
    body.matrix_parent_inverse = Matrix.Identity(4)
    co, _ = _mesh_arrays(body.data)
    J = skeleton.n_joints
    heat = np.zeros((len(co), J))
    column = {g.index: skeleton.index(g.name) for g in body.vertex_groups if g.name in skeleton.names}
    for v in body.data.vertices:
        for g in v.groups:
            if g.group in column:
                heat[v.index, column[g.group]] = g.weight
    weights = restrict_weights(skeleton, tree, co @ BVH_TO_BLENDER, heat)  # file axes, as the tree
    body.vertex_groups.clear()
    _add_weights(body, {name: weights[:, j] for j, name in enumerate(skeleton.names)})
    return int((heat.sum(axis=1) <= 1e-6).sum())


def _add_weights(obj, weights):
    """Vertex groups from per-bone weight arrays (V,); zero weights are left out."""
    for name, w in weights.items():
        nonzero = np.nonzero(w > 1e-4)[0]
        if len(nonzero) == 0:
            continue
        group = obj.vertex_groups.new(name=name)
        for v in nonzero:
            group.add([int(v)], float(w[v]), "REPLACE")


def dress_outfit(scene, skeleton, arm_obj, body_name, rng, material):
    """Build the clothed body on an armature in rest pose.

    Parameters
    ----------
    scene : bpy.types.Scene
    skeleton : Skeleton
        The armature's (the subject's) skeleton.
    arm_obj : bpy.types.Object
        Built from ``skeleton`` (rest matrices = the skeleton's rest, Blender axes).
    body_name : str
        A key of :data:`~cyclic_motion.core.outfits.OUTFITS`.
    rng : numpy.random.Generator
        Texture colours and patterns.
    material : callable
        ``material(name, pixels)`` -> bpy.types.Material showing the image.

    Returns
    -------
    list of bpy.types.Object
        The body, its hair, and its skirt if it has one; deformed by the armature.
    """
    C = BVH_TO_BLENDER
    fit = outfit(body_name)
    tree = skin_tree(skeleton, fit)
    # One material per texture kind: a dress's top and skirt are one cloth.
    kinds = sorted(set(fit.regions.values()))
    materials = [material(f"{body_name}_{k}", outfit_texture(rng, k)) for k in kinds]

    def slot(region):
        return kinds.index(fit.regions[region])

    mesh = _tree_mesh(tree)
    mesh.name = f"{body_name}_body"
    co, faces = _mesh_arrays(mesh)
    regions, uvs = surface_regions_and_uvs(tree, co @ C, faces)  # C is a rotation: co @ C = file axes
    _set_uvs_and_materials(mesh, uvs, [slot(r) for r in regions], materials)
    body = bpy.data.objects.new(f"{body_name}_body", mesh)
    for col in arm_obj.users_collection:  # beside the armature: automatic weights need both in one view layer
        col.objects.link(body)
    _auto_weights(body, arm_obj, skeleton, tree)  # parents, and adds the Armature modifier
    parts = [body]

    verts, faces, uvs, bone = hair_mesh(skeleton, fit)
    hair = bpy.data.objects.new(f"{body_name}_hair", _mesh(f"{body_name}_hair", verts @ C.T, faces))
    _set_uvs_and_materials(hair.data, uvs, np.full(len(faces), slot("hair")), materials)
    hair.vertex_groups.new(name=bone).add(range(len(verts)), 1.0, "REPLACE")
    parts.append(hair)
    if fit.skirt is not None:
        verts, faces, uvs, weights = skirt_mesh(skeleton, tree, fit)
        skirt = bpy.data.objects.new(f"{body_name}_skirt", _mesh(f"{body_name}_skirt", verts @ C.T, faces))
        _set_uvs_and_materials(skirt.data, uvs, np.full(len(faces), slot("bottom")), materials)
        _add_weights(skirt, weights)
        parts.append(skirt)
    for part in parts[1:]:
        for col in arm_obj.users_collection:
            col.objects.link(part)
        _skin_to(part, arm_obj)
    for part in parts:  # the footage scene renders them, wherever the armature lives
        if part.name not in scene.collection.all_objects:
            scene.collection.objects.link(part)
    return parts


def deformed_points(scene, objects, frames, step=1):
    """World positions of the objects' evaluated vertices at each frame.

    Parameters
    ----------
    scene : bpy.types.Scene
    objects : list of bpy.types.Object
        Meshes.
    frames : sequence of int
        Scene frames.
    step : int
        Every ``step``-th vertex of each object.

    Returns
    -------
    ndarray, shape (len(frames), P, 3)
    """
    view_layer = scene.view_layers[0]
    out = []
    current = scene.frame_current
    try:
        for f in frames:
            scene.frame_set(f)
            dg = view_layer.depsgraph
            pts = []
            for obj in objects:
                ev = obj.evaluated_get(dg)
                m = ev.to_mesh()
                co = np.empty(3 * len(m.vertices))
                m.vertices.foreach_get("co", co)
                ev.to_mesh_clear()
                co = co.reshape(-1, 3)[::step]
                M = np.array(ev.matrix_world)
                pts.append(co @ M[:3, :3].T + M[:3, 3])
            out.append(np.vstack(pts))
    finally:
        scene.frame_set(current)
    return np.array(out)
