"""BVH motion files: reader and writer.

Reading follows the file, not assumptions: the channel order of every joint
comes from its ``CHANNELS`` line; CRLF, LF, CR and mixed line endings and tabs
are accepted; calibration frames (a T-pose or an all-zero frame at the start or
end, as in CMU files) are found by detection, see :func:`calibration_frames`.
Interior all-zero frames are marked missing. Angles are converted to radians and
unwrapped in time; lengths are converted to metres (see :data:`UNITS`).

The parser is iterative and never trusts a declared count for allocation, so
hostile input (huge ``Frames:``, deep nesting, long lines) costs time and
memory proportional to the file's size only.
"""

import os

import numpy as np

from .errors import MocapFormatError
from .files import read_bytes
from .rotations import euler_to_matrix, matrix_to_euler, nan_unwrap
from .sequence import MotionSequence, channel_name
from .skeleton import Skeleton

#: Metres per file unit for the units :func:`detect_unit_scale` chooses from.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.056444}

#: Typical length along the bones from the hips to a leaf's tip (:func:`detect_unit_scale`).
_TYPICAL_REACH_M = 1.0

#: A position channel that varies by no more than this over the take (file units) is constant.
_STATIC_TOL = 1e-5
#: How far a non-root joint's position channels may move it from their median, as a fraction
#: of its bone (of the median bone for a zero-length one), before the file is refused: the
#: median stands in for them (skeletons here have fixed bones), within this of Blender's heads.
STRETCH_LIMIT = 0.05

_POSITION = {"Xposition": "X", "Yposition": "Y", "Zposition": "Z"}
_ROTATION = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
_MAX_JOINTS = 10000


class _Joint:
    __slots__ = ("name", "parent", "offset", "channels", "end", "line")

    def __init__(self, name, parent, line):
        self.name, self.parent, self.line = name, parent, line
        self.offset = None
        self.channels = []
        self.end = None


def _decode(data, path):
    if b"\x00" in data[:65536]:
        raise MocapFormatError("not a BVH text file (binary data)", path)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        try:
            return data.decode("latin-1")
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes anything
            raise MocapFormatError("not a BVH text file (undecodable)", path) from None


def _floats(tokens, path, line, what):
    try:
        vals = [float(t) for t in tokens]
    except ValueError:
        raise MocapFormatError(f"{what}: non-numeric value in {' '.join(tokens)!r}", path, line) from None
    if not all(np.isfinite(vals)):
        raise MocapFormatError(f"{what}: value is not finite in {' '.join(tokens)!r}", path, line)
    return vals


