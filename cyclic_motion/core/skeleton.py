"""The rest skeleton of a motion file and forward kinematics over batches of poses.

A :class:`Skeleton` is BVH-shaped: joints with a parent, a rest offset from the
parent (metres, file axes, all rest frames aligned with the file's axes), the
axis order of their rotation channels, and an end-site offset for leaves.
"""

from dataclasses import dataclass, replace

import numpy as np

from .errors import SequenceError
from .rotations import euler_to_matrix
from .sequence import split_channel


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint hierarchy in rest pose.

    Parameters
    ----------
    names : tuple of str, length J
        Joint names, parents before children.
    parents : ndarray of int, shape (J,)
        Parent index, -1 for the root (joint 0).
    offsets : ndarray, shape (J, 3)
        Rest offset of each joint from its parent, metres.
    orders : tuple of str, length J
        Axes of each joint's rotation channels in file order ("" for none).
    end_offsets : ndarray, shape (J, 3)
        Offset of the joint's End Site, NaN where it has none.
    unit_scale : float
        Metres per unit of the file the skeleton came from (1 for metres).
    canonical : tuple of (str, str)
        A user's bone map, (canonical joint, joint name) pairs, when one was
        given (``learn --bone-map``, ``render --bone-map``); empty otherwise,
        and the canonical joints are then detected from the names
        (:func:`cyclic_motion.core.joints.canonical_names`). Saved with the
        skeleton, so a model or footage made with a map keeps it.
    """

    names: tuple
    parents: np.ndarray
    offsets: np.ndarray
    orders: tuple
    end_offsets: np.ndarray
    unit_scale: float = 1.0
    canonical: tuple = ()

    def __post_init__(self):
        J = len(self.names)
        parents = np.asarray(self.parents, dtype=np.int64)
        if parents.shape != (J,) or (J and parents[0] != -1):
            raise SequenceError("skeleton: parents must be (J,) with the root first")
        if J and np.any(parents[1:] >= np.arange(1, J)) or np.any(parents[1:] < 0):
            raise SequenceError("skeleton: every joint's parent must come before it")
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", np.asarray(self.offsets, dtype=np.float64).reshape(J, 3))
        object.__setattr__(self, "end_offsets", np.asarray(self.end_offsets, dtype=np.float64).reshape(J, 3))
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "orders", tuple(self.orders))
        canonical = tuple((str(c), str(n)) for c, n in (self.canonical.items() if isinstance(self.canonical, dict)
                                                          else self.canonical))
        unknown = [n for _, n in canonical if n not in self.names]
        if unknown:
            raise SequenceError(f"skeleton: the bone map names joints it does not have: {unknown[:5]}")
        object.__setattr__(self, "canonical", canonical)

    @property
    def n_joints(self):
        """int: number of joints J."""
        return len(self.names)

    def index(self, name):
        """Index of joint ``name``; raises SequenceError if absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise SequenceError(f"skeleton has no joint {name!r}") from None

    def children(self, j):
        """list of int: the children of joint ``j``."""
        return [int(c) for c in np.nonzero(self.parents == j)[0]]

    def rest_positions(self):
        """Rest-pose joint positions.

        Returns
        -------
        ndarray, shape (J, 3)
            Metres, file axes, root at its offset.
        """
        pos = np.zeros((self.n_joints, 3))
        for j in range(self.n_joints):
            p = self.parents[j]
            pos[j] = self.offsets[j] + (pos[p] if p >= 0 else 0.0)
        return pos

    def rest_tails(self):
        """Where each joint's bone ends in rest pose, the way Blender's BVH importer puts it.

        A joint with one child ends at the child; with several, at their mean;
        a leaf at its End Site (or 10 % of the unit above the head without one).

        Returns
        -------
        ndarray, shape (J, 3)
        """
        heads = self.rest_positions()
        tails = np.empty_like(heads)
        for j in range(self.n_joints):
            kids = self.children(j)
            if len(kids) == 1:
                tails[j] = heads[kids[0]]
            elif kids:
                tails[j] = heads[kids].mean(axis=0)
            elif np.all(np.isfinite(self.end_offsets[j])):
                tails[j] = heads[j] + self.end_offsets[j]
            else:
                tails[j] = heads[j]
            if np.linalg.norm(tails[j] - heads[j]) <= 1e-3 * self.unit_scale:
                tails[j] = heads[j] + np.array([0.0, 0.1 * self.unit_scale, 0.0])
        return tails

    def channels(self):
        """list of str: the rotation channel names of every non-root joint, in file order."""
        out = []
        for j in range(1, self.n_joints):
            out.extend(f"{self.names[j]}:{a}rotation" for a in self.orders[j])
        return out

    def with_canonical(self, canonical):
        """A copy of the skeleton carrying a bone map (``{canonical: joint name}``)."""
        return replace(self, canonical=tuple(dict(canonical).items()))

    def to_arrays(self, prefix="skeleton_"):
        """The skeleton as a dict of numpy arrays (for NPZ files)."""
        out = {
            prefix + "names": np.array(self.names, dtype=str),
            prefix + "parents": self.parents.copy(),
            prefix + "offsets": self.offsets.copy(),
            prefix + "orders": np.array(self.orders, dtype=str),
            prefix + "end_offsets": self.end_offsets.copy(),
            prefix + "unit_scale": np.float64(self.unit_scale),
        }
        if self.canonical:
            out[prefix + "canonical"] = np.array(self.canonical, dtype=str)
        return out

    @classmethod
    def from_arrays(cls, arrays, prefix="skeleton_"):
        """Inverse of :meth:`to_arrays`; returns None if the keys are absent."""
        if prefix + "names" not in arrays:
            return None
        return cls(
            names=tuple(str(n) for n in np.asarray(arrays[prefix + "names"]).tolist()),
            parents=np.asarray(arrays[prefix + "parents"]),
            offsets=np.asarray(arrays[prefix + "offsets"], dtype=np.float64),
            orders=tuple(str(o) for o in np.asarray(arrays[prefix + "orders"]).tolist()),
            end_offsets=np.asarray(arrays[prefix + "end_offsets"], dtype=np.float64),
            unit_scale=float(arrays.get(prefix + "unit_scale", 1.0)),
            canonical=tuple(tuple(str(x) for x in pair) for pair in
                            np.asarray(arrays.get(prefix + "canonical", np.zeros((0, 2), dtype=str))).tolist()),
        )


