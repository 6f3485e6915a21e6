"""Clothed bodies for synthetic footage that are not the tracker's cylinders (numpy only).

An outfit is a tree of nodes on the rest skeleton, each with a radius, that
Blender's Skin modifier turns into one closed, rounded mesh (torso, shoulders,
head, limbs, loose sleeves and trouser legs, shoes), plus loose parts that a
skin tree cannot make: a hair volume over the head and, for a dress, a flared
skirt. Sizes are fractions of the skeleton's rest stature, so a bigger subject
is a bigger person. Each node (and so each part of the skin mesh) belongs to a
region (``top``, ``bottom``, ``skin``, ``shoes``, ...) with its own texture.

Everything is in the file's axes (x lateral, left positive; y up; z forward)
and rest pose; :mod:`cyclic_motion.blender.footage_body` builds the meshes and
skins them to the armature. docs/FOOTAGE.md has the decisions.
"""

from dataclasses import dataclass

import numpy as np

from .errors import CyclicMotionError
from .joints import bone_point, canonical_names, resolve_joint

#: Bodies ``render`` can dress the armature in; "cylinders" is the tracker's own body model.
BODIES = ("cylinders", "casual", "dress", "coat")


@dataclass(frozen=True)
class Node:
    """A node of an outfit's skin tree.

    Parameters
    ----------
    name : str
        Unique per side; ``{side}`` in a sided node's name and anchor joints is
        ``Left``/``Right``.
    parent : str or None
    anchor : tuple of (str, float)
        (canonical joint, fraction along its bone) pairs, averaged.
    offset : tuple of float
        Added to the anchor, in stature units (x lateral outwards for sided nodes, y up, z forward).
    radius : float
        In stature units.
    region : str
    """

    name: str
    parent: object
    anchor: tuple
    offset: tuple
    radius: float
    region: str


def _n(name, parent, anchor, radius, region, offset=(0.0, 0.0, 0.0)):
    if isinstance(anchor, str):
        anchor = ((anchor, 0.0),)
    return Node(name, parent, tuple(anchor), tuple(offset), radius, region)


def _trunk(top, neck_region="skin", girth=1.0):
    """Pelvis, waist, chest, shoulders' line, neck and head: a rounded torso (``girth`` widens its four trunk nodes)."""
    hips = (("LeftUpLeg", 0.0), ("RightUpLeg", 0.0))
    return (
        _n("pelvis", None, hips, 0.078 * girth, "bottom", (0.0, 0.01, -0.005)),
        _n("waist", "pelvis", "Spine", 0.068 * girth, top),
        _n("chest", "waist", "Spine1", 0.078 * girth, top, (0.0, 0.0, 0.008)),
        _n("upper_chest", "chest", (("LeftArm", 0.0), ("RightArm", 0.0)), 0.066 * girth, top, (0.0, -0.012, 0.0)),
        _n("neck", "upper_chest", "Neck1", 0.028, neck_region),
        _n("head", "neck", (("Head", 0.45),), 0.058, "skin", (0.0, 0.0, 0.006)),
        _n("crown", "head", (("Head", 1.0),), 0.044, "skin", (0.0, -0.03, -0.004)),
    )


def _arm(shoulder_r, elbow_r, cuff_r, sleeve, forearm):
    """Shoulder, elbow, cuff (a loose sleeve ends at the wrist) and hand, one side."""
    return (
        _n("{side}_shoulder", "upper_chest", (("{side}Arm", 0.0),), shoulder_r, sleeve, (-0.012, -0.004, 0.0)),
        _n("{side}_elbow", "{side}_shoulder", "{side}ForeArm", elbow_r, forearm),
        _n("{side}_cuff", "{side}_elbow", (("{side}ForeArm", 0.9),), cuff_r, forearm),
        _n("{side}_hand", "{side}_cuff", (("{side}HandIndex1", 0.0),), 0.02, "skin"),
    )