def _parse_hierarchy(lines, path):
    """Parse HIERARCHY up to MOTION; return (joints, index of the MOTION line)."""
    joints = []
    joint_names = set()
    stack = []  # open blocks: a _Joint or "end" (End Site)
    pending = None  # joint or "end" declared, its "{" not yet seen
    seen_root = False
    n = 0
    for n, raw in enumerate(lines):
        toks = raw.split()
        if not toks:
            continue
        ln = n + 1
        key = toks[0]
        if n == 0 or not seen_root and key == "HIERARCHY":
            if key != "HIERARCHY":
                raise MocapFormatError("not a BVH file: first line must be HIERARCHY", path, ln)
            if len(toks) > 1:
                raise MocapFormatError(f"unexpected text after HIERARCHY: {' '.join(toks[1:])!r}", path, ln)
            continue
        while toks:
            key = toks[0]
            if key in ("ROOT", "JOINT"):
                if pending is not None:
                    raise MocapFormatError(f"{key} before the '{{' of the previous joint", path, ln)
                if key == "ROOT" and (seen_root or stack):
                    raise MocapFormatError("only one ROOT is supported", path, ln)
                if key == "JOINT" and not (stack and isinstance(stack[-1], _Joint)):
                    raise MocapFormatError("JOINT outside a joint block", path, ln)
                if len(toks) < 2:
                    raise MocapFormatError(f"{key} without a name", path, ln)
                name = toks[1]
                if len(joints) >= _MAX_JOINTS:
                    raise MocapFormatError(f"more than {_MAX_JOINTS} joints", path, ln)
                if name in joint_names:
                    raise MocapFormatError(f"joint name {name!r} used twice", path, ln)
                joint_names.add(name)
                parent = stack[-1] if stack else None
                joint = _Joint(name, parent, ln)
                joints.append(joint)
                pending = joint
                seen_root = True
                toks = toks[2:]
            elif key == "End":
                if len(toks) < 2 or toks[1] != "Site":
                    raise MocapFormatError("'End' must be followed by 'Site'", path, ln)
                if not (stack and isinstance(stack[-1], _Joint)):
                    raise MocapFormatError("End Site outside a joint block", path, ln)
                pending = ("end", stack[-1])
                toks = toks[2:]
            elif key == "{":
                if pending is None:
                    raise MocapFormatError("'{' without ROOT, JOINT or End Site", path, ln)
                stack.append(pending)
                pending = None
                toks = toks[1:]
            elif key == "}":
                if not stack:
                    raise MocapFormatError("unbalanced '}'", path, ln)
                block = stack.pop()
                if isinstance(block, _Joint) and block.offset is None:
                    raise MocapFormatError(f"joint {block.name!r} has no OFFSET", path, block.line)
                toks = toks[1:]
            elif key == "OFFSET":
                if not stack:
                    raise MocapFormatError("OFFSET outside a block", path, ln)
                vals = _floats(toks[1:4], path, ln, "OFFSET")
                if len(vals) != 3:
                    raise MocapFormatError("OFFSET needs 3 numbers", path, ln)
                block = stack[-1]
                if isinstance(block, _Joint):
                    block.offset = vals
                else:
                    block[1].end = vals
                toks = toks[4:]
            elif key == "CHANNELS":
                if not (stack and isinstance(stack[-1], _Joint)):
                    raise MocapFormatError("CHANNELS outside a joint block", path, ln)
                try:
                    count = int(toks[1])
                except (IndexError, ValueError):
                    raise MocapFormatError("CHANNELS needs a count", path, ln) from None
                names = toks[2 : 2 + count]
                if count < 0 or len(names) != count:
                    raise MocapFormatError(f"CHANNELS says {count} but lists {len(names)}", path, ln)
                for c in names:
                    if c not in _POSITION and c not in _ROTATION:
                        raise MocapFormatError(f"unknown channel {c!r} of joint {stack[-1].name!r}", path, ln)
                if len(set(names)) != len(names):
                    raise MocapFormatError(f"repeated channel in {' '.join(names)!r}", path, ln)
                stack[-1].channels = names
                toks = toks[2 + count :]
            elif key == "MOTION":
                if stack or pending is not None:
                    raise MocapFormatError("MOTION before the hierarchy is closed (missing '}')", path, ln)
                if not joints:
                    raise MocapFormatError("no ROOT joint in HIERARCHY", path, ln)
                return joints, n
            else:
                raise MocapFormatError(f"unexpected {key!r} in HIERARCHY", path, ln)
    if not joints:
        raise MocapFormatError("not a BVH file: no HIERARCHY", path, 1 if lines else None)
    raise MocapFormatError("truncated: no MOTION section", path, n + 1)


def _parse_motion_header(lines, start, path):
    """Parse ``Frames:`` and ``Frame Time:``; return (frames, frame_time, first data line index)."""
    values = {}
    n = start + 1
    for key in ("Frames:", "Frame Time:"):
        while n < len(lines) and not lines[n].strip():
            n += 1
        if n >= len(lines):
            raise MocapFormatError(f"truncated: no '{key}' line", path, n)
        line = " ".join(lines[n].split())  # tabs or runs of spaces between words
        if not line.startswith(key):
            raise MocapFormatError(f"expected '{key}', found {line[:40]!r}", path, n + 1)
        text = line[len(key) :].strip()
        try:
            values[key] = int(text) if key == "Frames:" else float(text)
        except ValueError:
            raise MocapFormatError(f"'{key}' value {text[:40]!r} is not a number", path, n + 1) from None
        n += 1
    frames, frame_time = values["Frames:"], values["Frame Time:"]
    if frames <= 0:
        raise MocapFormatError("empty MOTION section (Frames: 0)", path, start + 2)
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise MocapFormatError(f"Frame Time must be positive, got {frame_time}", path, start + 3)
    return frames, frame_time, n


