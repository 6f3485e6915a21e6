"""The ground term's clearance: where the body model's lowest point sits above the floor over a walk."""

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.core.errors import TrackingError
from cyclic_motion.core.footage_plan import plan_footage
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.truth import read_truth
from cyclic_motion.tracking.engine import Tracker
from cyclic_motion.tracking.options import TrackerOptions
from cyclic_motion.tracking.problem import load_problem
from cyclic_motion.tracking.terms.ground import contact_height

from .conftest import truth_state


def _clearance(path):
    plan = plan_footage(read_sequence(path), fps=30.0)
    return plan.lowest - plan.floor


def test_the_cylinder_body_hovers_above_the_floor_of_its_footage(mocap_dir):
    # The floor of cylinder footage is the body's lowest point over the clip; the heel-less feet touch it only
    # there, and in the shipped subject-07 walks hover 14-21 mm above it on average.
    for path in sorted(mocap_dir.glob("07_*.bvh")):
        c = _clearance(path)
        assert c.min() == 0.0
        assert 0.01 < c.mean() < 0.025, (path.name, c.mean())


def test_the_ground_term_centred_on_the_measured_hover_is_where_the_true_feet_are(footage_dir, model, mocap_dir):
    truth = read_truth(footage_dir)
    problem = load_problem(footage_dir, model, n_frames=30)
    assert not problem.floor_is_lowest
    assert Tracker(problem, TrackerOptions(particles=30)).term("ground").floor == pytest.approx(float(truth["floor"]))
    # The sample footage is the cylinder body walking 02_01: its hover, measured from the mocap alone...
    hover = float(_clearance(mocap_dir / "02_01.bvh").mean())
    options = TrackerOptions(particles=30, ground_clearance=round(hover, 3))
    tracker = Tracker(problem, options)
    ground = tracker.term("ground")
    assert ground.floor == pytest.approx(float(truth["floor"]) + options.ground_clearance)
    # ...is that of the true poses over the footage's frames (above the floor, never below it), and the term's
    # centre lies nearer their feet than the floor does.
    lows = []
    for t in range(30):
        angles, root, rot = truth_state(tracker, truth, t)
        _, _, _, pose = tracker.geometry.place(angles.astype(np.float32), root, rot)
        lows.append(tracker.geometry.extremes(pose)[0][0])
    lows = np.array(lows)
    assert np.all(lows >= float(truth["floor"]) - 1e-4)
    assert abs(np.mean(lows) - float(truth["floor"]) - hover) < 0.006
    assert abs(np.mean(lows - ground.floor)) < abs(np.mean(lows - float(truth["floor"])))


def test_a_floor_taken_from_the_frame0_pose_has_no_clearance(footage_dir, model):
    truth = read_truth(footage_dir)
    init = {k: truth[k] for k in truth if k != "floor"}
    init["angles"], init["root_position"], init["root_rotation"] = (truth[k][0] for k in
                                                                     ("angles", "root_position", "root_rotation"))
    problem = load_problem(footage_dir, model, init=init, n_frames=5)
    assert problem.floor_is_lowest
    assert contact_height(problem, TrackerOptions()) == problem.floor


@pytest.mark.parametrize("bad", [-0.001, 0.2])
def test_a_clearance_out_of_range_is_refused_and_nothing_is_written(bad, footage_dir, model_path, tmp_path, capsys):
    with pytest.raises(TrackingError, match="ground clearance"):
        TrackerOptions(ground_clearance=bad).check()
    out = tmp_path / "r"
    assert main(["track", str(footage_dir), "--model", str(model_path), "--out", str(out),
                 "--ground-clearance", str(bad), "--quiet"]) == 2
    assert "ground clearance" in capsys.readouterr().err
    assert not out.exists()
