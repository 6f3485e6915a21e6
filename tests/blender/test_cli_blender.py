"""The command line as Blender runs it (the registered -c handler) and as python -m runs it."""

import subprocess
import sys

import bpy
import numpy as np

from cyclic_motion.blender import cli_command
from cyclic_motion.blender.action_io import action_to_sequence
from cyclic_motion.core.bvh import read_bvh


def test_blender_cli_handler_runs_the_same_commands(capsys, mocap_dir):
    assert cli_command(["info", str(mocap_dir / "07_01.bvh")]) == 0
    assert "07_01.bvh: 316 frames at 120 fps" in capsys.readouterr().out
    assert cli_command(["info", str(mocap_dir / "missing.bvh")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "file not found" in err[0]


def test_python_m_import_writes_a_blend_with_the_motion(tmp_path, mocap_dir):
    out = tmp_path / "scene.blend"
    run = subprocess.run([sys.executable, "-m", "cyclic_motion", "import", str(mocap_dir / "07_01.bvh"),
                          str(mocap_dir / "131_01.bvh"), "--out", str(out)], capture_output=True, text=True,
                         cwd=mocap_dir.parents[1], timeout=300)
    assert run.returncode == 0, run.stderr
    bpy.ops.wm.open_mainfile(filepath=str(out))
    arm = bpy.data.objects["07_01"]
    seq, _ = action_to_sequence(arm, 120.0)
    src = read_bvh(mocap_dir / "07_01.bvh")
    assert np.abs(seq.angles[:, :3] - src.angles[:, :3]).max() < 1e-5
    assert "131_01" in bpy.data.objects
    # A second run refuses to overwrite, and leaves the file as it was.
    size = out.stat().st_size
    run = subprocess.run([sys.executable, "-m", "cyclic_motion", "import", str(mocap_dir / "07_02.bvh"),
                          "--out", str(out)], capture_output=True, text=True, cwd=mocap_dir.parents[1], timeout=300)
    assert run.returncode == 2 and "exists" in run.stderr and out.stat().st_size == size
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.blend"]


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "cyclic_motion", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_headless_eigenwalk_commands(tmp_path, mocap_dir):
    repo = mocap_dir.parents[1]
    walks = [mocap_dir / f"07_0{i}.bvh" for i in (1, 2, 3)]
    assert _cli("import", *walks, "--out", tmp_path / "walks.blend", cwd=repo).returncode == 0
    run = _cli("blend-learn", tmp_path / "walks.blend", "--holder", "07_01", "--out", tmp_path / "learnt.blend",
               "--model-out", tmp_path / "m.npz", cwd=repo)
    assert run.returncode == 0, run.stderr
    run = _cli("blend-bake", tmp_path / "learnt.blend", "--armature", "07_01", "--coeffs", "1.5,-1",
               "--cycle-frames", "32", "--out", tmp_path / "baked.blend", cwd=repo)
    assert run.returncode == 0, run.stderr
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "baked.blend"))
    action = bpy.data.objects["07_01"].animation_data.action
    assert action.name == "07_01 EigenWalk" and list(action["cyclic_motion_eigenwalk"]["coeffs_sigma"])[:2] == [1.5, -1.0]
    assert "07_01" in bpy.data.actions  # the imported action is kept
    assert not action["cyclic_motion_eigenwalk"]["feet_locked"]  # auto: the model's own legs
    run = _cli("blend-bake", tmp_path / "learnt.blend", "--armature", "07_01", "--cycle-frames", "32",
               "--foot-lock", "on", "--out", tmp_path / "locked.blend", cwd=repo)
    assert run.returncode == 0, run.stderr
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "locked.blend"))
    action = bpy.data.objects["07_01"].animation_data.action
    assert action["cyclic_motion_eigenwalk"]["feet_locked"]
    types = {kp.type for fc in action.layers[0].strips[0].channelbags[0].fcurves
             if '"LeftLeg"' in fc.data_path for kp in fc.keyframe_points}
    assert "GENERATED" in types
    # Bad input: one line on stderr, exit 2, nothing written.
    run = _cli("blend-bake", tmp_path / "learnt.blend", "--armature", "07_01", "--coeffs", "9",
               "--out", tmp_path / "bad.blend", cwd=repo)
    assert run.returncode == 2 and run.stderr.strip().count("\n") == 0 and "-3..3 sigma" in run.stderr
    run = _cli("blend-fill", tmp_path / "walks.blend", "--armature", "07_02", "--model", tmp_path / "m.npz",
               "--out", tmp_path / "bad.blend", cwd=repo)
    assert run.returncode == 2 and "no missing keys" in run.stderr
    run = _cli("blend-bake", tmp_path / "walks.blend", "--armature", "07_02", "--out", tmp_path / "bad.blend", cwd=repo)
    assert run.returncode == 2 and "holds no model" in run.stderr
    # blend-learn stored the model as "walk"; asking for another name names what the armature holds
    run = _cli("blend-bake", tmp_path / "learnt.blend", "--armature", "07_01", "--model", "run",
               "--out", tmp_path / "bad.blend", cwd=repo)
    assert run.returncode == 2 and "holds no model 'run'" in run.stderr and "['walk']" in run.stderr
    assert not (tmp_path / "bad.blend").exists()