def _parse_frames(lines, first, n_channels, frames, path):
    """Parse the frame lines into an (F, C) array, checking every line."""
    rows = []
    line_numbers = []
    for n in range(first, len(lines)):
        toks = lines[n].split()
        if not toks:
            continue
        if len(toks) != n_channels:
            raise MocapFormatError(
                f"frame {len(rows)}: {len(toks)} values, the hierarchy has {n_channels} channels", path, n + 1
            )
        rows.append(toks)
        line_numbers.append(n + 1)
        if len(rows) > frames:
            raise MocapFormatError(f"more frame lines than 'Frames: {frames}'", path, n + 1)
    if not rows:
        raise MocapFormatError("empty MOTION section (no frame lines)", path, first + 1)
    if len(rows) < frames:
        raise MocapFormatError(f"truncated: 'Frames: {frames}' but only {len(rows)} frame lines", path, len(lines))
    try:
        data = np.array(rows, dtype=np.float64)
    except ValueError:
        for toks, ln in zip(rows, line_numbers):
            for k, t in enumerate(toks):
                try:
                    float(t)
                except ValueError:
                    raise MocapFormatError(f"non-numeric value {t[:30]!r} in column {k + 1}", path, ln) from None
        raise  # pragma: no cover
    bad = ~np.isfinite(data)
    if bad.any():
        r, k = np.argwhere(bad)[0]
        raise MocapFormatError(f"value {rows[r][k]!r} in column {k + 1} is not finite", path, line_numbers[r])
    return data


def calibration_frames(data, rotation_cols, factor=8.0, floor_deg=2.0):
    """Find calibration frames at the ends of a take, and interior all-zero frames.

    Walking inward from each end, an all-zero frame is calibration, and so is a
    frame whose pose differs from the next non-zero frame by more than
    ``factor`` times the take's median frame-to-frame change (and more than
    ``floor_deg``): a T-pose recorded before the motion is a jump, not motion.
    The change between two frames is the mean absolute difference over the
    rotation channels (wrapped to 180 degrees), so that one noisy channel does
    not count as a jump.

    Parameters
    ----------
    data : ndarray, shape (F, C)
        Raw channel values (degrees for rotations).
    rotation_cols : ndarray of int
        Columns that are rotations.
    factor, floor_deg : float
        Jump threshold.

    Returns
    -------
    start, stop : int
        Frames ``start:stop`` are motion.
    zero_rows : ndarray of int
        Interior all-zero frames (to be marked missing).
    """
    F = data.shape[0]
    zero = np.all(data == 0.0, axis=1)
    rot = data[:, rotation_cols]
    if F < 3 or rot.shape[1] == 0:
        return 0, F, np.nonzero(zero)[0]

    def change(a, b):
        d = np.abs(rot[a] - rot[b]) % 360.0
        return float(np.minimum(d, 360.0 - d).mean())

    nonzero = np.nonzero(~zero)[0]
    steps = [change(a, b) for a, b in zip(nonzero[:-1], nonzero[1:])]
    thresh = max(factor * float(np.median(steps)) if steps else 0.0, floor_deg)

    def walk(order):
        # order: frame indices from one end inward; returns how many are calibration.
        count = 0
        for n, t in enumerate(order[:-2]):
            if zero[t]:
                count = n + 1
                continue
            nxt = next((u for u in order[n + 1 :] if not zero[u]), None)
            if nxt is None or change(t, nxt) <= thresh:
                break
            count = n + 1
        return count

    frames = np.arange(F)
    start = walk(frames)
    stop = F - walk(frames[::-1][: F - start])
    if stop - start < 2:
        start, stop = 0, F
    interior = np.nonzero(zero[start:stop])[0] + start
    return start, stop, interior


