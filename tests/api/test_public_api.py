"""The public Python API as README shows it: the example runs in plain Python, without bpy."""

import json
import os
import pathlib
import re
import subprocess
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]


def readme_example():
    """The first ``python`` block after README's "Python API" heading."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python API"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example_runs_without_bpy_and_matches_the_command_line(tmp_path):
    code = readme_example()
    probe = (code + "\nimport json, sys\n"
             "print('API-PROBE ' + json.dumps({'bpy': 'bpy' in sys.modules, "
             "'blender': any(m.startswith('cyclic_motion.blender') for m in sys.modules)}))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    probe_line = [ln for ln in proc.stdout.splitlines() if ln.startswith("API-PROBE ")][-1]
    assert json.loads(probe_line[len("API-PROBE "):]) == {"bpy": False, "blender": False}
    # The example's files: a model that loads, and a result.npz like the command line's.
    from cyclic_motion.core.model import CyclicMotionModel
    from cyclic_motion.tracking.result import RESULT_KEYS

    model = CyclicMotionModel.load(tmp_path / "model.npz")
    assert model.n_components_ >= 1 and len(model.periods_) == 5
    with np.load(tmp_path / "result.npz") as z:
        assert all(k in z.files for k in RESULT_KEYS)
        assert z["joints"].shape == (20, 15, 3) and int(z["particles"]) == 500
    # The same run through the command line writes the same numbers.
    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "cyclic_motion", "track", str(ROOT / "sample_scenes" / "footage"), "--model",
           str(tmp_path / "model.npz"), "--out", str(out), "--particles", "500", "--seed", "0", "--frames", "20",
           "--no-overlay", "--quiet"]
    assert subprocess.run(cmd, cwd=ROOT, capture_output=True).returncode == 0
    with np.load(tmp_path / "result.npz") as a, np.load(out / "result.npz") as b:
        for k in ("joints", "angles", "root_position", "phase", "spread"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        assert json.loads(str(a["options"])) == json.loads(str(b["options"]))


def test_import_loads_nothing_heavy_and_names_resolve():
    code = ("import sys, cyclic_motion as cm\n"
            "heavy = [m for m in ('bpy', 'cv2', 'numba', 'scipy') if m in sys.modules]\n"
            "names = [n for n in cm.__all__ if n not in ('register', 'unregister')]\n"
            "objs = [getattr(cm, n) for n in names]\n"
            "print(heavy, 'bpy' in sys.modules, len(objs))\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[0] == f"[] False {len(__import__('cyclic_motion').__all__) - 2}"


def test_track_takes_arrays_and_rejects_unknown_settings(model, footage_dir):
    import pytest

    import cyclic_motion as cm
    from cyclic_motion.core.errors import TrackingError
    from cyclic_motion.core.npz_io import load_npz_arrays
    from cyclic_motion.tracking.frames import read_frames

    init = load_npz_arrays(footage_dir / "truth.npz")
    _, colour = read_frames(footage_dir, 6, colour=True)
    from_arrays = cm.track(colour, model, init=init, particles=200, seed=2, frames=6)
    from_files = cm.track(footage_dir, model, particles=200, seed=2, frames=6)
    np.testing.assert_array_equal(from_arrays.joints, from_files.joints)
    assert from_arrays.joint_names.tolist()[0] == "pelvis" and from_arrays.spread.shape == (6,)
    with pytest.raises(TrackingError, match="unknown tracker settings"):
        cm.track(footage_dir, model, particles=10, frames=2, gait_scale=True)
    with pytest.raises(TrackingError, match="lacks keys"):
        cm.track(colour, model, init={k: v for k, v in init.items() if k != "K"}, particles=10)