def _leg(hip_r, knee_r, hem_r, leg, shoe_r=0.03):
    """Hip, knee, shin, hem, and a shoe with heel and toe, one side."""
    return (
        _n("{side}_hip", "pelvis", "{side}UpLeg", hip_r, leg, (-0.008, 0.0, 0.0)),
        _n("{side}_knee", "{side}_hip", "{side}Leg", knee_r, leg),
        _n("{side}_shin", "{side}_knee", (("{side}Leg", 0.55),), 0.5 * (knee_r + hem_r), leg),
        _n("{side}_hem", "{side}_shin", (("{side}Leg", 0.93),), hem_r, leg),
        _n("{side}_ankle", "{side}_hem", "{side}Foot", shoe_r, "shoes", (0.0, 0.004, -0.006)),
        _n("{side}_heel", "{side}_ankle", "{side}Foot", 0.8 * shoe_r, "shoes", (0.0, -0.02, -0.028)),
        _n("{side}_toe", "{side}_ankle", (("{side}ToeBase", 0.9),), 0.75 * shoe_r, "shoes", (0.0, -0.006, 0.0)),
    )


@dataclass(frozen=True)
class Outfit:
    """A clothed body.

    Parameters
    ----------
    name : str
    nodes : tuple of Node
        The skin tree; sided nodes are made for the left and the right.
    hair : tuple of (tuple, tuple)
        Ellipsoids of hair on the Head bone: ((centre along the bone, forward,
        up offset in stature units), (semi-axes lateral, up, depth)).
    skirt : tuple of float or None
        (top and hem height below the pelvis node, top radius, hem radius,
        depth ratio), stature units; None without a skirt.
    regions : dict of str to str
        Region -> texture kind (:func:`~cyclic_motion.core.textures.outfit_texture`).
    """

    name: str
    nodes: tuple
    hair: tuple
    skirt: object
    regions: dict


OUTFITS = {
    # Long-sleeved loose shirt, wide trousers, sneakers, short full hair.
    "casual": Outfit(
        "casual",
        _trunk("top") + _arm(0.04, 0.042, 0.046, "top", "top") + _leg(0.062, 0.056, 0.064, "bottom"),
        hair=(((0.62, -0.012, 0.012), (0.064, 0.058, 0.066)),),
        skirt=None,
        regions={"top": "shirt", "bottom": "trousers", "skin": "skin", "shoes": "shoes", "hair": "hair"}),
    # Short-sleeved dress with a flared skirt to below the knee, bare legs, shoes, long hair.
    "dress": Outfit(
        "dress",
        _trunk("top") + _arm(0.034, 0.025, 0.021, "top", "skin") + _leg(0.048, 0.03, 0.022, "skin", 0.026),
        hair=(((0.6, -0.014, 0.01), (0.066, 0.06, 0.068)), ((0.05, -0.04, -0.05), (0.07, 0.1, 0.04))),
        skirt=(-0.03, 0.3, 0.112, 0.19, 0.75),
        regions={"top": "dress", "bottom": "dress", "skin": "skin", "shoes": "shoes", "hair": "hair"}),
    # A padded winter coat to above the knee (a wider trunk, thick sleeves), trousers, boots with a
    # thicker sole and heel, a knitted hat. Made as a held-out appearance: the tracker's defaults were
    # chosen on casual and dress clips, never on this one.
    "coat": Outfit(
        "coat",
        _trunk("top", girth=1.22) + _arm(0.05, 0.05, 0.05, "top", "top") + _leg(0.056, 0.05, 0.05, "legs", 0.036),
        hair=(((0.6, -0.008, 0.018), (0.07, 0.07, 0.074)),),
        skirt=(-0.03, 0.21, 0.118, 0.142, 0.82),
        regions={"top": "coat", "bottom": "coat", "legs": "trousers", "skin": "skin", "shoes": "shoes",
                 "hair": "knit"}),
}


