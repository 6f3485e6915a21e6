"""Synthetic footage: the truth lands on the rendered body, the outputs are complete, bad input writes nothing."""

import os
import subprocess
import sys

import bpy
import cv2
import numpy as np
import pytest

from cyclic_motion.blender.footage import FootageOptions, render_footage
from cyclic_motion.core.body import BodyModel
from cyclic_motion.core.camera import PinholeCamera
from cyclic_motion.core.errors import CyclicMotionError, MocapFormatError
from cyclic_motion.core.joints import JOINT_NAMES, evaluation_joints
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.truth import TRUTH_KEYS, read_truth, truth_sequence

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WALK = os.path.join(REPO, "sample_scenes", "mocap", "02_01.bvh")
QUIET = dict(log=lambda message: None)


def body_from_truth(truth, n_points):
    """Surface points and normals (F, L, S, 3) rebuilt from truth.npz alone."""
    seq = truth_sequence(truth)
    body = BodyModel(seq.skeleton, n_points=n_points)
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, joints=body.joints, dtype=np.float64)
    pose = kin.sequence(seq)
    return body.place(pose), (seq, kin, pose)


def test_projected_limbs_land_on_the_rendered_body_and_nothing_else_changes(empty_scene, tmp_path):
    out = tmp_path / "footage"
    opts = FootageOptions(resolution=(320, 240), frames=2, start=30, format="png", seed=3)
    info = render_footage(WALK, str(out), opts, scene=empty_scene.scene, **QUIET)
    assert info["frames"] == 2
    truth = read_truth(out)
    cam = PinholeCamera.from_arrays(truth)
    # Background-only render of the same frames: the scene is still loaded; hide the limbs.
    for obj in bpy.data.objects:
        if obj.name.startswith("limb_"):
            obj.hide_render = True
    scene = empty_scene.scene
    bg_dir = tmp_path / "bg"
    scene.render.filepath = str(bg_dir / "frame_")
    bpy.ops.render.render(animation=True, scene=scene.name)
    (pts, nrm), (seq, _, _) = body_from_truth(truth, 60)
    dense, _ = body_from_truth(truth, 3000)[0]
    for k in range(2):
        img = cv2.imread(str(out / "frames" / f"frame_{k + 1:04d}.png")).astype(int)
        bg = cv2.imread(str(bg_dir / f"frame_{k + 1:04d}.png")).astype(int)
        diff = np.abs(img - bg).max(axis=2)
        # Limb points facing the camera, away from the silhouette: body pixels.
        uv, depth = cam.project(pts[k])
        view = cam.centre - pts[k]
        facing = np.einsum("lsi,lsi->ls", nrm[k], view) / np.linalg.norm(view, axis=-1) > 0.5
        px = np.rint(uv[facing]).astype(int)
        assert cam.in_frame(uv, depth).all()
        # Unchanged background pixels are identical (<= 2 levels below): any larger difference is the body.
        changed = diff[px[:, 1], px[:, 0]] > 2
        # Pixels more than 4 px from any projected body point: background, unchanged.
        mask = np.zeros(diff.shape, np.uint8)
        duv = np.rint(cam.project(dense[k])[0].reshape(-1, 2)).astype(int)
        ok = (duv[:, 0] >= 0) & (duv[:, 0] < 320) & (duv[:, 1] >= 0) & (duv[:, 1] < 240)
        mask[duv[ok, 1], duv[ok, 0]] = 1
        near = cv2.dilate(mask, np.ones((9, 9), np.uint8)) > 0
        print(f"frame {k}: {facing.sum()} facing points, {changed.mean():.1%} on the body; "
              f"{(diff[~near] <= 2).mean():.2%} of {(~near).sum()} far pixels unchanged")
        assert changed.mean() > 0.98, f"frame {k}: only {changed.mean():.1%} of the limb points are on the body"
        assert (diff[~near] <= 2).mean() > 0.999
        assert near.mean() < 0.25  # the check covered most of the image
        assert (diff[near] > 10).mean() > 0.2  # and the body is there to be seen
    # The truth joints are where the core's kinematics of the truth angles puts them.
    ev = evaluation_joints(seq.skeleton)
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, joints=ev.joints, dtype=np.float64)
    pose15 = kin.sequence(seq)
    np.testing.assert_allclose(truth["joints"], ev.positions(pose15), atol=1e-9)