def trim_calibration(sequence):
    """A motion without the calibration frames at its ends (:func:`calibration_frames`).

    For motion that did not come through :func:`parse_bvh`, e.g. an action made
    by Blender's own BVH importer, which keys the T-pose CMU records before the
    walk as frame 1: left in, that one pose shortens the learnt stride by 4 %.
    A frame with every value missing counts as the all-zero frame a BVH file
    has there; other missing values count as the channel's median, so a gap
    at an end is not a jump.

    Parameters
    ----------
    sequence : MotionSequence
        Angles in radians.

    Returns
    -------
    MotionSequence
        ``sequence`` itself when nothing is trimmed, else the kept frames with a note.
    """
    deg = np.degrees(sequence.angles)
    gap = np.isnan(deg)
    if gap.any():
        seen = ~gap.all(axis=0)
        median = np.zeros(deg.shape[1])
        median[seen] = np.nanmedian(deg[:, seen], axis=0)
        deg = np.where(gap, median, deg)
        deg[gap.all(axis=1)] = 0.0
    start, stop, _ = calibration_frames(deg, np.arange(deg.shape[1]))
    if start == 0 and stop == sequence.n_frames:
        return sequence
    out = sequence.frames(start, stop)
    out.notes = list(sequence.notes) + [f"trimmed {start} calibration frame(s) at the start and "
                                        f"{sequence.n_frames - stop} at the end"]
    return out


def snap_fps(fps, rel=1e-4):
    """The frame rate a rounded ``Frame Time`` stands for.

    ``Frame Time: .0083333`` is 120.0048 fps as written but means 120: snap to
    the nearest whole or NTSC rate (23.976, 29.97, 59.94) within ``rel``.
    """
    candidates = [round(fps)] + [n * 1000 / 1001 for n in (24, 30, 60, 120)]
    best = min(candidates, key=lambda c: abs(c - fps))
    return float(best) if best > 0 and abs(best - fps) <= rel * fps else float(fps)


def _leaf_reaches(skeleton):
    """Length along the bones from the root's head to every leaf's tip (End Site).

    The root's own offset is a placement, not a bone, so it does not count.

    Returns
    -------
    ndarray, shape (n_leaves,)
        File units.
    """
    sk = skeleton
    reach = np.zeros(sk.n_joints)
    for j in range(1, sk.n_joints):
        reach[j] = reach[sk.parents[j]] + np.linalg.norm(sk.offsets[j])
    leaves = [j for j in range(sk.n_joints) if not sk.children(j)]
    ends = np.linalg.norm(np.nan_to_num(sk.end_offsets[leaves]), axis=1)
    return reach[leaves] + ends


def detect_unit_scale(skeleton_in_file_units):
    """Guess metres per file unit from a human skeleton's bone lengths.

    The measure is the median, over the leaves, of the length along the bones
    from the root (the hips) to the leaf's tip: on a human it is about 1 m
    whatever the rest pose (T-pose, A-pose, lying, Y- or Z-up) and whatever
    the number of finger or toe leaves (the 31 CMU skeletons: 0.91-0.99 m;
    legs 0.9-1.0, hands and finger tips 1.1-1.2, head 0.5). Of :data:`UNITS`
    the unit that brings it closest to 1 m on a log scale is chosen; adjacent
    units differ by a factor of 2.2 or more, so a skeleton from 0.67 to 1.5
    times that typical reach gets the right unit.

    Parameters
    ----------
    skeleton_in_file_units : Skeleton
        A static helper root above the hips already removed (as
        :func:`parse_bvh` does), so that its offset is not counted.

    Returns
    -------
    scale : float
    unit : str
        Key of :data:`UNITS`.
    """
    reaches = _leaf_reaches(skeleton_in_file_units)
    reach = float(np.median(reaches)) if len(reaches) else 0.0
    if not reach > 0:
        return 1.0, "m"
    unit = min(UNITS, key=lambda u: abs(np.log(reach * UNITS[u] / _TYPICAL_REACH_M)))
    return UNITS[unit], unit


def _joint_columns(joints):
    """The data column of every channel.

    Returns
    -------
    positions : list of dict
        Per joint, axis ("X", "Y", "Z") -> column of its position channels.
    rotations : list of list of (str, int)
        Per joint, (axis, column) of its rotation channels in file order.
    n_channels : int
    """
    positions, rotations, col = [], [], 0
    for j in joints:
        pos, rot = {}, []
        for c in j.channels:
            if c in _POSITION:
                pos[_POSITION[c]] = col
            else:
                rot.append((_ROTATION[c], col))
            col += 1
        positions.append(pos)
        rotations.append(rot)
    return positions, rotations, col


def _positions(data, columns):
    """(T, 3) values of a joint's position channels; 0 on an axis without one, as Blender reads them."""
    out = np.zeros((data.shape[0], 3))
    for axis, c in columns.items():
        out[:, "XYZ".index(axis)] = data[:, c]
    return out