def outfit(name):
    """The outfit of a body name; CyclicMotionError for a name not in :data:`BODIES` or for "cylinders"."""
    check_body(name)
    if name not in OUTFITS:
        raise CyclicMotionError(f"body {name!r} is the body model, not an outfit")
    return OUTFITS[name]


def check_body(name):
    """Raise CyclicMotionError unless ``name`` is in :data:`BODIES`."""
    if name not in BODIES:
        raise CyclicMotionError(f"body must be one of {', '.join(BODIES)}, got {name!r}")


def stature(skeleton):
    """The rest skeleton's height, lowest joint (or End Site) to highest, metres."""
    rest = skeleton.rest_positions()
    ends = rest + np.nan_to_num(skeleton.end_offsets)
    y = np.concatenate([rest[:, 1], ends[:, 1]])
    return float(y.max() - y.min())


@dataclass(frozen=True, eq=False)
class SkinTree:
    """An outfit's skin tree on one skeleton (file axes, rest pose, metres).

    Parameters
    ----------
    names : tuple of str, length N
    points : ndarray, shape (N, 3)
    radii : ndarray, shape (N,)
    edges : ndarray of int, shape (N - 1, 2)
        (parent, child) node indices.
    regions : tuple of str, length N
    bones : tuple of str, length N
        The skeleton joint (bone) each node moves with: its anchor's, or the
        lowest common ancestor of its anchors' (the pelvis: the root).
    """

    names: tuple
    points: np.ndarray
    radii: np.ndarray
    edges: np.ndarray
    regions: tuple
    bones: tuple


def _check_arms_out(skeleton, names, rest, what):
    """Refuse a rest pose with the arms hanging down (an I-pose, as 3dsMax-named CMU files have).

    The skin mesh and its weights are made in the rest pose: arms lying along
    the torso would share its surface, and the torso's side would follow the arm.
    """
    for side in ("Left", "Right"):
        a, b = (resolve_joint(skeleton, names, side + j, f"outfit {what!r}") for j in ("Arm", "ForeArm"))
        d = rest[b] - rest[a]
        if -d[1] > 0.8 * np.linalg.norm(d):
            raise CyclicMotionError(
                f"body {what!r}: the skeleton's rest pose has the arms down ({side.lower()} upper arm "
                f"{np.degrees(np.arcsin(-d[1] / np.linalg.norm(d))):.0f} deg below horizontal); clothed bodies "
                f"are made in the rest pose and need the arms out (T- or A-pose): use --body cylinders")


def _sided(text, side):
    return text.replace("{side}", side)


def skin_tree(skeleton, fit, bone_map=None):
    """Place an outfit's skin tree on a skeleton.

    Parameters
    ----------
    skeleton : Skeleton
    fit : Outfit
    bone_map : BoneMap, optional

    Returns
    -------
    SkinTree

    Raises
    ------
    RetargetError
        If the skeleton lacks a joint a node needs.
    """
    names = canonical_names(skeleton, bone_map)
    rest = skeleton.rest_positions()
    h = stature(skeleton)
    _check_arms_out(skeleton, names, rest, fit.name)
    out_names, points, radii, parents, regions, bones = [], [], [], [], [], []
    for node in fit.nodes:
        sides = (("Left", 1.0), ("Right", -1.0)) if "{side}" in node.name else (("", 1.0),)
        for side, sign in sides:
            p = np.zeros(3)
            for joint, fraction in node.anchor:
                j = resolve_joint(skeleton, names, _sided(joint, side), f"outfit {fit.name!r}")
                p += rest[j] + bone_point(skeleton, j, fraction)
            p /= len(node.anchor)
            off = np.array(node.offset) * h
            # Sided offsets point outwards; the skeleton's left is +x.
            p += off * (sign, 1.0, 1.0)
            out_names.append(_sided(node.name, side))
            points.append(p)
            radii.append(node.radius * h)
            parents.append(None if node.parent is None else _sided(node.parent, side))
            regions.append(node.region)
            joints = [resolve_joint(skeleton, names, _sided(joint, side), "") for joint, _ in node.anchor]
            bones.append(skeleton.names[_common_ancestor(skeleton, joints)])
    index = {n: i for i, n in enumerate(out_names)}
    edges = np.array([(index[p], i) for i, p in enumerate(parents) if p is not None], dtype=np.int64)
    return SkinTree(tuple(out_names), np.array(points), np.array(radii), edges, tuple(regions), tuple(bones))