def local_rotations(skeleton, sequence):
    """Per-joint local rotation matrices of every frame of a sequence.

    Joints without channels in the sequence keep their rest orientation; the
    root takes ``sequence.root_rotation`` (identity if absent).

    Parameters
    ----------
    skeleton : Skeleton
    sequence : MotionSequence
        Its channels name joints of ``skeleton``.

    Returns
    -------
    ndarray, shape (T, J, 3, 3)
        NaN where an angle of that joint is missing.
    """
    T, J = sequence.n_frames, skeleton.n_joints
    R = np.broadcast_to(np.eye(3), (T, J, 3, 3)).copy()
    by_bone = {}
    for i, c in enumerate(sequence.channels):
        bone, axis = split_channel(c)
        by_bone.setdefault(bone, ([], ""))
        cols, axes = by_bone[bone]
        by_bone[bone] = (cols + [i], axes + axis)
    for bone, (cols, axes) in by_bone.items():
        j = skeleton.index(bone)
        R[:, j] = euler_to_matrix(sequence.angles[:, cols], axes)
    if sequence.root_rotation is not None:
        R[:, 0] = euler_to_matrix(sequence.root_rotation, sequence.rotation_order)
    return R


def forward_kinematics(skeleton, rotations, root_position=None):
    """World rotations and positions of every joint, vectorised over a batch.

    Parameters
    ----------
    skeleton : Skeleton
    rotations : ndarray, shape (N, J, 3, 3)
        Local rotation of each joint relative to its parent (root: to world).
    root_position : ndarray, shape (N, 3), optional
        World position of the root; its rest offset if omitted.

    Returns
    -------
    world_rotations : ndarray, shape (N, J, 3, 3)
    positions : ndarray, shape (N, J, 3)
    """
    rotations = np.asarray(rotations)
    N, J = rotations.shape[:2]
    G = np.empty_like(rotations)
    P = np.empty((N, J, 3), dtype=rotations.dtype)
    G[:, 0] = rotations[:, 0]
    P[:, 0] = skeleton.offsets[0] if root_position is None else root_position
    offsets = skeleton.offsets.astype(rotations.dtype)
    for j in range(1, J):
        p = skeleton.parents[j]
        G[:, j] = G[:, p] @ rotations[:, j]
        P[:, j] = P[:, p] + G[:, p] @ offsets[j]
    return G, P