def test_the_scene_shows_the_levelled_walk_of_the_truth(empty_scene):
    """02_01's capture floor tilts 0.9 deg: the scene's bones follow the levelled truth, not the file."""
    from cyclic_motion.blender.footage_scene import build_scene
    from cyclic_motion.core.footage_plan import plan_footage
    from cyclic_motion.core.mocap_io import read_sequence

    raw = read_sequence(WALK)
    plan = plan_footage(raw, fps=30, resolution=(320, 240))
    assert plan.tilt_deg > 0.5
    scene = empty_scene.scene
    built = build_scene(scene, WALK, plan, FootageOptions(resolution=(320, 240)))
    seq = plan.sequence
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, dtype=np.float64)
    heads = kin.sequence(seq).positions()          # (F, J, 3), world
    names = seq.skeleton.names
    arm = built.armature
    worst_levelled = worst_file = 0.0
    for k in (0, plan.n_frames // 2, plan.n_frames - 1):
        scene.frame_set(scene.frame_start + k)
        got = np.array([arm.matrix_world @ arm.pose.bones[n].head for n in names])
        worst_levelled = max(worst_levelled, np.abs(got - heads[k]).max())
        # The same bones without the levelling: where the file alone would put them.
        unlevelled = np.linalg.inv(plan.levelling_transform) @ np.column_stack([got, np.ones(len(got))]).T
        worst_file = max(worst_file, np.abs(unlevelled[:3].T - heads[k]).max())
    assert worst_levelled < 1e-4, f"the scene's bones are {worst_levelled * 1000:.2f} mm off the truth"
    assert worst_file > 0.01  # the levelling moved the walk by centimetres: the check can tell


def test_movie_truth_and_scene_blend(empty_scene, tmp_path):
    out = tmp_path / "movie"
    opts = FootageOptions(resolution=(96, 72), frames=3, start=10, occluders=1, noise=4.0)
    render_footage(WALK, str(out), opts, scene=empty_scene.scene, **QUIET)
    assert sorted(os.listdir(out)) == ["footage.mp4", "scene.blend", "truth.npz"]
    truth = read_truth(out)
    assert set(TRUTH_KEYS) <= set(truth)
    F, m = truth["angles"].shape
    assert F == 3 and len(truth["channels"]) == m
    assert truth["root_position"].shape == truth["root_rotation"].shape == (3, 3)
    assert truth["joints"].shape == (3, 15, 3) and tuple(truth["joint_names"]) == JOINT_NAMES
    assert truth["K"].shape == truth["R"].shape == (3, 3) and truth["t"].shape == (3,)
    assert tuple(truth["resolution"]) == (96, 72) and float(truth["fps"]) == 30.0
    assert str(truth["source"]) == "02_01.bvh" and int(truth["frame_start"]) == 1
    np.testing.assert_allclose(truth["source_times"], (10 + np.arange(3)) / 30)
    video = cv2.VideoCapture(str(out / "footage.mp4"))
    frames = []
    while True:
        ok, frame = video.read()
        if not ok:
            break
        frames.append(frame)
    assert len(frames) == 3 and frames[0].shape == (72, 96, 3)
    bpy.ops.wm.open_mainfile(filepath=str(out / "scene.blend"))
    scene = bpy.context.scene
    strips = list(scene.sequence_editor.strips)
    first = getattr(strips[0], "left_handle", None)  # 5.x name; frame_final_start before
    assert len(strips) == 1 and strips[0].type == "MOVIE"
    assert (strips[0].frame_final_start if first is None else first) == 1
    assert bpy.path.abspath(strips[0].filepath) == str(out / "footage.mp4")
    assert scene.camera is not None and scene.frame_end == 3


def test_operator_path_leaves_the_current_file_unchanged(empty_scene, tmp_path, data_counts):
    before = data_counts()
    scenes = len(bpy.data.scenes)
    done = bpy.ops.cyclic_motion.render_footage(mocap=WALK, output=str(tmp_path / "op"), width=64, height=48,
                                                frames=1, media="png")
    assert done == {"FINISHED"}
    assert data_counts() == before and len(bpy.data.scenes) == scenes
    with pytest.raises(RuntimeError, match="not empty"):  # operator errors reach Python as RuntimeError
        bpy.ops.cyclic_motion.render_footage(mocap=WALK, output=str(tmp_path / "op"), frames=1)
    assert sorted(os.listdir(tmp_path / "op")) == ["frames", "scene.blend", "truth.npz"]
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "op" / "scene.blend"))
    scene = bpy.data.scenes["Footage"]
    strip, = scene.sequence_editor.strips
    assert strip.type == "IMAGE" and len(strip.elements) == 1 and scene.camera is not None
    assert bpy.path.abspath(strip.directory).rstrip("/") == str(tmp_path / "op" / "frames")


