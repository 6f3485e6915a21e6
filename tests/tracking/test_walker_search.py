"""The walker search: an init without a pose, ``--auto-init``, and the start found against the footage's truth."""

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.core.errors import TrackingError
from cyclic_motion.core.retarget import BVH_TO_BLENDER
from cyclic_motion.core.rotations import euler_to_matrix
from cyclic_motion.tracking.options import TrackerOptions
from cyclic_motion.tracking.problem import POSE_KEYS, load_problem
from cyclic_motion.tracking.result import INIT_RESULT_KEYS
from cyclic_motion.tracking.walker_search import SearchOptions, find_walker, heading_of

#: Small and quick: two short filters of 200 particles.
QUICK = SearchOptions(keep=2, particles=200)


@pytest.fixture(scope="module")
def poseless(footage_dir):
    """The sample footage's truth.npz as a user's init: camera, skeleton, floor, no pose."""
    with np.load(footage_dir / "truth.npz") as z:
        keep = ("K", "R", "t", "resolution", "channels", "fps", "rotation_order", "floor")
        return {k: z[k] for k in z.files if k in keep or k.startswith("skeleton_")}


@pytest.fixture(scope="module")
def found(footage_dir, model, poseless):
    problem = load_problem(footage_dir, model, init=poseless, n_frames=40)
    assert problem.start is None
    return find_walker(problem, TrackerOptions(), QUICK)


def _frames(footage_dir, n):
    from cyclic_motion.tracking.frames import read_frames

    return read_frames(footage_dir, n_frames=n, colour=True)[1]


def test_an_init_without_floor_or_camera_key_is_refused_naming_it(footage_dir, model, poseless):
    for key in ("floor", "K", "t"):
        init = {k: v for k, v in poseless.items() if k != key}
        with pytest.raises(TrackingError, match=repr(key) if key == "floor" else key):
            load_problem(footage_dir, model, init=init, n_frames=5)


def test_a_partial_pose_is_refused_naming_what_is_missing(footage_dir, model, poseless):
    with np.load(footage_dir / "truth.npz") as z:
        init = dict(poseless, angles=z["angles"][0])
    with pytest.raises(TrackingError, match="root_position"):
        load_problem(footage_dir, model, init=init, n_frames=5)


def test_auto_init_never_reads_the_pose(footage_dir, model, poseless):
    # A pose that could not be read at all (wrong shapes, NaN) passes with auto_init: it is dropped unread.
    init = dict(poseless, angles=np.full(3, np.nan), root_position=np.zeros(2), root_rotation="x")
    with pytest.raises(TrackingError):
        load_problem(footage_dir, model, init=init, n_frames=5)
    assert load_problem(footage_dir, model, init=init, n_frames=5, auto_init=True).start is None
    # Rendered footage with --auto-init: truth.npz's pose is not used either.
    assert load_problem(footage_dir, model, n_frames=5, auto_init=True).start is None


def test_the_search_finds_heading_position_and_size(found, footage_dir):
    with np.load(footage_dir / "truth.npz") as z:
        truth_heading = heading_of(euler_to_matrix(z["root_rotation"][0], str(z["rotation_order"])))
        truth_root = z["root_position"][0] @ BVH_TO_BLENDER.T
    r = found.report
    assert set(INIT_RESULT_KEYS) <= set(r)
    error = abs((float(r["init_heading"]) - truth_heading + 180) % 360 - 180)
    assert error <= 20, (r["init_heading"], truth_heading)
    # On the floor, within 0.4 m of the truth's root (at 4.6 m from a camera 0.7 m high, 1 px of the feet row
    # is 0.12 m of depth at 320x240), and the body's size (the truth is the skeleton's own: S = 1).
    assert np.hypot(*(r["init_position"][:2] - truth_root[:2])) < 0.4
    assert abs(float(r["init_scale"]) - 1.0) < 0.08
    assert found.start.rotation.shape == (3, 3) and 0 <= found.start.phase < 1


