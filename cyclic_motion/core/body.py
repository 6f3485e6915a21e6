"""The body model: tapered (elliptic) cylinders rigidly attached to bones.

A limb is a frustum between two rest-pose points, attached to one bone: it
moves rigidly with that bone. Its cross-section is an ellipse with semi-axes
``rx`` (lateral) and ``ry`` (depth) varying linearly from the start to the end.
Sizes are fractions of the limb's own length (see ``LIMB_SPECS`` and
docs/FOOTAGE.md), so they scale with the skeleton.

Limb coordinates: origin at the start point, z along the axis (start -> end),
x the file's lateral X (forward Z for limbs along X) made orthogonal to z,
y = z × x. Each limb carries ``n_points`` surface points (a golden-angle
spiral: deterministic and even) with outward normals.

The same geometry dresses the rendered armature (:meth:`BodyModel.mesh`), so the
tracker's body is the rendered body.
"""

from dataclasses import dataclass

import numpy as np

from .joints import bone_point, canonical_names, require_canonical, resolve_joint, stand_in

_GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


@dataclass(frozen=True)
class LimbSpec:
    """A limb in canonical joint names.

    Parameters
    ----------
    name : str
    bone : str
        Canonical joint whose bone the limb is attached to.
    start, end : tuple of (str, float, float)
        Rest point as a weighted sum of (joint, fraction along its bone, weight).
    radius : tuple of float
        Lateral semi-axis at start and end, as fractions of the limb length.
    depth : float
        Depth semi-axis / lateral semi-axis.
    """

    name: str
    bone: str
    start: tuple
    end: tuple
    radius: tuple
    depth: float = 1.0


def _side(prefix, name, bone, start, end, radius):
    side = "Left" if prefix == "left" else "Right"
    return LimbSpec(f"{prefix}_{name}", side + bone, ((side + start[0], start[1], 1.0),),
                    ((side + end[0], end[1], 1.0),), radius)


#: The default body: torso, head, upper/lower arms (with the hand), thighs, shins, feet.
LIMB_SPECS = (
    LimbSpec("torso", "LowerBack", (("LeftUpLeg", 0.0, 0.5), ("RightUpLeg", 0.0, 0.5)),
             (("LeftArm", 0.0, 0.5), ("RightArm", 0.0, 0.5)), (0.40, 0.42), 0.65),
    # From the upper neck, so that no gap shows between the torso and the head.
    LimbSpec("head", "Head", (("Neck1", 0.0, 1.0),), (("Head", 1.0, 1.0),), (0.40, 0.45)),
) + tuple(
    _side(p, *args)
    for p in ("left", "right")
    for args in (
        ("upper_arm", "Arm", ("Arm", 0.0), ("ForeArm", 0.0), (0.18, 0.14)),
        ("lower_arm", "ForeArm", ("ForeArm", 0.0), ("HandIndex1", 0.0), (0.20, 0.15)),
        ("thigh", "UpLeg", ("UpLeg", 0.0), ("Leg", 0.0), (0.19, 0.13)),
        ("shin", "Leg", ("Leg", 0.0), ("Foot", 0.0), (0.13, 0.09)),
        ("foot", "Foot", ("Foot", 0.0), ("ToeBase", 1.0), (0.25, 0.20)),
    )
)


def _rest_point(skeleton, names, terms, what):
    rest = skeleton.rest_positions()
    p = np.zeros(3)
    for joint, fraction, weight in terms:
        joint, fraction = stand_in(names, joint, fraction)
        j = resolve_joint(skeleton, names, joint, what)
        p += weight * (rest[j] + bone_point(skeleton, j, fraction))
    return p


