"""Foot skate measure, root travel from the planted foot, and the shared foot contact."""

import numpy as np
import pytest

from cyclic_motion.core.body import BodyModel
from cyclic_motion.core.eigenwalk import walk_cycle
from cyclic_motion.core.errors import SequenceError
from cyclic_motion.core.foot_contact import FootContact, forward_direction
from cyclic_motion.core.root_travel import model_tilt, model_travel, tilt_at
from cyclic_motion.core.skate import foot_skate, stance_speed


def test_stance_speed_of_known_toe_tracks():
    """Toes that slide at 0.05 and 0.02 m/s on the floor and swing fast above it."""
    fps, T = 100.0, 400
    t = np.arange(T) / fps
    swing = (np.arange(T) // 50) % 2 == 1                      # 0.5 s stance, 0.5 s swing
    toes = np.zeros((T, 2, 3))
    for f, slip in enumerate((0.05, 0.02)):
        v = np.where(swing, 3.0, slip)                         # m/s along Z
        toes[:, f, 2] = np.concatenate([[0.0], np.cumsum(v[1:] / fps)])
        toes[:, f, 0] = 0.2 * f
        toes[:, f, 1] = np.where(swing, 0.1 + 0.05 * np.sin(np.pi * (t % 0.5) / 0.5), 0.005 * f)
    r = stance_speed(toes, fps)
    np.testing.assert_allclose(r.per_foot, (0.05, 0.02), atol=1e-9)
    assert r.speed == pytest.approx(0.035)
    np.testing.assert_allclose(r.stance_fraction, 0.5)
    with pytest.raises(SequenceError, match="toe positions"):
        stance_speed(toes[:2], fps)


def test_real_walks_plant_their_toes_and_a_frozen_root_skates(walks07):
    for seq in walks07:
        real = foot_skate(seq).speed
        frozen = seq.copy()
        frozen.root_position = np.broadcast_to(seq.root_position.mean(axis=0), seq.root_position.shape).copy()
        # heel-toe roll: a real walk's planted toe moves slowly; held in place
        # (a treadmill) the planted toe moves backwards at walking speed
        assert 0.02 < real < 0.2, seq.source
        assert foot_skate(frozen).speed > 0.8, seq.source


def test_synthesised_walks_skate_no_more_than_the_training_walks(model07, walks07):
    train = np.median([foot_skate(s).speed for s in walks07])
    settings = [None, [2.0], [-2.0], [0.0, 2.0], [0.0, -2.0], [0.0, 0.0, 2.0], [0.0, 0.0, -2.0]]
    for c in settings:
        for speed in (0.8, 1.0, 1.25):
            s = model07.synthesize(c, n_cycles=4, fps=120.0, speed=speed)
            assert foot_skate(s).speed <= 1.5 * train, (c, speed)
    # the learnt stride alone (the root at its own speed) slides the feet
    s = model07.synthesize([-2.0], n_cycles=4, fps=120.0)
    s.root_position[:, [0, 2]] = 0.0
    s.root_position[:, 2] = np.arange(s.n_frames) / (model07.period_seconds_ * 120.0) * model07.stride_length_
    assert foot_skate(s).speed > 2.0 * train


def test_planted_foot_contact_point_stays_put(model07):
    """The contact sample the travel plants at t - 1 is at the same world place at t."""
    c = np.zeros(model07.n_components_)
    c[0] = model07.sigma_[0]
    travel = model_travel(model07, c, steps=128)
    contact = FootContact(BodyModel(model07.skeleton_), model07.channels_, model07.rotation_order_)
    angles = model07.evaluate(travel.grid, c)
    angles[-1] = angles[0]
    tilt = model_tilt(model07, travel.grid)
    tilt[-1] = tilt[0]
    pts = contact.points(angles, tilt).astype(np.float64)   # (2S, 3, 129)
    world = pts + travel.travel.T[None]
    S = pts.shape[0] // 2
    for k in range(128):
        f = travel.foot[k]
        i = f * S + np.argmin(pts[f * S:(f + 1) * S, 1, k])
        np.testing.assert_allclose(world[i, [0, 2], k + 1], world[i, [0, 2], k], atol=1e-5)
    # both feet take turns, and the walk goes forward (+Z) by about a training stride
    assert 0.3 < travel.foot.mean() < 0.7
    assert 0.7 * model07.stride_length_ < travel.per_cycle[2] < 1.2 * model07.stride_length_


def test_cycle_closes_with_the_travel_as_offset(model07):
    seq = walk_cycle(model07, [1.0, -0.5], 40)
    np.testing.assert_array_equal(seq.angles[-1], seq.angles[0])
    c = np.zeros(model07.n_components_)
    c[:2] = np.array([1.0, -0.5]) * model07.sigma_[:2]
    per_cycle = model_travel(model07, c).per_cycle
    step = seq.root_position[-1] - seq.root_position[0]
    np.testing.assert_allclose(np.linalg.norm(step), np.linalg.norm(per_cycle), rtol=1e-12)
    # turned to face where it goes: along the toes' rest direction (CMU: +Z within a degree), yaw constant
    forward = forward_direction(model07.skeleton_)
    np.testing.assert_allclose(step, np.linalg.norm(step) * forward, atol=1e-9)
    assert forward[2] > np.cos(np.radians(1.0))
    np.testing.assert_array_equal(seq.root_rotation[-1], seq.root_rotation[0])
    # a long synthesis repeats the same cycle: one period later, one offset further
    s = model07.synthesize([1.0, -0.5], n_cycles=3, fps=120.0)
    period = model07.period_seconds_ * 120.0
    k = np.arange(int(period))
    (later, _), (now, _) = model07.root_path(c, k / period + 1.0), model07.root_path(c, k / period)
    np.testing.assert_allclose(later - now, np.tile(step, (k.size, 1)), atol=1e-9)
    assert s.root_position[0, 2] == 0.0 and s.root_position[-1, 2] > 2.5 * step[2]


def test_tracker_uses_the_shared_contact():
    """One implementation: the tracker's names are the core's (no copy to drift apart)."""
    from cyclic_motion.core import foot_contact, kinematics
    from cyclic_motion.tracking import engine, geometry

    assert engine.FootContact is foot_contact.FootContact
    assert geometry.place_points is kinematics.place_points


def test_mean_tilt_recovers_a_known_pelvis_tilt(walks07):
    """Walks turned to other headings and tilted by a known pitch give back that pitch alone."""
    from cyclic_motion.core.rotations import axis_rotation, matrix_to_euler
    from cyclic_motion.core.root_travel import mean_tilt

    tilt = axis_rotation("X", np.radians(8.0)) @ axis_rotation("Z", np.radians(-3.0))
    made = []
    for k, seq in enumerate(walks07[:3]):
        s = seq.copy()
        # each frame: a heading of its own walk, the known tilt, and a small sway that averages out
        sway = np.radians(4.0) * np.sin(2 * np.pi * np.arange(s.n_frames) / 60.0)
        R = axis_rotation("Y", 0.7 * k) @ tilt @ axis_rotation("Y", sway)
        s.root_rotation = matrix_to_euler(R, s.rotation_order)
        made.append(s)
    got = mean_tilt(made)
    # the tilt is known up to a yaw (the heading is measured, not given): compare what it does to "up"
    # and to the forward direction's height
    up = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(got @ up, tilt @ up, atol=2e-3)
    f = forward_direction(walks07[0].skeleton)
    assert abs((got @ f)[1] - (tilt @ f)[1]) < 2e-3
    assert np.allclose(mean_tilt([]), np.eye(3))


def test_tilt_curve_recovers_a_known_pelvis_rock(walks07):
    """Walks rocked by a known roll once a cycle, at their own headings, give back the rock per phase."""
    from cyclic_motion.core.rotations import axis_rotation, matrix_to_euler
    from cyclic_motion.core.root_travel import tilt_curve

    periods, offsets, made = [120.0, 97.5, 133.0], [10.0, 41.25, 77.0], []
    for k, seq in enumerate(walks07[:3]):
        s = seq.copy()
        phase = np.mod((np.arange(s.n_frames) - offsets[k]) / periods[k], 1.0)
        roll = np.radians(5.0) * np.sin(2 * np.pi * phase)
        # a heading of its own that wobbles with the pelvis's rotation, the rock, a fixed pitch
        yaw = 0.7 * k + np.radians(4.0) * np.cos(2 * np.pi * phase)
        R = axis_rotation("Y", yaw) @ axis_rotation("Z", roll) @ axis_rotation("X", np.radians(6.0))
        s.root_rotation = matrix_to_euler(R, s.rotation_order)
        made.append(s)
    curve = tilt_curve(made, periods, offsets, bins=16)
    assert curve.shape == (16, 3, 3)
    centres = (np.arange(16) + 0.5) / 16
    up = np.array([0.0, 1.0, 0.0])
    for b in range(16):
        # each bin averages phases across its width: the rock at the centre, within the spread of the bin
        want = axis_rotation("Z", np.radians(5.0) * np.sin(2 * np.pi * centres[b])) @ axis_rotation("X", np.radians(6.0))
        assert np.degrees(np.arccos(np.clip((curve[b] @ up) @ (want @ up), -1, 1))) < 0.3
    # a bin no frame falls in leaves no curve (nothing to pull towards)
    assert tilt_curve(made[:1], [1e6], [0.0], bins=16) is None
    assert tilt_curve([], [], []) is None


def test_the_learnt_tilt_curve_rocks_the_pelvis_once_a_cycle(model07):
    """On the real subject-07 walks the roll swings each way once a cycle; the mean of the curve is the mean tilt."""
    from scipy.spatial.transform import Rotation

    curve = model07.root_tilt_curve_
    assert curve is not None and curve.shape[1:] == (3, 3)
    roll = np.degrees(Rotation.from_matrix(curve).as_euler("YZX")[:, 1])
    assert roll.max() > 3.0 and roll.min() < -3.0
    # one swing a cycle: the first harmonic carries most of it
    spectrum = np.abs(np.fft.rfft(roll - roll.mean()))
    assert np.argmax(spectrum) == 1
    up = np.array([0.0, 1.0, 0.0])
    mean_up = (curve @ up).mean(axis=0)
    assert np.degrees(np.arccos(mean_up @ (model07.root_tilt_ @ up) / np.linalg.norm(mean_up))) < 1.5


def test_the_synthesised_pelvis_rocks_as_the_captures_and_keeps_one_heading(model07):
    """The eigen-walk's root is the model's tilt at each phase turned by one constant yaw."""
    from cyclic_motion.core.rotations import euler_to_matrix
    from scipy.spatial.transform import Rotation

    n = 40
    seq = walk_cycle(model07, [1.0, -0.5], n)
    R = euler_to_matrix(seq.root_rotation, model07.rotation_order_)
    want = tilt_at(model07.root_tilt_curve_, np.arange(n + 1) / n)
    turn = R @ np.swapaxes(want, 1, 2)          # what is left once the tilt is taken out: the heading
    yaw = Rotation.from_matrix(turn).as_rotvec()
    np.testing.assert_allclose(yaw[:, [0, 2]], 0.0, atol=1e-9)     # a turn about the vertical (Y) alone
    np.testing.assert_allclose(yaw[:, 1], yaw[0, 1], atol=1e-9)    # and the same one all cycle
    # the pelvis rolls each way by degrees within the cycle, as the curve does
    roll = np.degrees(Rotation.from_matrix(R).as_euler("YZX")[:, 1])
    assert np.ptp(roll) > 5.0
    # keyed Euler angles move a little from key to key (no turn through 2 pi)
    assert np.abs(np.diff(seq.root_rotation, axis=0)).max() < np.radians(3.0)


def test_a_model_without_the_curve_keeps_its_constant_tilt(model07):
    curve = model07.root_tilt_curve_
    try:
        model07.root_tilt_curve_ = None
        seq = walk_cycle(model07, [1.0, -0.5], 40)
        np.testing.assert_array_equal(model_tilt(model07, [0.1, 0.7]), np.stack([model07.root_tilt_] * 2))
    finally:
        model07.root_tilt_curve_ = curve
    assert np.ptp(seq.root_rotation, axis=0).max() == 0.0


def test_synthesised_stride_equals_the_captured_stride_of_each_training_cycle(model07, walks07):
    """At a training cycle's own coefficients the planted foot carries the root as far as the capture did.

    Standing the pelvis upright (the tilt left out) made every cycle 5-12 % shorter than its capture.
    """
    from cyclic_motion.core.foot_lock import leg_lengths
    from cyclic_motion.core.fpca import dissect

    scores = iter(model07.fpca_.scores)
    diffs, upright = [], []
    for seq, period, offset in zip(walks07, model07.periods_, model07.offsets_):
        cut = dissect(seq.angles, period, offset, model07.n_samples, max_gap=3)
        keep = (~np.isnan(cut)).mean(axis=(1, 2)) >= model07.min_cycle_observed
        leg = np.mean(leg_lengths(seq.skeleton))
        for k in np.arange(-1, len(keep) - 1)[keep]:
            c = next(scores)
            a, b = offset + k * period, offset + (k + 1) * period
            if a < 0 or b > seq.n_frames - 1:
                continue
            t = np.arange(seq.n_frames)
            ends = [np.array([np.interp(x, t, seq.root_position[:, i]) for i in (0, 2)]) for x in (a, b)]
            captured = np.hypot(*(ends[1] - ends[0])) / leg
            d = model_travel(model07, c, steps=128).per_cycle
            diffs.append(np.hypot(d[0], d[2]) / leg / captured - 1.0)
            flat, curve = model07.root_tilt_, model07.root_tilt_curve_
            try:
                model07.root_tilt_, model07.root_tilt_curve_ = np.eye(3), None
                d = model_travel(model07, c, steps=128).per_cycle
            finally:
                model07.root_tilt_, model07.root_tilt_curve_ = flat, curve
            upright.append(np.hypot(d[0], d[2]) / leg / captured - 1.0)
    assert len(diffs) >= 8
    assert np.max(np.abs(diffs)) < 0.04 and abs(np.median(diffs)) < 0.01, diffs
    assert np.max(upright) < -0.04, upright
