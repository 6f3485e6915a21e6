"""Canonical joints of a skeleton found from its joint names and hierarchy.

The fallback when no bone-map preset fits (:func:`cyclic_motion.core.joints.canonical_names`
takes whichever resolves more of the anatomy). A name is cut into lower-case
words (``LeftUpLeg`` -> left, up, leg; ``UpperLeg_L`` -> upper, leg, l;
``DEF-thigh.L.001`` -> thigh, l; ``Bip01 L Thigh`` -> bip, l, thigh), namespaces
and Rigify ``DEF-``/``ORG-`` prefixes dropped. A side word (``l``, ``r``,
``left``, ``right``) gives the side, the rest the body part (:data:`LIMB_PARTS`);
of several joints of one part and side (Rigify's twist segments ``thigh.L``,
``thigh.L.001``) the one nearest the root is taken.

The spine is found by the hierarchy, not the names, since its joints are named
every way (Spine/Spine1/Spine2, Spine/Chest, spine.001...): on the path from the
hips to the head, ``LowerBack`` is the first joint, ``Spine1`` the one the arms
branch from, ``Spine`` the one between them, ``Neck`` the first after the branch
(or a joint named neck), ``Neck1`` one between the neck and the head.
"""

import re

from .bone_maps import BoneMap

_WORDS = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")
_SIDES = {"l": "Left", "left": "Left", "r": "Right", "right": "Right"}

#: Body part words (after the side and digits are removed) -> canonical joint without its side.
LIMB_PARTS = {
    "UpLeg": ("upleg", "upperleg", "thigh", "uleg", "femur"),
    "Leg": ("leg", "lowerleg", "shin", "calf", "knee", "lleg", "lowleg", "tibia"),
    "Foot": ("foot", "ankle"),
    "ToeBase": ("toebase", "toe", "toes", "ball"),
    "Shoulder": ("shoulder", "clavicle", "collar", "clav"),
    "Arm": ("arm", "upperarm", "uparm", "humerus"),
    "ForeArm": ("forearm", "lowerarm", "elbow", "lowarm", "loarm"),
    "Hand": ("hand", "wrist"),
    "HandIndex1": ("handindex", "index", "indexfinger"),
}
_HIPS = ("hips", "pelvis", "hip")
_HEAD = ("head",)
_NECK = ("neck",)


def split_name(name):
    """(side "Left"/"Right"/None, body-part word) of a joint name."""
    base = name.split(":")[-1]
    for prefix in ("DEF-", "ORG-"):
        if base.startswith(prefix):
            base = base[len(prefix):]
    words = [w.lower() for w in _WORDS.findall(base)]
    sides = [_SIDES[w] for w in words if w in _SIDES]
    if words and words[0] == "bip":  # 3ds Max Biped: "Bip01 L Thigh"
        words = words[1:]
    part = "".join(w for w in words if w not in _SIDES and not w.isdigit())
    return (sides[0] if len(sides) == 1 else None), part


def _depths(parents):
    depth = [0] * len(parents)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    return depth


def _ancestors(parents, j):
    out = []
    while j >= 0:
        out.append(j)
        j = parents[j]
    return out[::-1]


def pattern_bone_map(names, parents):
    """The canonical joints of a skeleton by name pattern and hierarchy.

    Parameters
    ----------
    names : sequence of str
    parents : sequence of int
        Parent index of each joint, -1 for the root (parents before children).

    Returns
    -------
    BoneMap
        Only the canonical joints found.
    """
    names, parents = list(names), [int(p) for p in parents]
    depth = _depths(parents)
    split = [split_name(n) for n in names]
    bones = {}

    def shallowest(candidates):
        return min(candidates, key=lambda j: depth[j]) if candidates else None

    for side in ("Left", "Right"):
        parts = {j: p for j, (s, p) in enumerate(split) if s == side}
        found = {}
        for canon, words in LIMB_PARTS.items():
            j = shallowest([j for j, p in parts.items() if p in words])
            if j is not None:
                found[canon] = j
        # 3dsMax names: LeftHip is the thigh, LeftShoulder the upper arm when a collar is named.
        if "UpLeg" not in found:
            j = shallowest([j for j, p in parts.items() if p == "hip"])
            if j is not None:
                found["UpLeg"] = j
        collar = shallowest([j for j, p in parts.items() if p in ("collar", "clavicle", "clav")])
        shoulder = shallowest([j for j, p in parts.items() if p == "shoulder"])
        if collar is not None and shoulder is not None:
            found["Shoulder"] = collar
            found.setdefault("Arm", shoulder)
        for canon, j in found.items():
            bones[side + canon] = names[j]

    centre = {j: p for j, (s, p) in enumerate(split) if s is None}
    hips = shallowest([j for j, p in centre.items() if p in _HIPS])
    hips = 0 if hips is None else hips
    bones["Hips"] = names[hips]
    head = shallowest([j for j, p in centre.items() if p in _HEAD and hips in _ancestors(parents, j)])
    if head is None:
        return BoneMap("detected by name pattern", bones)
    bones["Head"] = names[head]
    path = _ancestors(parents, head)
    path = path[path.index(hips):]
    inner = path[1:-1]  # between the hips and the head
    if not inner:
        return BoneMap("detected by name pattern", bones)
    bones["LowerBack"] = names[inner[0]]
    arms = [names.index(bones[s + c]) for s in ("Left", "Right") for c in ("Shoulder", "Arm") if s + c in bones]
    branch = None
    for j in arms:
        up = [a for a in _ancestors(parents, j) if a in inner]
        if up:
            branch = up[-1] if branch is None else min(branch, up[-1], key=inner.index)
    if branch is not None:
        bones["Spine1"] = names[branch]
        b = inner.index(branch)
        if b >= 2:
            bones["Spine"] = names[inner[1]]
        after = inner[b + 1:]
    else:
        after = []
    necks = [j for j in inner if centre.get(j) in _NECK]
    neck = necks[0] if necks else (after[0] if after else None)
    if neck is not None:
        bones["Neck"] = names[neck]
        rest = inner[inner.index(neck) + 1:]
        if rest:
            bones["Neck1"] = names[rest[0]]
    return BoneMap("detected by name pattern", bones)