def _limb_frame(axis):
    """Columns x, y, z of a limb frame whose z is ``axis`` (unit)."""
    # The file's lateral X for legs, torso and head; forward Z for limbs along X (arms in a T-pose).
    ref = np.eye(3)[0] if abs(axis[0]) < 0.7 else np.eye(3)[2]
    x = ref - ref.dot(axis) * axis
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def surface_samples(radii, length, n_points):
    """Points and outward normals on an elliptic frustum's side, in limb coordinates.

    Parameters
    ----------
    radii : ndarray, shape (2, 2)
        ``[[rx0, ry0], [rx1, ry1]]`` at the start and the end.
    length : float
    n_points : int

    Returns
    -------
    points, normals : ndarray, shape (n_points, 3)
    """
    i = np.arange(n_points)
    u = (i + 0.5) / n_points
    phi = i * _GOLDEN
    (a0, b0), (a1, b1) = radii
    a, b = a0 + (a1 - a0) * u, b0 + (b1 - b0) * u
    c, s = np.cos(phi), np.sin(phi)
    points = np.column_stack([a * c, b * s, u * length])
    # Cross product of the surface tangents d/dphi and d/du: outward for a, b > 0.
    normals = np.column_stack([b * length * c, a * length * s, -a * (b1 - b0) * s * s - b * (a1 - a0) * c * c])
    return points, normals / np.linalg.norm(normals, axis=1, keepdims=True)


@dataclass(frozen=True, eq=False)
class Limb:
    """One limb of a :class:`BodyModel`.

    Parameters
    ----------
    name : str
    joint : int
        Skeleton joint (bone) it moves with.
    origin : ndarray, shape (3,)
        Start point, offset from the joint's head in its rest frame (file axes).
    frame : ndarray, shape (3, 3)
        Columns: the limb's x, y, z axes in the joint's rest frame.
    length : float
    radii : ndarray, shape (2, 2)
        ``[[rx0, ry0], [rx1, ry1]]``, metres.
    """

    name: str
    joint: int
    origin: np.ndarray
    frame: np.ndarray
    length: float
    radii: np.ndarray

    def to_bone(self, points):
        """Limb coordinates (..., 3) -> offsets in the joint's rest frame (..., 3)."""
        return points @ self.frame.T + self.origin


