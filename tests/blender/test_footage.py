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