def test_bad_input_writes_nothing(empty_scene, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    with pytest.raises(MocapFormatError, match="bad.bvh"):
        render_footage(str(bad), str(tmp_path / "o1"), FootageOptions(frames=1), **QUIET)
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("mine")
    with pytest.raises(CyclicMotionError, match="not empty.*--overwrite"):
        render_footage(WALK, str(full), FootageOptions(frames=1), **QUIET)
    assert os.listdir(full) == ["keep.txt"]
    with pytest.raises(CyclicMotionError, match="does not exist"):
        render_footage(WALK, str(tmp_path / "no" / "such"), FootageOptions(frames=1), **QUIET)
    with pytest.raises(CyclicMotionError, match="cannot write"):
        render_footage(WALK, "/proc/cyclic_motion_out", FootageOptions(frames=1), **QUIET)
    with pytest.raises(CyclicMotionError, match="need 1000"):
        render_footage(WALK, str(tmp_path / "o2"), FootageOptions(frames=1000), **QUIET)
    with pytest.raises(CyclicMotionError, match="even"):
        render_footage(WALK, str(tmp_path / "o3"), FootageOptions(resolution=(65, 48)), **QUIET)
    assert sorted(os.listdir(tmp_path)) == ["bad.bvh", "full"]


def test_command_line_refuses_unparsable_mocap_with_one_line(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("not a bvh")
    env = dict(os.environ, PYTHONPATH=REPO)
    proc = subprocess.run([sys.executable, "-m", "cyclic_motion", "render", str(bad), "--out", str(tmp_path / "o")],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cyclic_motion")]
    assert len(lines) == 1 and "bad.bvh" in lines[0]
    assert sorted(os.listdir(tmp_path)) == ["bad.bvh"]


def test_overwrite_replaces_a_non_empty_directory(empty_scene, tmp_path):
    out = tmp_path / "again"
    out.mkdir()
    (out / "old.txt").write_text("old")
    opts = FootageOptions(resolution=(32, 24), frames=1, format="png", overwrite=True)
    render_footage(WALK, str(out), opts, scene=empty_scene.scene, **QUIET)
    assert sorted(os.listdir(out)) == ["frames", "scene.blend", "truth.npz"]
    assert sorted(os.listdir(tmp_path)) == ["again"]  # no staging directories left


def test_noise_has_the_requested_spread(tmp_path):
    from cyclic_motion.blender.footage import add_noise

    path = str(tmp_path / "grey.png")
    cv2.imwrite(path, np.full((200, 200, 3), 128, np.uint8))
    add_noise([path], 6.0, np.random.default_rng(0))
    noisy = cv2.imread(path).astype(float) - 128
    assert abs(noisy.std() - 6.0) < 0.2 and abs(noisy.mean()) < 0.2


def test_cancelling_the_job_leaves_nothing(empty_scene, tmp_path, data_counts):
    from cyclic_motion.blender.footage import footage_job

    before = data_counts()
    job = footage_job(WALK, str(tmp_path / "cancel"), FootageOptions(resolution=(32, 24), frames=12, format="png"))
    steps = []
    for done, total, message in job:
        steps.append((done, total))
        if message.startswith("rendered 10 "):
            break
    assert steps[-1] == (11, 16) and [d for d, _ in steps] == sorted(d for d, _ in steps)
    job.close()
    assert os.listdir(tmp_path) == [] and data_counts() == before


def test_blender_command_line_handler_renders(empty_scene, tmp_path):
    from cyclic_motion.blender import cli_command

    out = tmp_path / "cli"
    status = cli_command(["render", WALK, "--out", str(out), "--frames", "2", "--start", "5",
                          "--resolution", "32x24", "--format", "png", "--seed", "1"])
    assert status == 0
    assert sorted(os.listdir(out / "frames")) == ["frame_0001.png", "frame_0002.png"]
    assert read_truth(out)["joints"].shape == (2, 15, 3)
    assert cli_command(["render", WALK, "--out", str(out), "--frames", "1"]) == 2  # not empty: refused


def test_a_skeleton_of_unknown_names_renders_with_a_json_bone_map(empty_scene, tmp_path):
    # 02_01 with its joints renamed j00, j01, ...: nothing to detect. Without a map, one error listing
    # the canonical joints; with a map, the same truth as the CMU file's, and the map kept in truth.npz.
    import json
    import re

    text = open(WALK).read()
    names = re.findall(r"(?:ROOT|JOINT) (\S+)", text)
    coded = tmp_path / "coded.bvh"
    coded.write_text(re.sub(r"(ROOT|JOINT) (\S+)", lambda m: f"{m.group(1)} j{names.index(m.group(2)):02d}", text))
    bone_map = tmp_path / "map.json"
    bone_map.write_text(json.dumps({"bones": {n: f"j{k:02d}" for k, n in enumerate(names)}}))
    opts = dict(resolution=(64, 48), frames=1, start=5, format="png")
    with pytest.raises(CyclicMotionError, match="LowerBack.*--bone-map"):
        render_footage(str(coded), str(tmp_path / "none"), FootageOptions(**opts), scene=empty_scene.scene, **QUIET)
    assert not (tmp_path / "none").exists() or not os.listdir(tmp_path / "none")
    render_footage(str(coded), str(tmp_path / "mapped"), FootageOptions(bone_map=str(bone_map), **opts),
                   scene=empty_scene.scene, **QUIET)
    render_footage(WALK, str(tmp_path / "cmu"), FootageOptions(**opts), scene=empty_scene.scene, **QUIET)
    mapped, cmu = read_truth(tmp_path / "mapped"), read_truth(tmp_path / "cmu")
    np.testing.assert_allclose(mapped["joints"], cmu["joints"], atol=1e-9)
    assert truth_sequence(mapped).skeleton.canonical[0] == ("Hips", "j00")


# ----------------------------------------------------------------------------- clothed bodies, subjects, light


def _rendered(empty_scene, tmp_path, name, **kw):
    """Render two frames of 02_01 (side-on by default); returns truth, frames, background-only frames, the
    body's silhouettes and the Head bone's tail (world) per frame."""
    out = tmp_path / name
    opts = FootageOptions(resolution=(160, 120), frames=2, start=40, format="png", seed=1, azimuth=kw.pop("azimuth", 90),
                          distance=5.0,
                          **kw)
    render_footage(WALK, str(out), opts, scene=empty_scene.scene, **QUIET)
    truth = read_truth(out)
    scene = empty_scene.scene
    body = [o for o in scene.objects if o.type == "MESH" and o.parent is not None]
    arm = next(o for o in scene.objects if o.type == "ARMATURE")
    imgs = [cv2.imread(str(out / "frames" / f"frame_{k + 1:04d}.png")).astype(int) for k in range(2)]
    for obj in body:
        obj.hide_render = True
    scene.render.filepath = str(tmp_path / f"{name}_bg" / "frame_")
    bpy.ops.render.render(animation=True, scene=scene.name)
    bgs = [cv2.imread(str(tmp_path / f"{name}_bg" / f"frame_{k + 1:04d}.png")).astype(int) for k in range(2)]
    # The body's exact silhouette: the body alone on a transparent film, its alpha.
    for obj in scene.objects:
        obj.hide_render = obj.type == "MESH" and obj not in body
    scene.render.film_transparent = True
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = str(tmp_path / f"{name}_mask" / "frame_")
    bpy.ops.render.render(animation=True, scene=scene.name)
    masks = [cv2.imread(str(tmp_path / f"{name}_mask" / f"frame_{k + 1:04d}.png"), cv2.IMREAD_UNCHANGED)[..., 3] > 127
             for k in range(2)]
    tips = []
    for k in range(2):  # the Head bone's tail: the End Site, where the cylinder body's head ends
        scene.frame_set(scene.frame_start + k)
        pb = arm.pose.bones["Head"]
        tips.append(np.array(arm.matrix_world @ pb.tail))
    return truth, imgs, bgs, masks, np.array(tips)


def _silhouette_measures(truth, masks, tips):
    """Per frame: foreground above the head's End Site (m), and foreground the tracker's cylinders at the
    true pose do not cover, between the pelvis and the ankles (m²)."""
    cam = PinholeCamera.from_arrays(truth)
    names = list(truth["joint_names"])
    dense, _ = body_from_truth(truth, 3000)[0]
    above, extra = [], []
    for k in range(2):
        fg = masks[k]
        (u, v), depth = cam.project(tips[k][None])[0][0], cam.project(tips[k][None])[1][0]
        m_per_px = depth / cam.K[1, 1]
        rows = np.nonzero(fg[:, max(0, int(u) - 8):int(u) + 9].any(axis=1))[0]
        above.append((v - rows.min()) * m_per_px)
        # The cylinders' silhouette, from their dense surface samples.
        duv = np.rint(cam.project(dense[k].reshape(-1, 3))[0]).astype(int)
        ok = (duv[:, 0] >= 0) & (duv[:, 0] < fg.shape[1]) & (duv[:, 1] >= 0) & (duv[:, 1] < fg.shape[0])
        cyl = np.zeros(fg.shape, np.uint8)
        cyl[duv[ok, 1], duv[ok, 0]] = 1
        cyl = cyl > 0
        uv, _ = cam.project(truth["joints"][k])
        top = int(round(uv[names.index("pelvis"), 1]))
        bottom = int(round(max(uv[names.index(n), 1] for n in ("left_ankle", "right_ankle"))))
        extra.append((fg & ~cyl)[top:bottom + 1].sum() * m_per_px ** 2)
    return np.array(above), np.array(extra)


def test_clothed_bodies_show_hair_and_loose_clothes_the_cylinders_lack(empty_scene, tmp_path):
    measures = {}
    for body in ("cylinders", "casual", "dress", "coat"):
        truth, _, _, masks, tips = _rendered(empty_scene, tmp_path, body, body=body, azimuth=45)
        assert str(truth["body"]) == body
        measures[body] = _silhouette_measures(truth, masks, tips)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        empty_scene = bpy.context
    print({b: [np.round(m * 100, 1), np.round(e * 1e4)] for b, (m, e) in measures.items()})
    above, extra = measures["cylinders"]
    # The cylinders end at the head's End Site (their cap's rim stands 1-2 px above it) and their
    # silhouette is the body model's.
    assert np.all(above < 0.03) and np.all(extra < 0.001)
    for body in ("casual", "dress", "coat"):
        a, e = measures[body]
        assert np.all(a > above + 0.03), f"{body}: no hair above the head"
        # Wide trousers, a skirt: foreground around the legs that the body model does not explain
        # (measured 180-210 cm² for casual, 340-410 for the dress, 190-270 for the coat, none for the cylinders).
        assert np.all(e > 0.01), f"{body}: {e * 1e4} cm² outside the cylinders around the legs"


def test_clothed_body_deforms_with_the_armature_and_stands_on_the_floor(empty_scene, tmp_path):
    from cyclic_motion.blender.footage_body import deformed_points
    from cyclic_motion.blender.footage_scene import build_scene
    from cyclic_motion.core.footage_plan import plan_footage
    from cyclic_motion.core.mocap_io import read_sequence
    from cyclic_motion.core.subject import subject_proportions

    opts = FootageOptions(resolution=(160, 120), body="casual", scale=1.08, proportion_jitter=0.1, seed=4)
    raw = read_sequence(WALK)
    props = subject_proportions(raw.skeleton, 0.1, np.random.default_rng([4, 2]))
    plan = plan_footage(raw, fps=30, frames=30, start=20, resolution=(160, 120), scale=1.08, proportions=props)
    scene = empty_scene.scene
    built = build_scene(scene, WALK, plan, opts)
    body = next(o for o in built.limbs if o.name.endswith("_body"))
    arm = built.armature
    # The vertex nearest the left hand's knuckles, in rest pose (armature space = the mesh's own).
    knuckles = np.array(arm.data.bones["LeftHandIndex1"].head_local)
    rest = np.array([tuple(v.co) for v in body.data.vertices])
    i = int(np.linalg.norm(rest - knuckles, axis=1).argmin())
    assert np.linalg.norm(rest[i] - knuckles) < 0.03
    weights = {body.vertex_groups[g.group].name: g.weight for g in body.data.vertices[i].groups if g.weight > 0}
    hand_bones = {"LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb"}
    assert sum(w for b, w in weights.items() if b in hand_bones) > 0.8 * sum(weights.values()), weights
    moved = []
    for k in (0, 15, 29):
        scene.frame_set(scene.frame_start + k)
        got = deformed_points(scene, [body], [scene.frame_start + k])[0][i]
        # Linear blend skinning by its weights: world @ pose @ inv(rest) of each bone.
        want = np.zeros(3)
        for bone, w in weights.items():
            M = (np.array(arm.matrix_world) @ np.array(arm.pose.bones[bone].matrix)
                 @ np.linalg.inv(np.array(arm.data.bones[bone].matrix_local)))
            want += w * (M[:3, :3] @ rest[i] + M[:3, 3])
        want /= sum(weights.values())
        assert np.linalg.norm(got - want) < 1e-4, f"frame {k}: {np.linalg.norm(got - want) * 1000:.1f} mm off"
        moved.append(got)
    assert np.linalg.norm(moved[1] - moved[0]) > 0.1  # the hand swung: the check can tell
    # The armature is the subject's: its bones are at the truth joints (pelvis, left wrist), not the file's.
    names = list(plan.joint_names)
    for k in (0, 29):
        scene.frame_set(scene.frame_start + k)
        for joint, bone in (("pelvis", "Hips"), ("left_wrist", "LeftHand"), ("right_ankle", "RightFoot")):
            head = np.array(arm.matrix_world @ arm.pose.bones[bone].head)
            assert np.linalg.norm(head - plan.joints[k, names.index(joint)]) < 1e-4
    # Reframed on the clothed body: every vertex in frame, the shoes' lowest point on the floor.
    pts = deformed_points(scene, built.limbs, range(scene.frame_start, scene.frame_start + 30))
    uv, depth = built.plan.camera.project(pts.reshape(-1, 3))
    assert built.plan.camera.in_frame(uv, depth).all()
    assert pts[..., 2].min() == pytest.approx(built.plan.floor, abs=1e-6)
    floor = np.array([tuple(v.co) for v in bpy.data.objects["floor"].data.vertices])
    assert np.ptp(floor[:, 2]) == 0 and floor[0, 2] == pytest.approx(built.plan.floor, abs=1e-6)


def test_truth_records_floor_subject_and_nominal_skeleton(empty_scene, tmp_path):
    out = tmp_path / "subject"
    opts = FootageOptions(resolution=(160, 120), frames=2, start=10, format="png", body="dress", scale=0.92,
                          proportion_jitter=0.08, shadows=True, light_azimuth=70.0, seed=2)
    render_footage(WALK, str(out), opts, scene=empty_scene.scene, **QUIET)
    truth = read_truth(out)
    seq = truth_sequence(truth)
    from cyclic_motion.core.mocap_io import read_sequence
    from cyclic_motion.core.skeleton import Skeleton

    raw = read_sequence(WALK)
    np.testing.assert_array_equal(seq.skeleton.offsets, raw.skeleton.offsets)  # nominal: the file's
    person = Skeleton.from_arrays(truth, prefix="subject_skeleton_")
    factors = truth["subject_proportions"]
    assert float(truth["subject_scale"]) == 0.92 and np.ptp(factors) > 0.01
    np.testing.assert_allclose(person.offsets, 0.92 * factors[:, None] * raw.skeleton.offsets)
    # The joints are the person's: its skeleton under the truth's motion.
    ev = evaluation_joints(person)
    kin = Kinematics(person, seq.channels, seq.rotation_order, joints=ev.joints, dtype=np.float64)
    np.testing.assert_allclose(truth["joints"], ev.positions(kin.sequence(seq)), atol=1e-6)
    floor = np.array([tuple(v.co) for v in bpy.data.objects["floor"].data.vertices])[:, 2]
    assert float(truth["floor"]) == pytest.approx(floor.max(), abs=1e-6) and np.ptp(floor) == 0
    scene = empty_scene.scene
    assert scene.display.shading.show_shadows and scene.display.shading.use_world_space_lighting


def test_shadows_and_a_side_light_darken_the_floor_beside_the_walker(empty_scene, tmp_path):
    """The shadow pass: with --shadows the floor next to the feet, away from the light, gets darker."""
    flat = _rendered(empty_scene, tmp_path, "flat", body="casual", light_azimuth=80.0)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    lit = _rendered(bpy.context, tmp_path, "shadow", body="casual", light_azimuth=80.0, shadows=True)
    # The background renders (body hidden) of the two are alike; the body's shadow only shows with it.
    for k in range(2):
        body = np.abs(flat[1][k] - flat[2][k]).max(axis=2) > 12
        body = cv2.dilate(body.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        # Off the body, pixels darker with the body there than without it: its shadow.
        dark = [(r[2][k].sum(axis=2) - r[1][k].sum(axis=2) > 30) & ~body for r in (flat, lit)]
        shaded = [d.sum() for d in dark]
        print(f"frame {k}: {shaded} pixels off the body darkened without / with shadows")
        assert shaded[0] < 5 and shaded[1] > 40
        # The light comes from the camera's right (azimuth 80): the shadow falls to the body's left.
        cols = np.nonzero(body)[1]
        assert np.median(np.nonzero(dark[1])[1]) < np.median(cols)


@pytest.mark.parametrize("kw, match", [({"scale": 1.15}, "scale must be in"), ({"scale": 0.85}, "scale must be in"),
                                       ({"body": "robot"}, "body must be one of"),
                                       ({"proportion_jitter": 0.5}, "jitter must be in"),
                                       ({"light_elevation": 0.0}, "elevation")])
def test_bad_body_and_subject_options_write_nothing(empty_scene, tmp_path, kw, match):
    with pytest.raises(CyclicMotionError, match=match):
        render_footage(WALK, str(tmp_path / "o"), FootageOptions(frames=1, **kw), **QUIET)
    assert os.listdir(tmp_path) == []


def test_command_line_refuses_a_bad_scale_and_body_with_one_line(tmp_path):
    env = dict(os.environ, PYTHONPATH=REPO)
    for args, word in ((["--scale", "1.3"], "scale"), (["--body", "robot"], "robot")):
        proc = subprocess.run([sys.executable, "-m", "cyclic_motion", "render", WALK, "--out", str(tmp_path / "o"),
                               *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cyclic_motion")]
        assert len(lines) == 1 and word in lines[0]
    assert os.listdir(tmp_path) == []


def test_operator_renders_a_clothed_body_and_leaves_the_file_unchanged(empty_scene, tmp_path, data_counts):
    before = data_counts()
    done = bpy.ops.cyclic_motion.render_footage(mocap=WALK, output=str(tmp_path / "op"), width=64, height=48,
                                                frames=1, media="png", body="dress", scale=1.05, shadows=True,
                                                directional_light=True, light_azimuth=45.0)
    assert done == {"FINISHED"}
    assert data_counts() == before
    truth = read_truth(tmp_path / "op")
    assert str(truth["body"]) == "dress" and float(truth["subject_scale"]) == pytest.approx(1.05)
    assert "floor" in truth


def test_a_skeleton_the_clothes_cannot_fit_fails_before_anything_is_written(empty_scene, tmp_path, data_counts):
    before = data_counts()
    i_pose = os.path.join(REPO, "sample_scenes", "mocap", "131_01.bvh")  # 3dsMax names, arms down at rest
    with pytest.raises(CyclicMotionError, match="arms down"):
        render_footage(i_pose, str(tmp_path / "o"), FootageOptions(frames=1, body="casual"), **QUIET)
    assert os.listdir(tmp_path) == [] and data_counts() == before
