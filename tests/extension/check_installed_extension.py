"""The built extension zip, installed as Blender installs it, works on each Blender version.

Run by ``make test-extension`` (not part of ``make test``: it needs the zip and
bpy-only environments). CM_EXT_PYTHONS lists Pythons whose bpy has no scipy/cv2/threadpoolctl/numba;
CM_EXT_ZIP is the linux-x64 zip.
"""

import json
import os
import pathlib
import subprocess

import pytest

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PYTHONS = os.environ.get("CM_EXT_PYTHONS", "").split()
ZIP = os.environ.get("CM_EXT_ZIP", "")


def test_configured():
    assert PYTHONS and os.path.isfile(ZIP), "run through `make test-extension`"


@pytest.mark.parametrize("python", PYTHONS)
def test_installed_zip_learns_and_synthesises(tmp_path, python):
    user = tmp_path / "user_resources"
    user.mkdir()
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    run = subprocess.run([python, str(HERE / "install_check.py"), ZIP, str(user), str(ROOT / "sample_scenes" / "mocap")],
                         capture_output=True, text=True, env=env, timeout=600)
    line = next((l for l in run.stdout.splitlines() if l.startswith("RESULT ")), None)
    assert line is not None, run.stdout[-2000:] + run.stderr[-2000:]
    r = json.loads(line[len("RESULT "):])
    # The environment had no scipy/cv2: what the add-on imports is what the zip brought.
    assert not any(r[f"{mod}_before_install"] for mod in ("scipy", "cv2", "threadpoolctl", "numba"))
    site = str(user / "extensions" / ".local" / "lib")
    for mod in ("scipy", "cv2", "threadpoolctl", "numba"):
        assert r[f"{mod}_file"].startswith(site), (mod, r[f"{mod}_file"])
    assert r["package"] == "bl_ext.user_default.cyclic_motion"
    assert r["converged"] and all(120 < p < 155 for p in r["periods"])
    assert r["synth_frames"] > 200 and r["synth_finite"]
    assert r["imported_action"] == "07_01"
    assert r["track_frames"] == 4 and r["track_finite"]
    # numba's cache is in the extension's user directory (kept across upgrades), not in its own folder.
    cache = pathlib.Path(r["numba_cache_dir"])
    assert cache.is_relative_to(user) and not cache.is_relative_to(r["extension_dir"]), cache
    assert r["numba_cache_files"] > 0
