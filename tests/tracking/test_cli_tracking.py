"""``track`` and ``evaluate`` through the command line, and their bad input."""

import json
import shutil

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.tracking.result import RESULT_KEYS


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory, footage_dir, model_path):
    out = tmp_path_factory.mktemp("track") / "r"
    assert main(["track", str(footage_dir), "--model", str(model_path), "--out", str(out), "--particles", "200",
                 "--frames", "12", "--seed", "4", "--quiet"]) == 0
    return out


def test_track_writes_result_and_overlay(result_dir, model):
    import cv2

    with np.load(result_dir / "result.npz") as z:
        for k in RESULT_KEYS:
            assert k in z.files, k
        assert z["joints"].shape == (12, 15, 3) and z["angles"].shape == (12, len(model.channels_))
        assert int(z["particles"]) == 200 and int(z["seed"]) == 4
        assert z["seconds_per_frame"] > 0
    cap = cv2.VideoCapture(str(result_dir / "overlay.mp4"))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 12
    cap.release()


def test_evaluate_reports_the_design_keys(result_dir, footage_dir, tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["evaluate", str(result_dir), str(footage_dir), "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    for k in ("mpjpe_mm", "mpjpe_root_relative_mm", "angle_error_deg", "reprojection_px", "frames", "tracking_fps"):
        assert k in report
    assert report["frames"] == 12 and 0 < report["mpjpe_root_relative_mm"] <= report["mpjpe_mm"] + 1e-9
    assert np.isfinite(report["angle_error_deg"]) and report["reprojection_px"] > 0


def _fails(argv, capsys, text):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0], err


@pytest.mark.parametrize("n", ["0", "-3"])
def test_nonpositive_particles_fail_and_write_nothing(n, footage_dir, model_path, tmp_path, capsys):
    out = tmp_path / "r"
    _fails(["track", str(footage_dir), "--model", str(model_path), "--out", str(out), "--particles", n], capsys,
           "particles")
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_unreadable_and_empty_video(footage_dir, model_path, tmp_path, capsys):
    bad = tmp_path / "clip"
    bad.mkdir()
    shutil.copy(footage_dir / "truth.npz", bad / "truth.npz")
    (bad / "footage.mp4").write_bytes(b"not a movie at all")
    _fails(["track", str(bad), "--model", str(model_path), "--out", str(tmp_path / "r")], capsys, "footage.mp4")
    (bad / "footage.mp4").write_bytes(b"")
    _fails(["track", str(bad), "--model", str(model_path), "--out", str(tmp_path / "r")], capsys, "footage.mp4")
    _fails(["track", str(tmp_path / "nowhere.mp4"), "--model", str(model_path), "--out", str(tmp_path / "r")],
           capsys, "init")
    assert not (tmp_path / "r").exists()


def test_model_channels_not_matching_the_skeleton(footage_dir, model_path, tmp_path, capsys):
    with np.load(model_path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["channels"] = np.array([c.replace("LeftUpLeg", "LeftThigh") for c in arrays["channels"].tolist()])
    arrays["skeleton_names"] = np.array([c.replace("LeftUpLeg", "LeftThigh") for c in arrays["skeleton_names"].tolist()])
    bad = tmp_path / "bad_model.npz"
    np.savez(bad, **arrays)
    _fails(["track", str(footage_dir), "--model", str(bad), "--out", str(tmp_path / "r")], capsys,
           "do not match")
    assert not (tmp_path / "r").exists()


def test_frame_size_different_from_camera(footage_dir, model_path, tmp_path, capsys):
    clip = tmp_path / "clip"
    clip.mkdir()
    shutil.copy(footage_dir / "footage.mp4", clip / "footage.mp4")
    with np.load(footage_dir / "truth.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["resolution"] = np.array([640, 480])
    np.savez(clip / "truth.npz", **arrays)
    _fails(["track", str(clip), "--model", str(model_path), "--out", str(tmp_path / "r")], capsys, "640x480")
    assert not (tmp_path / "r").exists()


def test_existing_output_is_kept_without_overwrite(footage_dir, model_path, tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    _fails(["track", str(footage_dir), "--model", str(model_path), "--out", str(out)], capsys, "--overwrite")
    assert (out / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize("change, text", [
    (lambda a: a.update(angles=a["angles"][0, :-5]), "'angles' has shape"),
    (lambda a: a.update(R=a["R"] * 2.0), "'R' is not a rotation matrix"),
    (lambda a: a.update(K=a["K"] * np.array([[1, 1, 1], [1, 1, 1], [0, 0, 0]])), "'K' is not a camera matrix"),
    (lambda a: a.update(root_position=np.array([0.0, np.nan, 1.0])), "'root_position' holds non-finite values"),
    (lambda a: a.update(fps=np.float64(0)), "'fps' must be positive"),
    (lambda a: a.pop("t"), "keys missing: ['t']"),
    # The root written in world axes (Z up) instead of the file's (Y up): refused with the axes named.
    (lambda a: a.update(root_position=a["root_position"][0] @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]).T),
     "in the skeleton file's axes"),
])
def test_an_inconsistent_init_file_is_named_and_nothing_is_written(change, text, footage_dir, model_path, tmp_path,
                                                                   capsys):
    arrays = dict(np.load(footage_dir / "truth.npz"))
    change(arrays)
    init = tmp_path / "init.npz"
    np.savez(init, **arrays)
    out = tmp_path / "r"
    _fails(["track", str(footage_dir / "footage.mp4"), "--model", str(model_path), "--out", str(out),
            "--init", str(init), "--particles", "10"], capsys, text)
    assert not out.exists()


def test_footage_of_the_cylinder_body_gets_a_note_on_its_options(footage_dir, model_path, tmp_path, capsys):
    """render's truth.npz names its body: the cylinders' own footage with a person's defaults is told what suits it."""
    from cyclic_motion.tracking.options import TrackerOptions
    from cyclic_motion.tracking.problem import cylinder_footage_note

    with np.load(footage_dir / "truth.npz") as z:
        assert str(z["body"]) == "cylinders"
    argv = ["track", str(footage_dir), "--model", str(model_path), "--particles", "50", "--frames", "2",
            "--no-overlay", "--overwrite"]
    assert main(argv + ["--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "cylinder body" in err and "--ground-clearance 0.025 --hair 0" in err
    assert main(argv + ["--out", str(tmp_path / "b"), "--ground-clearance", "0.025", "--hair", "0"]) == 0
    assert "cylinder body" not in capsys.readouterr().err
    # a person's footage, or an init that does not say, gets none; the options are never changed
    assert cylinder_footage_note("casual", TrackerOptions()) is None
    assert cylinder_footage_note(None, TrackerOptions()) is None
    assert cylinder_footage_note("cylinders", TrackerOptions(hair=0.0)) is None
    assert "--hair 0" in cylinder_footage_note("cylinders", TrackerOptions())