def _ancestry(skeleton, j):
    chain = [j]
    while skeleton.parents[chain[-1]] >= 0:
        chain.append(int(skeleton.parents[chain[-1]]))
    return chain


def _common_ancestor(skeleton, joints):
    chains = [_ancestry(skeleton, j) for j in joints]
    return next(j for j in chains[0] if all(j in c for c in chains[1:]))


def edge_bones(skeleton, tree):
    """The bones that may move each edge's surface: the skeleton path between its nodes' bones.

    A leaf node's bone brings its descendants too (a hand's fingers). Bone
    heat weighting lets a bone reach surface it should not (a hanging hand
    next to the thigh, arms next to the chest in an I-pose rest); weights are
    kept to these bones (:func:`restrict_weights`).

    Returns
    -------
    list of set of int
        Skeleton joint indices, per edge.
    """
    has_child = set(tree.edges[:, 0].tolist())
    out = []
    for a, b in tree.edges:
        ja, jb = skeleton.index(tree.bones[a]), skeleton.index(tree.bones[b])
        ca, cb = _ancestry(skeleton, ja), _ancestry(skeleton, jb)
        top = next(j for j in ca if j in cb)
        path = set(ca[:ca.index(top) + 1]) | set(cb[:cb.index(top) + 1])
        if b not in has_child:
            path |= {j for j in range(skeleton.n_joints) if jb in _ancestry(skeleton, j)}
        out.append(path)
    return out


def restrict_weights(skeleton, tree, points, weights):
    """Skinning weights kept to the bones of each vertex's nearest tree edge, renormalised.

    Parameters
    ----------
    skeleton : Skeleton
    tree : SkinTree
    points : ndarray, shape (V, 3)
        Rest positions of the vertices (the tree's axes).
    weights : ndarray, shape (V, J)
        Per skeleton joint.

    Returns
    -------
    ndarray, shape (V, J)
        Rows sum to 1; a row left with no weight takes its edge's child bone.
    """
    edge, _ = nearest_edges(tree, points)
    allowed = np.zeros((len(tree.edges), skeleton.n_joints), dtype=bool)
    for e, bones in enumerate(edge_bones(skeleton, tree)):
        allowed[e, sorted(bones)] = True
    w = np.where(allowed[edge], np.asarray(weights, dtype=np.float64), 0.0)
    total = w.sum(axis=1)
    empty = total <= 1e-6
    child = np.array([skeleton.index(tree.bones[b]) for b in tree.edges[:, 1]])
    w[empty] = 0.0
    w[np.nonzero(empty)[0], child[edge[empty]]] = 1.0
    return w / w.sum(axis=1, keepdims=True)


def nearest_edges(tree, points):
    """For each point, the tree edge it is nearest to, and where along it.

    Parameters
    ----------
    tree : SkinTree
    points : ndarray, shape (P, 3)

    Returns
    -------
    edge : ndarray of int, shape (P,)
    t : ndarray, shape (P,)
        Position along the edge, 0 at the parent node, 1 at the child, clipped.
    """
    a = tree.points[tree.edges[:, 0]]
    b = tree.points[tree.edges[:, 1]]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-12)
    t = np.clip(((points[:, None, :] - a) * ab).sum(axis=2) / L2, 0.0, 1.0)  # (P, E)
    # Distance to the edge's surface (a cone of the nodes' radii), so that a thin
    # hand next to a wide torso does not claim the torso's surface.
    r = tree.radii[tree.edges[:, 0]] * (1 - t) + tree.radii[tree.edges[:, 1]] * t
    d = np.linalg.norm(points[:, None, :] - (a + t[..., None] * ab), axis=2) - r
    edge = d.argmin(axis=1)
    return edge, t[np.arange(len(points)), edge]