def _spread(values):
    """Largest range over time of any column of ``values`` (T, k), missing rows ignored."""
    rows = values[~np.isnan(values).any(axis=1)]
    return float(np.ptp(rows, axis=0).max()) if rows.size else 0.0


def _rotation_matrices(data, rotations):
    """(T, 3, 3) local rotation of a joint from its rotation channels (identity without)."""
    axes = "".join(a for a, _ in rotations)
    return euler_to_matrix(np.deg2rad(data[:, [c for _, c in rotations]]), axes)


def _hoist_helper_roots(joints, data, positions, rotations):
    """Fold helper roots above the body into the body's root.

    A root with one child whose position channels carry the motion (a static
    ``joint_Root`` above ``Hips``, or a moving ground marker above hips that
    move relative to it) is not a body part: the child becomes the root, its
    world position and rotation being what Blender's importer gives its head
    and bone (parent's frame composed with the child's channels). Repeated
    while it applies.

    Returns
    -------
    k : int
        Number of leading joints dropped (0: none).
    root_position : ndarray, shape (T, 3), or None
        World position of the new root, file units (None when ``k`` is 0).
    root_matrix : ndarray, shape (T, 3, 3), or None
        World rotation of the new root; None when the dropped joints never
        rotate (the new root's own channels then stand as they are).
    """
    k, A, a = 0, None, None  # world rotation and position of the dropped joints' last frame
    while True:
        kids = [i for i in range(k + 1, len(joints)) if joints[i].parent is joints[k]]
        if len(kids) != 1 or not positions[kids[0]]:
            break
        c = kids[0]
        own = [col for col in positions[k].values()] + [col for _, col in rotations[k]]
        static = _spread(data[:, own]) <= _STATIC_TOL if own else True
        if not (static or _spread(_positions(data, positions[c])) > _STATIC_TOL):
            break
        head = _positions(data, positions[k]) if positions[k] else np.tile(joints[k].offset, (data.shape[0], 1))
        R = _rotation_matrices(data, rotations[k])
        if A is not None:
            head = a + np.einsum("tij,tj->ti", A, head)
            R = A @ R
        A, a, k = R, head, c
    if k == 0:
        return 0, None, None
    root_position = a + np.einsum("tij,tj->ti", A, _positions(data, positions[k]))
    identity = np.all(A[~np.isnan(A).any(axis=(1, 2))] == np.eye(3))
    root_matrix = None if identity else A @ _rotation_matrices(data, rotations[k])
    return k, root_position, root_matrix


