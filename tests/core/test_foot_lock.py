"""Foot locking: the two-bone IK, and the lock on walks whose root runs ahead of their legs."""

import numpy as np
import pytest

from cyclic_motion.core.eigenwalk import repeat_cycle, walk_cycle
from cyclic_motion.core.errors import SequenceError
from cyclic_motion.core.foot_lock import _leg_ik, contact_slip_speed, leg_lengths, legs_differ, legs_of, lock_feet, scale_legs
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.rotations import euler_to_matrix
from cyclic_motion.core.skate import foot_skate


def test_leg_ik_reaches_the_target_with_the_bones_rigid():
    rng = np.random.default_rng(3)
    n = 50
    hip = rng.normal(size=(n, 3))
    G_thigh = euler_to_matrix(rng.uniform(-0.5, 0.5, (n, 3)), "ZYX")
    G_shin = G_thigh @ euler_to_matrix(np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(0.5, 1.2, n)]), "ZYX")
    thigh, shin = np.array([0.0, -0.45, 0.0]), np.array([0.0, -0.42, 0.0])
    knee = hip + G_thigh @ thigh
    ankle = knee + G_shin @ shin
    target = ankle + rng.uniform(-0.05, 0.05, (n, 3))
    Gt, Gs = _leg_ik(G_thigh, G_shin, hip, knee, ankle, target)
    new_ankle = hip + Gt @ thigh + Gs @ shin
    reach = np.linalg.norm(target - hip, axis=1)
    ok = reach < 0.87 - 1e-3
    assert 10 < ok.sum() < n
    np.testing.assert_allclose(new_ankle[ok], target[ok], atol=1e-9)
    # out of reach: the leg straight, pointing at the target
    u = (target - hip) / reach[:, None]
    np.testing.assert_allclose(new_ankle[~ok], hip[~ok] + 0.87 * u[~ok], atol=1e-5)
    for G in (Gt, Gs):
        np.testing.assert_allclose(G @ G.transpose(0, 2, 1), np.broadcast_to(np.eye(3), G.shape), atol=1e-9)
    # the knee bends the way it did: same side of the hip-ankle line
    side_old = np.cross(ankle - hip, knee - hip)
    side_new = np.cross(new_ankle - hip, hip + Gt @ thigh - hip)
    assert (np.einsum("ni,ni->n", side_old, side_new) > 0).all()


def test_scaled_legs_and_the_default_of_foot_locking(model07):
    skel = model07.skeleton_
    longer = scale_legs(skel, 1.15)
    np.testing.assert_allclose(leg_lengths(longer), 1.15 * leg_lengths(skel), rtol=1e-12)
    # only the legs change: the hips and the spine keep their offsets
    legs = legs_of(skel)
    unchanged = [j for j in range(skel.n_joints) if not np.allclose(longer.offsets[j], skel.offsets[j])]
    assert set(unchanged) >= set(legs[:, 1:].ravel()) and skel.index("Spine") not in unchanged
    assert legs_differ(longer, skel) and not legs_differ(skel, skel)


def _root_ahead(model, factor, n_frames=120):
    """A baked cycle whose root travels ``factor`` times what the legs carry: the feet slide."""
    cycle = walk_cycle(model, [1.0, -1.0], n_frames)
    cycle.root_position[:, [0, 2]] *= factor
    return cycle


@pytest.mark.parametrize("factor", [1.2, 0.8])
def test_lock_pins_the_feet_of_a_walk_whose_root_runs_ahead(model07, walks07, factor):
    cycle = _root_ahead(model07, factor)
    before = foot_skate(repeat_cycle(cycle, 4)).speed
    slip_before = contact_slip_speed(repeat_cycle(cycle, 4))
    locked = lock_feet(cycle, cyclic=True)
    seq = locked.sequence
    after = foot_skate(repeat_cycle(seq, 4)).speed
    train = np.median([foot_skate(s).speed for s in walks07])
    # 20 % of a 1.3 m/s walk is 0.26 m/s of slide. A root that lags leaves the IK room (the knee
    # bends more): the slide goes. One that runs ahead asks for a foot further back than a
    # straight leg reaches at the end of the stance: part of it stays.
    slip_after = contact_slip_speed(repeat_cycle(seq, 4))
    assert slip_before > 0.25 and slip_after < (0.05 if factor < 1 else 0.5) * slip_before
    assert before > 1.5 * train and after < train
    # the cycle closes, only the legs' channels change, the root is untouched
    np.testing.assert_allclose(seq.angles[-1], seq.angles[0], atol=1e-9)
    np.testing.assert_array_equal(seq.root_position, cycle.root_position)
    legs = {model07.skeleton_.names[j] for j in legs_of(model07.skeleton_).ravel()}
    changed = {seq.channels[i].rpartition(":")[0] for i in np.flatnonzero(locked.changed.any(axis=0))}
    assert changed and changed <= legs
    assert not np.array_equal(seq.angles, cycle.angles)
    np.testing.assert_array_equal(seq.angles[:, ~locked.changed.any(axis=0)], cycle.angles[:, ~locked.changed.any(axis=0)])
    # the feet keep their world orientation: only the thighs and shins turn differently
    kin = Kinematics(model07.skeleton_, seq.channels, seq.rotation_order, axes=np.eye(3), dtype=np.float64)
    a, b = (kin(s.angles, s.root_position, s.root_rotation) for s in (cycle, seq))
    feet = [a.slot(int(j)) for j in legs_of(model07.skeleton_)[:, 2]]
    np.testing.assert_allclose(b.linear[feet], a.linear[feet], atol=1e-9)


def test_lock_refuses_incomplete_motion(model07):
    cycle = walk_cycle(model07, [], 40)
    cycle.angles[5, 3] = np.nan
    with pytest.raises(SequenceError, match="complete motion"):
        lock_feet(cycle, cyclic=True)


def test_legs_split_into_twist_segments_measure_and_scale_as_one(model07):
    """Rigify's deform legs: the thigh in two segments (a joint between hip and knee) is one thigh."""
    from dataclasses import replace

    skel = model07.skeleton_
    j = skel.index("LeftUpLeg")
    knee = skel.index("LeftLeg")
    half = skel.offsets[knee] / 2
    names = skel.names[: j + 1] + ("LeftUpLeg.001",) + skel.names[j + 1:]
    shift = lambda p: p + (p > j) if p >= 0 else p  # noqa: E731
    parents = np.array([shift(p) for p in skel.parents[: j + 1]] + [j] + [shift(p) for p in skel.parents[j + 1:]])
    parents[knee + 1] = j + 1
    offsets = np.insert(skel.offsets, j + 1, half, axis=0)
    offsets[knee + 1] = half
    split = replace(skel, names=names, parents=parents, offsets=offsets,
                    orders=skel.orders[: j + 1] + ("",) + skel.orders[j + 1:],
                    end_offsets=np.insert(skel.end_offsets, j + 1, np.nan, axis=0))
    np.testing.assert_allclose(split.rest_positions()[split.index("LeftFoot")], skel.rest_positions()[skel.index("LeftFoot")])
    np.testing.assert_allclose(leg_lengths(split), leg_lengths(skel), rtol=1e-12)
    np.testing.assert_allclose(leg_lengths(scale_legs(split, 1.15)), 1.15 * leg_lengths(skel), rtol=1e-12)
    assert not legs_differ(split, skel)