def surface_regions_and_uvs(tree, vertices, faces, tile=0.25):
    """Region of every face and a cylindrical UV of every face corner, around the nearest edge.

    Parameters
    ----------
    tree : SkinTree
    vertices : ndarray, shape (V, 3)
        The skin mesh, in the tree's axes.
    faces : list of sequence of int
    tile : float
        Metres of surface per texture repeat, around and along the edge.

    Returns
    -------
    regions : list of str, length len(faces)
        A face's region is its nearest edge's child node's.
    uvs : list of ndarray, shape (len(face), 2)
    """
    centres = np.array([vertices[list(f)].mean(axis=0) for f in faces])
    edge, _ = nearest_edges(tree, centres)
    regions = [tree.regions[tree.edges[e, 1]] for e in edge]
    a = tree.points[tree.edges[:, 0]]
    axis = tree.points[tree.edges[:, 1]] - a
    axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-12)
    # A reference direction across each edge: forward (z), or up for edges along z (feet).
    ref = np.where(np.abs(axis[:, 2:3]) < 0.8, [[0.0, 0.0, 1.0]], [[0.0, 1.0, 0.0]])
    ex = ref - (ref * axis).sum(axis=1, keepdims=True) * axis
    ex /= np.linalg.norm(ex, axis=1, keepdims=True)
    ey = np.cross(axis, ex)
    radius = 0.5 * (tree.radii[tree.edges[:, 0]] + tree.radii[tree.edges[:, 1]])
    uvs = []
    for f, e in zip(faces, edge):
        d = vertices[list(f)] - a[e]
        ang = np.arctan2(d @ ey[e], d @ ex[e])
        # One face never wraps around: unwrap its corners next to the first.
        ang = ang[0] + (ang - ang[0] + np.pi) % (2 * np.pi) - np.pi
        u = ang * radius[e] / tile
        v = (d @ axis[e]) / tile
        uvs.append(np.column_stack([u, v]))
    return regions, uvs


def ellipsoid(centre, semi_axes, n_around=24, n_rings=12):
    """A closed UV-sphere mesh scaled to an ellipsoid.

    Parameters
    ----------
    centre : ndarray, shape (3,)
    semi_axes : ndarray, shape (3,)
        Along x, y, z.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
    faces : list of tuple of int
    uvs : list of ndarray, shape (len(face), 2)
    """
    theta = np.linspace(0, np.pi, n_rings + 1)[1:-1]
    phi = 2 * np.pi * np.arange(n_around) / n_around
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack([st * np.cos(phi), ct * np.ones_like(phi), st * np.sin(phi)], axis=-1).reshape(-1, 3)
    unit = np.vstack([ring, [[0, 1, 0], [0, -1, 0]]])
    verts = unit * semi_axes + centre
    top, bottom = len(ring), len(ring) + 1
    faces, uvs = [], []
    n = n_around
    for i in range(n_rings - 2):
        for k in range(n):
            k1 = (k + 1) % n
            faces.append((i * n + k, i * n + k1, (i + 1) * n + k1, (i + 1) * n + k))
            uvs.append(np.array([[k, i], [k + 1, i], [k + 1, i + 1], [k, i + 1]], dtype=float) / (n / 4))
    last = (n_rings - 2) * n
    for k in range(n):
        k1 = (k + 1) % n
        faces.append((top, k1, k))
        uvs.append(np.array([[k + 0.5, -1], [k + 1, 0], [k, 0]], dtype=float) / (n / 4))
        faces.append((bottom, last + k, last + k1))
        uvs.append(np.array([[k + 0.5, n_rings], [k, n_rings - 1], [k + 1, n_rings - 1]], dtype=float) / (n / 4))
    return verts, faces, uvs