def parse_bvh(text, path="<string>", scale=None, trim=True):
    """Parse BVH text into a :class:`MotionSequence` with its skeleton.

    Position channels are read on every joint, as Blender's ``import_anim.bvh``
    applies them: they replace the joint's OFFSET (0 on an axis without a
    channel), so a translated joint moves its subtree. A helper root above the
    body (a static ``joint_Root`` above ``Hips``) is folded into the body's
    root, so root motion is the hips' motion (:func:`_hoist_helper_roots`).
    Position channels of other joints that are constant over the take become
    the bone's offset, which is exact. Skeletons here have fixed bones, so
    varying ones (jitter, a slightly stretching bone) are taken at their
    median, with a note, as long as they stay within :data:`STRETCH_LIMIT` of
    the bone's length; a joint moved further (a bone that really changes
    length, which ``import_anim.bvh`` would key frame by frame) is refused.

    Parameters
    ----------
    text : str
        File content.
    path : str
        Name used in error messages and ``source``.
    scale : float, optional
        Metres per file unit; detected from the skeleton if None
        (:func:`detect_unit_scale`).
    trim : bool
        Drop calibration frames at the ends (:func:`calibration_frames`).

    Returns
    -------
    MotionSequence
        ``angles`` over every rotation channel of the non-root joints, the root's
        rotation and position separately; ``skeleton`` set; ``notes`` say what
        was trimmed, folded or detected.

    Raises
    ------
    MocapFormatError
        With the file and line of the problem.
    """
    lines = text.splitlines()
    joints, motion_line = _parse_hierarchy(lines, path)
    frames, frame_time, first = _parse_motion_header(lines, motion_line, path)
    positions, rotations, n_channels = _joint_columns(joints)
    if n_channels == 0:
        raise MocapFormatError("the hierarchy has no channels", path, joints[0].line)
    data = _parse_frames(lines, first, n_channels, frames, path)

    notes = []
    rotation_columns = np.array([c for rot in rotations for _, c in rot], dtype=int)
    start, stop, zero_rows = (0, data.shape[0], np.nonzero(np.all(data == 0, axis=1))[0])
    if trim:
        start, stop, zero_rows = calibration_frames(data, rotation_columns)
        if start:
            notes.append(f"trimmed {start} calibration frame(s) at the start")
        if stop < data.shape[0]:
            notes.append(f"trimmed {data.shape[0] - stop} calibration frame(s) at the end")
    if len(zero_rows):
        notes.append(f"{len(zero_rows)} all-zero frame(s) marked missing")
    data = data[start:stop].copy()
    data[zero_rows - start] = np.nan

    k, hoisted_position, hoisted_matrix = _hoist_helper_roots(joints, data, positions, rotations)
    if k:
        dropped = ", ".join(repr(j.name) for j in joints[:k])
        notes.append(f"helper root {dropped} above {joints[k].name!r} folded into it: root motion is the motion of {joints[k].name!r}")
    body, positions, rotations = joints[k:], positions[k:], rotations[k:]
    root = body[0]
    index = {id(j): n for n, j in enumerate(body)}
    offsets = np.array([j.offset for j in body], dtype=np.float64)
    varying, moved = [], {}
    for n in range(1, len(body)):
        if positions[n]:
            values = _positions(data, positions[n])
            if not np.isnan(values).all():
                offsets[n] = np.nanmedian(values, axis=0)
            spread = _spread(values)
            if spread > _STATIC_TOL:
                varying.append(f"{body[n].name} ({spread:.3g})")
                moved[n] = np.linalg.norm(values - offsets[n], axis=1)
    if moved:
        lengths = np.linalg.norm(offsets[1:], axis=1)
        typical = float(np.median(lengths[lengths > 0])) if (lengths > 0).any() else 1.0
        for n, dev in moved.items():
            worst = int(np.nanargmax(dev))
            bone = max(float(np.linalg.norm(offsets[n])), typical)
            if dev[worst] > STRETCH_LIMIT * bone:
                raise MocapFormatError(
                    f"joint {body[n].name!r}: its position channels move it {dev[worst]:.3g} file units from "
                    f"their median at frame {start + worst} ({100 * dev[worst] / bone:.0f} % of its bone); bones "
                    "that change length are not supported (the skeleton's bones are fixed; Blender's own "
                    "importer, File > Import > Motion Capture (.bvh), keys such translations)", path, body[n].line)
    if varying:
        notes.append(f"position channels vary over the take (range in file units): {', '.join(varying[:5])}"
                     f"{' ...' if len(varying) > 5 else ''}; their median is taken as the bone's offset")

    orders = tuple("".join(a for a, _ in rot) for rot in rotations)
    parents = [-1] + [index[id(j.parent)] for j in body[1:]]
    ends = np.array([j.end if j.end is not None else [np.nan] * 3 for j in body], dtype=np.float64)
    raw = Skeleton(tuple(j.name for j in body), np.array(parents), offsets, orders, ends, 1.0)
    if scale is None:
        scale, unit = detect_unit_scale(raw)
        notes.append(f"length unit detected as {unit} ({scale:g} m per unit)")
    elif not (np.isfinite(scale) and scale > 0):
        raise MocapFormatError(f"scale must be positive, got {scale}", path)
    skeleton = Skeleton(raw.names, raw.parents, offsets * scale, orders, ends * scale, float(scale))

    radians = np.deg2rad(data)
    channels, cols = [], []
    for n in range(1, len(body)):
        for axis, c in rotations[n]:
            channels.append(channel_name(body[n].name, axis))
            cols.append(c)
    angles = nan_unwrap(radians[:, cols]) if cols else np.zeros((data.shape[0], 0))
    root_order = orders[0]
    if root_order and len(root_order) != 3:
        raise MocapFormatError(f"root joint {root.name!r} must have 0 or 3 rotation channels", path, root.line)
    rotation_order = root_order or "ZYX"
    root_rotation = None
    if hoisted_matrix is not None:
        root_rotation = nan_unwrap(matrix_to_euler(hoisted_matrix, rotation_order))
    elif root_order:
        root_rotation = nan_unwrap(radians[:, [c for _, c in rotations[0]]])
    root_position = None
    if hoisted_position is not None:
        root_position = hoisted_position * scale
    elif positions[0]:
        root_position = _positions(data, positions[0]) * scale
    return MotionSequence(
        angles=angles,
        channels=tuple(channels),
        fps=snap_fps(1.0 / frame_time),
        root_position=root_position,
        root_rotation=root_rotation,
        rotation_order=rotation_order,
        skeleton=skeleton,
        source=os.path.basename(path),
        notes=notes,
    )


