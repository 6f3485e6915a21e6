"""The flight phase of a runner: take-off, ballistic flight and landing (core/foot_contact.flight_step),
on a synthetic hop of known trajectory and on the shipped CMU run and walks; the ground term in the air."""

import os

import numpy as np
import pytest

from cyclic_motion.core.body import BodyModel
from cyclic_motion.core.foot_contact import FOOT_SPECS, GRAVITY, FootContact, flight_step
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.rotations import euler_to_matrix
from cyclic_motion.core.walk_level import floor_tilt
from cyclic_motion.tracking.terms.ground import GroundTerm

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")


def replay(stance, fps):
    """Run flight_step over stance heights (F,), the root on the floor while on the ground: (airborne, root) (F,)."""
    air, y, v = np.zeros(1, bool), stance[:1].copy(), np.zeros(1)
    flags, root = [False], [stance[0]]
    for k in range(1, len(stance)):
        air, height, v = flight_step(air, y, v, stance[k - 1:k], stance[k:k + 1], fps)
        y = np.where(air, height, stance[k:k + 1])
        flags.append(bool(air[0]))
        root.append(float(y[0]))
    return np.array(flags), np.array(root)


def test_a_hop_of_known_trajectory_flies_ballistically_and_lands():
    # The stance height rises at 1 m/s (a push-off), then the legs fold: it drops 0.15 m in 3 frames
    # and stays there. Truth: after the push the root flies the parabola y0 + v t - g t^2 / 2 (on
    # the discrete grid: v and g per frame) and lands when it comes down to the folded stance height.
    fps = 60.0
    v, fall = 1.0 / fps, GRAVITY / fps**2
    push = 1.0 + v * np.arange(20)
    fold = push[-1] - np.array([0.05, 0.10, 0.15])
    stance = np.concatenate([push, fold, np.full(40, fold[-1])])
    air, root = replay(stance, fps)
    assert not air[:20].any()                         # on the ground while the legs carry the body up
    assert air[20]                                    # takes off as soon as the legs fold away
    # the ballistic arc from the last ground frame: speed from the ground (the blended average of a
    # steady push, v to 2e-6 of it after 19 frames from 0), gravity every frame
    k = np.arange(1, 60)
    arc = push[-1] + np.cumsum(v - fall * k)
    landed = int(np.argmax(~air[20:])) + 20
    np.testing.assert_allclose(root[20:landed], arc[:landed - 20], atol=1e-6)
    # it lands at the first frame the arc would put the lowest foot under the floor, and stays down
    assert arc[landed - 20] <= stance[landed] < arc[landed - 21]
    assert not air[landed:].any()


def _levelled_stance(name):
    """Per frame at 120 fps: root heights that put the lowest foot on the floor, and whether a foot is truly down."""
    s = read_sequence(os.path.join(MOCAP, f"{name}.bvh"))
    contact = FootContact(BodyModel(s.skeleton, specs=FOOT_SPECS), s.channels, s.rotation_order)
    points = contact.points(s.angles, euler_to_matrix(s.root_rotation, s.rotation_order))
    low = points[points[:, 1].argmin(axis=0), :, np.arange(points.shape[2])] + s.root_position
    # the capture floor is tilted: heights above the plane through the contacts (world Z up)
    _, clearance = floor_tilt(np.column_stack([low[:, 0], -low[:, 2], low[:, 1]]))
    return s.root_position[:, 1] - clearance, clearance > 0.02


def _events(flags):
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


@pytest.mark.parametrize("fps", [60.0, 30.0])
def test_the_cmu_run_takes_off_and_the_walks_stay_on_the_ground(fps):
    stance, truly_up = _levelled_stance("09_01")
    step = int(round(120 / fps))
    air, _ = replay(stance[::step], fps)
    truth = truly_up[::step]
    assert 0.3 < truth.mean() < 0.5                   # the run's clearance above 2 cm, most of it flight
    flights = [(a, b) for a, b in _events(truth) if b - a >= 0.05 * fps]   # 50 ms or more
    hit = [air[a:b].any() for a, b in flights]
    if fps == 60.0:
        assert len(flights) >= 3 and all(hit)           # every flight is seen
        assert (air & truth).sum() > 0.5 * air.sum()    # and mostly when the runner is up
    else:
        assert sum(hit) >= 2                            # at 30 fps a flight is 3-5 frames: most are seen
    for name in ("07_01", "02_01"):
        stance, _ = _levelled_stance(name)
        air, _ = replay(stance[::step], fps)
        assert air.mean() < (0.05 if fps == 60.0 else 0.01), name


def test_the_ground_term_in_the_air_penalises_only_a_foot_below_the_floor():
    term = GroundTerm(floor=0.1, sigma=0.01)
    low = np.array([0.1, 0.15, 0.08, 0.15, 0.08])
    airborne = np.array([False, False, False, True, True])
    ld = term.log_density(low, airborne)
    assert ld[0] == 0.0 and ld[1] == pytest.approx(-12.5) and ld[2] == pytest.approx(-2.0)
    assert ld[3] == 0.0 and ld[4] == pytest.approx(-2.0)
    np.testing.assert_array_equal(term.log_density(low), term.log_density(low, np.zeros(5, bool)))