def hair_mesh(skeleton, fit, bone_map=None):
    """The hair volume: the outfit's ellipsoids on the Head bone.

    Returns
    -------
    vertices, faces, uvs
        As :func:`ellipsoid`, all ellipsoids in one mesh (file axes, rest pose).
    bone : str
        The skeleton's head joint; the hair moves rigidly with it.
    """
    names = canonical_names(skeleton, bone_map)
    j = resolve_joint(skeleton, names, "Head", f"outfit {fit.name!r}")
    h = stature(skeleton)
    head = skeleton.rest_positions()[j]
    verts, faces, uvs = [], [], []
    for (along, forward, up), axes in fit.hair:
        centre = head + bone_point(skeleton, j, along) + np.array([0.0, up, forward]) * h
        v, f, uv = ellipsoid(centre, np.array(axes) * h)
        base = sum(len(x) for x in verts)
        verts.append(v)
        faces.extend(tuple(i + base for i in face) for face in f)
        uvs.extend(uv)
    return np.vstack(verts), faces, uvs, skeleton.names[j]


def skirt_mesh(skeleton, tree, fit, n_around=32, n_rings=8):
    """A flared skirt around the hips and thighs, with its skinning weights.

    The top ring moves with the pelvis; further down, each vertex follows the
    thigh on its side more and more (and both where it hangs between them),
    so that the hem swings with the legs.

    Parameters
    ----------
    skeleton : Skeleton
    tree : SkinTree
        Of the same outfit (the pelvis and hip nodes place the skirt).
    fit : Outfit

    Returns
    -------
    vertices : ndarray, shape (V, 3)
    faces : list of tuple of int
    uvs : list of ndarray
    weights : dict of str to ndarray, shape (V,)
        Skeleton joint name -> vertex weights (summing to 1 per vertex).
    """
    h = stature(skeleton)
    top_drop, hem_drop, r_top, r_hem, depth = fit.skirt
    pelvis = tree.points[tree.names.index("pelvis")]
    root = skeleton.names[0]  # the pelvis moves with the root
    left, right = (tree.bones[tree.names.index(f"{s}_knee")] for s in ("Left", "Right"))
    # The skirt's hips are the thighs' bones: the knees' anchors are the Leg joints;
    # their parents are the thighs.
    left = skeleton.names[skeleton.parents[skeleton.index(left)]]
    right = skeleton.names[skeleton.parents[skeleton.index(right)]]
    s = np.linspace(0.0, 1.0, n_rings)
    phi = 2 * np.pi * np.arange(n_around) / n_around
    y = pelvis[1] - (top_drop + (hem_drop - top_drop) * s) * h
    r = (r_top + (r_hem - r_top) * s ** 1.3) * h
    x = r[:, None] * np.cos(phi)
    z = depth * r[:, None] * np.sin(phi)
    verts = np.stack([x + pelvis[0], np.broadcast_to(y[:, None], x.shape), z + pelvis[2]], axis=-1).reshape(-1, 3)
    faces, uvs = [], []
    for i in range(n_rings - 1):
        for k in range(n_around):
            k1 = (k + 1) % n_around
            faces.append((i * n_around + k, (i + 1) * n_around + k, (i + 1) * n_around + k1, i * n_around + k1))
            uvs.append(np.array([[k, i], [k, i + 1], [k + 1, i + 1], [k + 1, i]], dtype=float) * [4.0 / n_around,
                                                                                               0.5])
    # How much the legs carry a vertex: not all the way, as a rest pose's splayed thighs
    # turn inwards in walking and would pull the hem in.
    follow = np.repeat(0.55 * s ** 1.5, n_around)
    lateral = np.tile(np.cos(phi), n_rings)          # +1 left side, -1 right side
    side = 1.0 / (1.0 + np.exp(-4.0 * lateral))
    weights = {root: 1.0 - follow, left: follow * side, right: follow * (1.0 - side)}
    return verts, faces, uvs, weights