def read_bvh(path, scale=None, trim=True):
    """Read a BVH file; see :func:`parse_bvh` for the parameters and result."""
    path = os.fspath(path)
    data = read_bytes(path, "BVH")
    if not data.strip():
        raise MocapFormatError("empty file", path)
    return parse_bvh(_decode(data, path), path=path, scale=scale, trim=trim)


def format_bvh(sequence, precision=6):
    """Render a sequence with a skeleton as BVH text (lengths back in the skeleton's unit).

    Parameters
    ----------
    sequence : MotionSequence
        Must have a ``skeleton`` and no missing values.
    precision : int
        Decimals of the values.

    Returns
    -------
    str
    """
    from .errors import SequenceError

    sk = sequence.skeleton
    if sk is None:
        raise SequenceError(f"{sequence.source or 'sequence'}: no skeleton, cannot write BVH (write .npz instead)")
    if np.isnan(sequence.angles).any():
        raise SequenceError(f"{sequence.source or 'sequence'}: has missing values; BVH cannot hold them (fill first or write .npz)")
    unit = sk.unit_scale
    out = ["HIERARCHY"]
    kids = {j: sk.children(j) for j in range(sk.n_joints)}

    def emit(j, depth):
        ind = "\t" * depth
        out.append(f"{ind}{'ROOT' if j == 0 else 'JOINT'} {sk.names[j]}")
        out.append(ind + "{")
        o = sk.offsets[j] / unit
        out.append(f"{ind}\tOFFSET {o[0]:.{precision}f} {o[1]:.{precision}f} {o[2]:.{precision}f}")
        chans = [f"{a}rotation" for a in sk.orders[j]]
        if j == 0:
            chans = ["Xposition", "Yposition", "Zposition"] + [f"{a}rotation" for a in sequence.rotation_order]
        out.append(f"{ind}\tCHANNELS {len(chans)} {' '.join(chans)}")

    # Iterative depth-first walk (deep hierarchies must not hit the recursion limit).
    stack = [(0, 0, False)]
    while stack:
        j, depth, closing = stack.pop()
        ind = "\t" * depth
        if closing:
            if not kids[j]:
                e = sk.end_offsets[j]
                e = np.zeros(3) if not np.all(np.isfinite(e)) else e / unit
                out += [ind + "\tEnd Site", ind + "\t{", f"{ind}\t\tOFFSET {e[0]:.{precision}f} {e[1]:.{precision}f} {e[2]:.{precision}f}", ind + "\t}"]
            out.append(ind + "}")
            continue
        emit(j, depth)
        stack.append((j, depth, True))
        for c in reversed(kids[j]):
            stack.append((c, depth + 1, False))

    T = sequence.n_frames
    index = {c: i for i, c in enumerate(sequence.channels)}
    cols = []
    rp = sequence.root_position if sequence.root_position is not None else np.tile(sk.offsets[0], (T, 1))
    rr = sequence.root_rotation if sequence.root_rotation is not None else np.zeros((T, 3))
    cols += [rp[:, k] / unit for k in range(3)]
    cols += [np.rad2deg(rr[:, k]) for k in range(3)]
    for j in range(1, sk.n_joints):
        for a in sk.orders[j]:
            name = channel_name(sk.names[j], a)
            cols.append(np.rad2deg(sequence.angles[:, index[name]]) if name in index else np.zeros(T))
    values = np.column_stack(cols) if cols else np.zeros((T, 0))
    out += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / sequence.fps:.7f}"]
    fmt = " ".join([f"%.{precision}f"] * values.shape[1])
    out += [fmt % tuple(row) for row in values]
    return "\n".join(out) + "\n"
