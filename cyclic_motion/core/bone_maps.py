"""Bone-name maps between rigs.

A bone map is a JSON file ``{"name": ..., "description": ..., "bones": {canonical: rig_name}}``.
Canonical names are the CMU MotionBuilder names of the cgspeed BVH conversion
(``Hips``, ``LeftUpLeg``, ``LeftLeg``, ...). Presets ship in
``cyclic_motion/data/bone_maps/``; users save their own maps in the same format.

Rig names match exactly, or after dropping a namespace (``mixamorig1:Hips`` matches
``mixamorig:Hips``) or a Rigify ``DEF-``/``ORG-`` prefix.
"""

import json
import os
import pathlib
from dataclasses import dataclass, field

from .atomic import atomic_write
from .errors import RetargetError

PRESET_DIR = pathlib.Path(__file__).resolve().parents[1] / "data" / "bone_maps"


def _key(name):
    """Name without namespace and Rigify prefix; a namespaced name keeps a marker
    so that ``mixamorig:Hips`` matches ``mixamorig1:Hips`` but not a plain ``Hips``."""
    base = name.split(":")[-1]
    if ":" in name:
        base = ":" + base
    for prefix in ("DEF-", "ORG-"):
        if base.startswith(prefix):
            base = base[len(prefix) :]
    return base


@dataclass(frozen=True)
class BoneMap:
    """Canonical joint name -> rig bone name.

    Parameters
    ----------
    name : str
    bones : dict of str to str
    description : str
    path : str
        File it was read from.
    """

    name: str
    bones: dict = field(default_factory=dict)
    description: str = ""
    path: str = ""

    def resolve(self, rig_names):
        """Map canonical names to the bones of a rig that exist.

        Parameters
        ----------
        rig_names : iterable of str
            The rig's bone names.

        Returns
        -------
        dict of str to str
            canonical -> actual rig bone name, only for bones found.
        """
        rig_names = list(rig_names)
        exact = set(rig_names)
        by_key = {}
        # A generated Rigify rig has DEF-thigh.L and ORG-thigh.L: the deform bone is the joint.
        for n in sorted(rig_names, key=lambda n: not n.split(":")[-1].startswith("DEF-")):
            by_key.setdefault(_key(n), n)
        out = {}
        for canon, rig in self.bones.items():
            if rig in exact:
                out[canon] = rig
            elif _key(rig) in by_key:
                out[canon] = by_key[_key(rig)]
        return out

    def to_json(self):
        """dict: the JSON form."""
        return {"name": self.name, "description": self.description, "bones": dict(self.bones)}


def load_bone_map(path):
    """Read a bone-map JSON file.

    Raises
    ------
    RetargetError
        If the file is missing, not JSON, or not of the bone-map form.
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except FileNotFoundError:
        raise RetargetError(f"{path}: bone map file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RetargetError(f"{path}: not a JSON bone map ({exc})") from None
    bones = data.get("bones") if isinstance(data, dict) else None
    if not isinstance(bones, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in bones.items()):
        raise RetargetError(f"{path}: a bone map needs \"bones\": {{canonical name: rig bone name}}")
    bones = {k: v for k, v in bones.items() if v}  # an empty name leaves the joint unmapped
    rig = list(bones.values())
    dup = sorted({v for v in rig if rig.count(v) > 1})
    if dup:
        raise RetargetError(f"{path}: rig bone(s) {dup} mapped twice")
    return BoneMap(str(data.get("name", pathlib.Path(path).stem)), dict(bones), str(data.get("description", "")), path)


def save_bone_map(bone_map, path):
    """Write a bone map as JSON, atomically."""
    with atomic_write(path, "w") as fh:
        json.dump(bone_map.to_json(), fh, indent=2)
        fh.write("\n")


def presets():
    """dict of str to BoneMap: the shipped presets by file stem, sorted."""
    return {p.stem: load_bone_map(p) for p in sorted(PRESET_DIR.glob("*.json"))}


def detect_bone_map(names):
    """The preset that matches most of ``names``.

    Parameters
    ----------
    names : iterable of str

    Returns
    -------
    key : str or None
        Preset id, None if no preset matches two or more bones.
    bone_map : BoneMap or None
    matched : int
    """
    names = list(names)
    best = (None, None, 0)
    for key, bm in presets().items():
        n = len(bm.resolve(names))
        if n > best[2]:
            best = (key, bm, n)
    return best if best[2] >= 2 else (None, None, 0)


def correspondence(source_names, target_names, source_map=None, target_map=None):
    """Which source joint drives each target bone.

    Parameters
    ----------
    source_names, target_names : sequence of str
    source_map, target_map : BoneMap, optional
        Detected from the names when omitted.

    Returns
    -------
    dict of str to str
        target bone name -> source joint name.

    Raises
    ------
    RetargetError
        If no bone of the target matches the source.
    """
    source_names, target_names = list(source_names), list(target_names)
    if source_map is None:
        source_map = detect_bone_map(source_names)[1]
    if target_map is None:
        target_map = detect_bone_map(target_names)[1]
    via = {}
    if source_map is not None and target_map is not None:
        src = source_map.resolve(source_names)
        tgt = target_map.resolve(target_names)
        via = {tgt[c]: src[c] for c in tgt if c in src}
    def plain(n):
        return _key(n).lstrip(":")

    src_keys = {plain(n): n for n in source_names}
    same = {t: src_keys[plain(t)] for t in target_names if plain(t) in src_keys}
    result = via if len(via) >= len(same) else same
    if not result:
        raise RetargetError(
            "no bone of the target matches the source: "
            f"target bones start {target_names[:4]}, source joints {source_names[:4]}; choose or edit a bone map"
        )
    return result