class BodyModel:
    """Tapered cylinders on a skeleton, with fixed surface samples.

    Parameters
    ----------
    skeleton : Skeleton
    n_points : int
        Surface samples per limb (n_s).
    specs : sequence of LimbSpec
        :data:`LIMB_SPECS` by default.
    bone_map : BoneMap, optional
        For skeletons without canonical names (detected when omitted).

    Attributes
    ----------
    limbs : tuple of Limb, length L
    points, normals : ndarray, shape (L, n_points, 3)
        Samples in limb coordinates.
    local_points, local_normals : ndarray, shape (L, n_points, 3)
        The same in each limb's joint rest frame, as :meth:`PoseBatch.place` takes them.
    joints : ndarray of int, shape (L,)
        The joint of each limb.

    Raises
    ------
    RetargetError
        If the skeleton lacks a joint a limb needs.
    """

    def __init__(self, skeleton, n_points=40, specs=LIMB_SPECS, bone_map=None):
        names = canonical_names(skeleton, bone_map)
        needed = [spec.bone for spec in specs] + [stand_in(names, j, f)[0] for spec in specs
                                                  for j, f, _ in spec.start + spec.end]
        require_canonical(skeleton, names, needed, "the body model")
        limbs, pts, nrm = [], [], []
        for spec in specs:
            what = f"limb {spec.name!r}"
            j = resolve_joint(skeleton, names, spec.bone, what)
            head = skeleton.rest_positions()[j]
            start = _rest_point(skeleton, names, spec.start, what) - head
            end = _rest_point(skeleton, names, spec.end, what) - head
            length = float(np.linalg.norm(end - start))
            frame = _limb_frame((end - start) / length)
            r = np.array(spec.radius) * length
            radii = np.column_stack([r, spec.depth * r])
            limb = Limb(spec.name, j, start, frame, length, radii)
            p, n = surface_samples(radii, length, n_points)
            limbs.append(limb)
            pts.append(p)
            nrm.append(n)
        self.skeleton = skeleton
        self.n_points = int(n_points)
        self.limbs = tuple(limbs)
        self.points = np.array(pts)
        self.normals = np.array(nrm)
        self.local_points = np.array([lb.to_bone(p) for lb, p in zip(limbs, pts)])
        self.local_normals = np.array([n @ lb.frame.T for lb, n in zip(limbs, nrm)])
        self.joints = np.array([lb.joint for lb in limbs])

    @property
    def names(self):
        """tuple of str: limb names."""
        return tuple(lb.name for lb in self.limbs)

    def place(self, pose, camera_R=None, camera_t=None):
        """Surface points and normals of every limb for N poses.

        Parameters
        ----------
        pose : PoseBatch
            Must have evaluated :attr:`joints`.
        camera_R, camera_t : ndarray, optional
            World-to-camera rotation (3, 3) and translation (3,): results in
            camera coordinates.

        Returns
        -------
        points, normals : ndarray, shape (N, L, n_points, 3)
        """
        slots = np.array([pose.slot(int(j)) for j in self.joints])
        return (pose.place(slots, self.local_points, camera_R, camera_t),
                pose.directions(slots, self.local_normals, camera_R))

    def lowest_height(self, pose):
        """World height of each pose's lowest point, a vertex of a limb's rims (:meth:`rings`).

        Parameters
        ----------
        pose : PoseBatch
            Must have evaluated :attr:`joints`.

        Returns
        -------
        ndarray, shape (N,)
        """
        slots = np.array([pose.slot(int(j)) for j in self.joints])
        rims = np.stack([self.rings(i) for i in range(len(self.limbs))])
        return pose.place(slots, rims)[..., 2].min(axis=(1, 2))

    def axes(self, pose):
        """Start and end points of every limb axis.

        Returns
        -------
        ndarray, shape (N, L, 2, 3)
        """
        ends = np.array([[lb.origin, lb.to_bone(np.array([0.0, 0.0, lb.length]))] for lb in self.limbs])
        slots = np.array([pose.slot(int(j)) for j in self.joints])
        return pose.place(slots, ends)

    def rings(self, index, n_around=24):
        """The rim vertices of one limb's mesh (:meth:`mesh`): its extreme points.

        The rendered limb is the convex polyhedron spanned by these rings, so
        its lowest point, or its lowest point in an image, is one of them; the
        surface samples, spread over the side, stop short of the rims.

        Parameters
        ----------
        index : int
            Limb index.
        n_around : int
            Segments around the axis.

        Returns
        -------
        ndarray, shape (2 n_around, 3)
            The start ring, then the end ring, in the limb's joint rest frame (file axes).
        """
        limb = self.limbs[index]
        (a0, b0), (a1, b1) = limb.radii
        phi = 2 * np.pi * np.arange(n_around) / n_around
        c, s = np.cos(phi), np.sin(phi)
        ring0 = np.column_stack([a0 * c, b0 * s, np.zeros(n_around)])
        ring1 = np.column_stack([a1 * c, b1 * s, np.full(n_around, limb.length)])
        return limb.to_bone(np.vstack([ring0, ring1]))

    def mesh(self, index, n_around=24):
        """A closed triangle-and-quad mesh of one limb, for rendering.

        Parameters
        ----------
        index, n_around : int
            As :meth:`rings`.

        Returns
        -------
        vertices : ndarray, shape (V, 3)
            In the limb's joint rest frame (file axes): :meth:`rings`, then the
            two cap centres.
        faces : list of tuple of int
        uvs : list of ndarray, shape (len(face), 2)
            Per face corner: side u = angle / 2π, v = along the axis in [0, 0.8];
            the caps in [0, 0.5] x [0.8, 1] and [0.5, 1] x [0.8, 1].
        """
        limb = self.limbs[index]
        centres = limb.to_bone(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, limb.length]]))
        verts = np.vstack([self.rings(index, n_around), centres])
        phi = 2 * np.pi * np.arange(n_around) / n_around
        c, s = np.cos(phi), np.sin(phi)  # the caps' UV discs
        faces, uvs = [], []
        n = n_around
        for k in range(n):
            k1 = (k + 1) % n
            faces.append((k, k1, n + k1, n + k))
            u0, u1 = k / n, (k + 1) / n
            uvs.append(np.array([[u0, 0.0], [u1, 0.0], [u1, 0.8], [u0, 0.8]]))
        for cap, (base, centre, flip) in enumerate(((0, 2 * n, True), (n, 2 * n + 1, False))):
            cu = 0.25 + 0.5 * cap
            for k in range(n):
                ks = (k + 1) % n, k
                if not flip:
                    ks = ks[::-1]
                faces.append((centre, base + ks[0], base + ks[1]))
                uvs.append(np.array([[cu, 0.9]] + [[cu + 0.2 * c[q], 0.9 + 0.09 * s[q]] for q in ks]))
        return verts, faces, uvs