def test_no_walker_in_an_empty_scene(footage_dir, model, poseless):
    clip = _frames(footage_dir, 40)
    empty = np.repeat(np.median(clip, axis=0).astype(np.uint8)[None], 20, axis=0)
    problem = load_problem(empty, model, init=poseless)
    with pytest.raises(TrackingError, match="no walker found in frames 0-7"):
        find_walker(problem, TrackerOptions(), QUICK)


def test_no_walker_when_it_enters_later(footage_dir, model, poseless):
    clip = _frames(footage_dir, 60)
    background = np.median(clip, axis=0).astype(np.uint8)
    late = np.concatenate([np.repeat(background[None], 5, axis=0), clip[5:40]])
    problem = load_problem(late, model, init=poseless)
    with pytest.raises(TrackingError, match=r"no walker found in frames 0-7 .*frames 0-4\)"):
        find_walker(problem, TrackerOptions(), QUICK)


def test_track_a_video_with_an_init_without_pose(footage_dir, model_path, poseless, tmp_path, capsys):
    init = tmp_path / "init.npz"
    np.savez(init, **poseless)
    out = tmp_path / "r"
    assert main(["track", str(footage_dir / "footage.mp4"), "--init", str(init), "--model", str(model_path),
                 "--out", str(out), "--particles", "100", "--frames", "40", "--quiet", "--no-overlay"]) == 0
    with np.load(out / "result.npz") as z:
        for k in INIT_RESULT_KEYS:
            assert k in z.files, k
        assert z["joints"].shape == (40, 15, 3) and z["init_seconds"] > 0
    # Without the floor: one line naming the key, exit 2, nothing written.
    np.savez(init, **{k: v for k, v in poseless.items() if k != "floor"})
    bad = tmp_path / "bad"
    assert main(["track", str(footage_dir / "footage.mp4"), "--init", str(init), "--model", str(model_path),
                 "--out", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'floor'" in err[0] and not bad.exists()


def test_a_camera_only_init_takes_the_models_skeleton(footage_dir, model, poseless):
    # The camera command's file (camera, floor, fps) is enough: the model's training skeleton stands in.
    camera_only = {k: poseless[k] for k in ("K", "R", "t", "resolution", "fps", "floor")}
    problem = load_problem(footage_dir, model, init=camera_only, n_frames=5)
    assert problem.start is None and problem.skeleton.names == model.skeleton_.names
    with np.load(footage_dir / "truth.npz") as z:
        posed = dict(camera_only, **{k: z[k][0] for k in POSE_KEYS})
    with pytest.raises(TrackingError, match="skeleton"):
        load_problem(footage_dir, model, init=posed, n_frames=5)


def test_the_walker_is_the_person_on_the_floor_not_the_man_on_the_box(tmp_path):
    # The shipped real clip: frame 0 shows the woman entering on the right (columns about 724-795)
    # and a man standing on a utility box on the left (columns about 280-360, his feet above the
    # horizon). Only she stands on the floor with a person's image height there.
    import os

    from cyclic_motion.core.camera_calibration import read_calibration_toml
    from cyclic_motion.tracking.foreground import ForegroundModel
    from cyclic_motion.tracking.frames import FrameSource
    from cyclic_motion.tracking.walker_search import lock_on, person_candidates

    real = os.path.join(os.path.dirname(__file__), "..", "..", "sample_scenes", "real")
    frames = FrameSource(os.path.join(real, "walk_side.mp4"), n_frames=40)
    camera = read_calibration_toml(os.path.join(real, "calibration.toml"), resolution=frames.size)
    fg = ForegroundModel(frames, shadows=False)
    assert fg.top(0) < 100                             # unfocused, the man's head is the upper edge
    found = person_candidates(fg.mask(0), camera, 0.0)
    assert found and 700 < 0.5 * (found[0][1][0] + found[0][1][2]) < 800
    assert all(not (250 < 0.5 * (box[0] + box[2]) < 380) for _, box in found)
    lock_on(fg, camera, 0.0, range(40))
    for t in (0, 20, 39):
        cols = np.nonzero(fg.mask(t).any(axis=0))[0]
        assert cols.min() > 450 and fg.top(t) > 200, (t, cols.min(), fg.top(t))   # her alone, head below row 200
