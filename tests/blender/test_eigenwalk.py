"""Eigen-walks in Blender: learn from actions, the model in custom properties across save
and reload, plots read off their pixels, cyclic bake, live preview, retarget, fill, refusals."""

import pathlib
import subprocess
import sys

import bpy
import numpy as np
import pytest

from cyclic_motion.blender.action_io import action_to_sequence
from cyclic_motion.blender.actions import channelbag_of, pose_curves, read_curve
from cyclic_motion.blender.model_store import has_model, load_model
from cyclic_motion.core.bvh import read_bvh
from cyclic_motion.core.model import CyclicMotionModel

WALKS = ("07_01", "07_02", "07_03", "07_06")


@pytest.fixture
def learnt(empty_scene, mocap_dir):
    """Four CMU walks imported onto armatures and a model learnt onto the first."""
    for name in WALKS:
        assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / f"{name}.bvh")) == {"FINISHED"}
    for o in bpy.data.objects:
        o.select_set(True)
    holder = bpy.data.objects[WALKS[0]]
    bpy.context.view_layer.objects.active = holder
    assert bpy.ops.cyclic_motion.learn_model() == {"FINISHED"}
    return holder


def test_learn_stores_model_that_survives_save_and_reload(learnt, tmp_path):
    model = load_model(learnt)
    assert model.converged_ and len(model.sources_) == 4 and set(model.sources_) == set(WALKS)
    # The walks are about 130-146 frames per cycle at 120 fps (the keys' rate, not the scene's 24).
    assert np.all((model.periods_ > 120) & (model.periods_ < 155))
    model.save(tmp_path / "before.npz")
    blend = tmp_path / "learnt.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    code = ("import bpy, sys; from cyclic_motion.blender.model_store import has_model, load_model; "
            f"bpy.ops.wm.open_mainfile(filepath={str(blend)!r}); "
            f"load_model(bpy.data.objects[{WALKS[0]!r}]).save({str(tmp_path / 'after.npz')!r}); "
            "import os; sys.stdout.flush(); os._exit(0)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=str(pathlib.Path(__file__).parents[2]))
    assert run.returncode == 0, run.stderr
    a, b = np.load(tmp_path / "before.npz"), np.load(tmp_path / "after.npz")
    assert set(a.files) == set(b.files)
    for k in a.files:
        if a[k].dtype.kind == "f":
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            assert (a[k] == b[k]).all(), k


def test_snr_plot_peak_column_is_the_detected_period(learnt):
    model = load_model(learnt)
    image = bpy.data.images[f"CM SNR ({WALKS[0]}: walk)"]
    w, h = image.size
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    rgb = px.reshape(h, w, 4)[..., :3]
    x0, x1 = image["cm_x_data"]
    u0, u1 = image["cm_x_pixel"]
    # The first sequence's curve is drawn in the first palette colour; its highest pixel is the peak.
    colour = np.array([31, 119, 180]) / 255.0
    mask = np.abs(rgb - colour).max(axis=2) < 0.08
    rows, cols = np.nonzero(mask)
    assert len(cols) > 100  # the curve is really there
    top = rows.max()  # Blender rows count from the bottom
    peak_col = cols[rows >= top - 1].mean()
    period_from_pixels = x0 + (peak_col - u0) / (u1 - u0) * (x1 - x0)
    assert abs(period_from_pixels - model.periods_[list(model.sources_).index(WALKS[0])]) < 2.0


def test_baked_walk_at_zero_is_the_mean_cycle_and_loops(learnt):
    model = load_model(learnt)
    w = learnt.cyclic_motion_walk
    w.cycle_frames = 40
    w.n_cycles = 3
    old = learnt.animation_data.action
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    action = learnt.animation_data.action
    assert action != old and old.name in bpy.data.actions and old.use_fake_user
    curves = pose_curves(channelbag_of(learnt))
    fc = curves["LeftUpLeg"][("rotation_euler", 0)]
    assert len(fc.keyframe_points) == 41 and fc.modifiers[0].type == "CYCLES"
    start = bpy.context.scene.frame_start
    seq, frames = action_to_sequence(learnt, 24.0, gaps="evaluate")
    assert frames[0] == start and frames[-1] == start + 40
    truth = model.evaluate((frames - start) / 40.0)
    got = seq.select(model.channels_).angles
    assert np.abs(got - truth).max() < 1e-5
    # As Blender plays it (Cycles modifier included) over three cycles: the cycle repeats, and
    # the step across the loop (frame 39 -> 40 = 0) is no bigger than the steps within a cycle.
    for path in (("LeftUpLeg", ("rotation_euler", 0)), ("RightLeg", ("rotation_euler", 0)), ("Hips", ("location", 1))):
        curve = curves[path[0]][path[1]]
        vals = np.array([curve.evaluate(f) for f in np.arange(start, start + 120)])
        np.testing.assert_allclose(vals[40:80] - vals[40], vals[:40] - vals[0], atol=1e-5)
        steps = np.abs(np.diff(vals[:40]))
        assert abs(vals[40] - vals[39]) <= 1.2 * steps.max() + 1e-9, path


def test_live_preview_updates_in_place_and_restores_the_users_action(learnt):
    own = learnt.animation_data.action
    w = learnt.cyclic_motion_walk
    w.live_preview = True
    preview = learnt.animation_data.action
    assert preview != own and "Preview" in preview.name
    fc = pose_curves(channelbag_of(learnt))["LeftUpLeg"][("rotation_euler", 0)]
    before = read_curve(fc)[1].copy()
    n_actions = len(bpy.data.actions)
    w.coeffs[0] = 2.0
    after = read_curve(pose_curves(channelbag_of(learnt))["LeftUpLeg"][("rotation_euler", 0)])[1]
    assert len(bpy.data.actions) == n_actions and learnt.animation_data.action == preview  # updated in place
    assert np.abs(after - before).max() > 1e-3
    preview_name = preview.name
    w.live_preview = False
    assert learnt.animation_data.action == own and preview_name not in bpy.data.actions


def test_retarget_eigenwalk_onto_mixamo_keeps_world_directions(learnt, mixamo_rig, direction_errors):
    learnt.cyclic_motion_walk.cycle_frames = 30
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    skel = load_model(learnt).skeleton_
    rig, canon_parent, names = mixamo_rig(bpy.context, skel, np.random.default_rng(7).uniform(-3, 3, 40))
    for o in bpy.data.objects:
        o.select_set(o in (learnt, rig))
    bpy.context.view_layer.objects.active = rig
    assert bpy.ops.cyclic_motion.retarget() == {"FINISHED"}
    assert rig.animation_data.action.name.endswith("on MixamoRig")
    src_seq, _ = action_to_sequence(learnt, 24.0)
    src_seq = src_seq.select(skel.channels())
    src_seq.skeleton = skel
    rows = np.arange(0, 30, 3)
    worst, checked = direction_errors(rig, canon_parent, names, skel, src_seq, rows,
                                      bpy.context.scene.frame_start + rows)
    assert checked > 50 and worst < 1.0, worst


def test_fill_gaps_makes_a_new_action_with_generated_keys(learnt, mocap_dir):
    target = bpy.data.objects["07_02"]
    bpy.context.view_layer.objects.active = target
    original = target.animation_data.action
    curves = pose_curves(channelbag_of(target))
    truth_seq, _ = action_to_sequence(target, 120.0)
    # Delete the knee's keys over a quarter of a cycle: they become missing.
    for i in range(3):
        fc = curves["LeftLeg"][("rotation_euler", i)]
        for k in reversed(range(100, 135)):
            fc.keyframe_points.remove(fc.keyframe_points[k])
    gappy, _ = action_to_sequence(target, 120.0)
    assert np.isnan(gappy.angles).sum() == 35 * 3
    assert bpy.ops.cyclic_motion.fill_gaps(model_object=learnt.name) == {"FINISHED"}
    filled_action = target.animation_data.action
    assert filled_action != original and original.name in bpy.data.actions
    fc = pose_curves(channelbag_of(target))["LeftLeg"][("rotation_euler", 0)]
    types = [k.type for k in fc.keyframe_points]
    assert types.count("GENERATED") == 35 and len(types) == truth_seq.n_frames
    filled, _ = action_to_sequence(target, 120.0)
    cols = list(truth_seq.bone_channels("LeftLeg")[0])
    err = np.abs(filled.angles[100:135, cols] - truth_seq.angles[100:135, cols]).mean()
    lin = np.abs(np.column_stack([np.interp(np.arange(100, 135), [99, 135], truth_seq.angles[[99, 135], c])
                                  for c in cols]) - truth_seq.angles[100:135, cols]).mean()
    assert err < lin  # the model knows the knee's cycle; a straight line does not


def test_export_import_model_round_trip(learnt, tmp_path):
    path = tmp_path / "m.npz"
    assert bpy.ops.cyclic_motion.export_model(filepath=str(path)) == {"FINISHED"}
    other = bpy.data.objects["07_03"]
    bpy.context.view_layer.objects.active = other
    assert bpy.ops.cyclic_motion.import_model(filepath=str(path)) == {"FINISHED"}
    a, b = load_model(learnt), load_model(other)
    np.testing.assert_array_equal(a.components_coef_, b.components_coef_)
    assert CyclicMotionModel.load(path).channels_ == a.channels_


def test_undo_restores_after_each_operator(learnt, data_counts):
    for op in (bpy.ops.cyclic_motion.bake_eigenwalk,):
        before = (data_counts(), learnt.animation_data.action.name)
        bpy.ops.ed.undo_push(message="before")
        assert op() == {"FINISHED"}
        bpy.ops.ed.undo_push(message="after")
        bpy.ops.ed.undo()
        obj = bpy.data.objects[WALKS[0]]
        assert (data_counts(), obj.animation_data.action.name) == before


def test_undo_restores_after_retarget_fill_and_model_import(learnt, data_counts, tmp_path):
    def undoable(run):
        names = {o.name: (o.animation_data.action.name if o.animation_data and o.animation_data.action else None,
                          has_model(o)) for o in bpy.data.objects}
        before = (data_counts(), names)
        bpy.ops.ed.undo_push(message="before")
        run()
        bpy.ops.ed.undo_push(message="after")
        bpy.ops.ed.undo()
        after = {o.name: (o.animation_data.action.name if o.animation_data and o.animation_data.action else None,
                          has_model(o)) for o in bpy.data.objects}
        assert (data_counts(), after) == before

    path = tmp_path / "m.npz"
    bpy.ops.cyclic_motion.export_model(filepath=str(path))

    def retarget():
        for o in bpy.data.objects:
            o.select_set(o.name in (WALKS[0], WALKS[1]))
        bpy.context.view_layer.objects.active = bpy.data.objects[WALKS[1]]
        assert bpy.ops.cyclic_motion.retarget() == {"FINISHED"}

    def import_model():
        bpy.context.view_layer.objects.active = bpy.data.objects[WALKS[3]]
        assert bpy.ops.cyclic_motion.import_model(filepath=str(path)) == {"FINISHED"}

    undoable(retarget)
    undoable(import_model)
    # Fill: undo goes back to the state just before the operator (after the key deletion).
    target = bpy.data.objects[WALKS[2]]
    bpy.context.view_layer.objects.active = target
    fc = pose_curves(channelbag_of(target))["LeftLeg"][("rotation_euler", 0)]
    fc.keyframe_points.remove(fc.keyframe_points[50])
    before = (data_counts(), target.animation_data.action.name)
    bpy.ops.ed.undo_push(message="before fill")
    assert bpy.ops.cyclic_motion.fill_gaps(model_object=WALKS[0]) == {"FINISHED"}
    bpy.ops.ed.undo_push(message="after fill")
    bpy.ops.ed.undo()
    assert (data_counts(), bpy.data.objects[WALKS[2]].animation_data.action.name) == before


def test_undo_removes_a_learnt_model(empty_scene, mocap_dir):
    bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / "07_01.bvh"))
    bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / "07_02.bvh"))
    for o in bpy.data.objects:
        o.select_set(True)
    bpy.ops.ed.undo_push(message="before learn")
    assert bpy.ops.cyclic_motion.learn_model() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="after learn")
    bpy.ops.ed.undo()
    assert all(not has_model(o) for o in bpy.data.objects)


def test_refusals_change_nothing(empty_scene, mocap_dir, data_counts):
    before = data_counts()
    with pytest.raises(RuntimeError, match="select armatures with actions"):
        arm = bpy.data.objects.new("Lonely", bpy.data.armatures.new("Lonely"))
        bpy.context.collection.objects.link(arm)
        bpy.context.view_layer.objects.active = arm
        bpy.ops.cyclic_motion.learn_model()
    with pytest.raises(RuntimeError, match="holds no model"):
        bpy.ops.cyclic_motion.bake_eigenwalk()
    with pytest.raises(RuntimeError, match="holds no model"):
        bpy.ops.cyclic_motion.fill_gaps()
    empty = bpy.data.objects.new("NotArm", None)
    bpy.context.collection.objects.link(empty)
    bpy.context.view_layer.objects.active = empty
    for op in (bpy.ops.cyclic_motion.bake_eigenwalk, bpy.ops.cyclic_motion.fill_gaps, bpy.ops.cyclic_motion.retarget):
        with pytest.raises(RuntimeError, match="make an armature active"):
            op()
    after = data_counts()
    assert after["actions"] == before["actions"] and after["armatures"] == before["armatures"] + 1


def test_model_on_an_armature_whose_bones_do_not_match(one_bone_armature, learnt, tmp_path, data_counts):
    path = tmp_path / "m.npz"
    bpy.ops.cyclic_motion.export_model(filepath=str(path))
    obj = one_bone_armature("Other")
    before = data_counts()
    with pytest.raises(RuntimeError, match="no bone of 'Other' is in the model"):
        bpy.ops.cyclic_motion.import_model(filepath=str(path))
    assert not has_model(obj) and data_counts() == before


def _leg_bone_key_types(obj):
    """Keyframe types of each bone's keys in the object's action: {bone: set of types}."""
    out = {}
    for bone, props in pose_curves(channelbag_of(obj)).items():
        out[bone] = {kp.type for fc in props.values() for kp in fc.keyframe_points}
    return out


def test_retarget_onto_other_legs_locks_the_feet(learnt, mocap_dir):
    """A baked eigen-walk retargeted onto legs 15 % longer and shorter: the root's travel scales with
    the legs, Auto locks the feet (changed keys typed Generated, on the legs only), the skate is
    within 1.5x the training walks' own and the earlier actions are kept."""
    from cyclic_motion.blender.action_io import keys_fps
    from cyclic_motion.blender.rig import build_armature
    from cyclic_motion.core.eigenwalk import repeat_cycle
    from cyclic_motion.core.foot_lock import scale_legs
    from cyclic_motion.core.skate import foot_skate

    train = np.median([foot_skate(read_bvh(mocap_dir / f"{n}.bvh")).speed for n in WALKS])
    learnt.cyclic_motion_walk.cycle_frames = 40
    learnt.cyclic_motion_walk.coeffs[0] = -2.0
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    baked = learnt.animation_data.action
    assert not baked["cyclic_motion_eigenwalk"]["feet_locked"]  # the model's own legs: Auto leaves them
    src, _ = action_to_sequence(learnt, keys_fps(baked, bpy.context.scene))
    legs = {f"{s}{b}" for s in ("Left", "Right") for b in ("UpLeg", "Leg", "Foot")}
    for factor in (1.15, 0.85):
        rig = build_armature(bpy.context, scale_legs(load_model(learnt).skeleton_, factor), f"Legs{factor * 100:.0f}")
        skate, travel = {}, {}
        for mode in ("OFF", "AUTO"):
            for o in bpy.data.objects:
                o.select_set(o in (learnt, rig))
            bpy.context.view_layer.objects.active = rig
            assert bpy.ops.cyclic_motion.retarget(foot_lock=mode) == {"FINISHED"}
            action = rig.animation_data.action
            seq, _ = action_to_sequence(rig, keys_fps(action, bpy.context.scene))
            skate[mode] = foot_skate(repeat_cycle(seq, 4)).speed
            travel[mode] = seq.root_position[-1] - seq.root_position[0]
            generated = {b for b, t in _leg_bone_key_types(rig).items() if "GENERATED" in t}
            if mode == "OFF":
                assert not generated
                unlocked = action
            else:
                assert generated and generated <= legs
                assert unlocked.name in bpy.data.actions and unlocked.use_fake_user
        ratio = travel["OFF"][2] / (src.root_position[-1, 2] - src.root_position[0, 2])
        assert abs(ratio - factor) < 0.03, (factor, ratio)
        assert skate["AUTO"] <= 1.5 * train, (factor, skate, train)
    assert baked.name in bpy.data.actions

def test_retarget_of_mocap_with_gaps_onto_other_legs(learnt, data_counts):
    """A real walk with deleted keys: Auto retargets it unlocked (a warning), On refuses and changes nothing;
    complete, Auto locks it and the planted foot's contact point stops sliding."""
    from cyclic_motion.blender.action_io import keys_fps
    from cyclic_motion.blender.rig import build_armature
    from cyclic_motion.core.foot_lock import contact_slip_speed, scale_legs

    source = bpy.data.objects["07_02"]
    skel = read_bvh(str(pathlib.Path(__file__).resolve().parents[2] / "sample_scenes" / "mocap" / "07_02.bvh")).skeleton
    rig = build_armature(bpy.context, scale_legs(skel, 1.15), "LongLegs")

    def retarget(mode):
        for o in bpy.data.objects:
            o.select_set(o in (source, rig))
        bpy.context.view_layer.objects.active = rig
        return bpy.ops.cyclic_motion.retarget(foot_lock=mode)

    slip = {}
    for mode in ("OFF", "AUTO"):
        assert retarget(mode) == {"FINISHED"}
        seq, _ = action_to_sequence(rig, keys_fps(rig.animation_data.action, bpy.context.scene))
        slip[mode] = contact_slip_speed(seq)
    assert slip["AUTO"] < 0.25 * slip["OFF"], slip
    fc = pose_curves(channelbag_of(source))["LeftLeg"][("rotation_euler", 0)]
    for k in reversed(range(100, 110)):
        fc.keyframe_points.remove(fc.keyframe_points[k])
    before = data_counts()
    with pytest.raises(RuntimeError, match="fill the gaps"):
        retarget("ON")
    assert data_counts() == before
    assert retarget("AUTO") == {"FINISHED"}
    assert all("GENERATED" not in t for t in _leg_bone_key_types(rig).values())


def test_bake_and_live_preview_move_the_root_by_the_planted_foot(learnt, mocap_dir):
    """The root keyed by Bake and by the live preview is the core's contact travel, and it plants the feet."""
    from cyclic_motion.blender.action_io import keys_fps
    from cyclic_motion.core.eigenwalk import repeat_cycle, walk_cycle
    from cyclic_motion.core.rotations import euler_to_matrix
    from cyclic_motion.core.skate import foot_skate

    model = load_model(learnt)
    w = learnt.cyclic_motion_walk
    w.cycle_frames = 36
    w.coeffs[0], w.coeffs[1] = -2.0, 1.0
    truth = walk_cycle(model, [-2.0, 1.0], 36)
    train = np.median([foot_skate(read_bvh(mocap_dir / f"{n}.bvh")).speed for n in WALKS])
    w.live_preview = True
    for label in ("preview", "bake"):
        if label == "bake":
            w.live_preview = False
            assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
        action = learnt.animation_data.action
        assert ("Preview" in action.name) == (label == "preview")
        seq, _ = action_to_sequence(learnt, keys_fps(action, bpy.context.scene))
        np.testing.assert_allclose(seq.root_position, truth.root_position, atol=1e-5, err_msg=label)
        # the pelvis keyed as the core rocks it (the model's tilt curve), not one constant orientation
        keyed = euler_to_matrix(seq.root_rotation, seq.rotation_order)
        np.testing.assert_allclose(keyed, euler_to_matrix(truth.root_rotation, truth.rotation_order), atol=1e-5,
                                   err_msg=label)
        assert foot_skate(repeat_cycle(seq, 4)).speed < train, label
    assert model.root_tilt_curve_ is not None
    assert np.ptp(truth.root_rotation, axis=0).max() > np.radians(5.0)
    # the walk goes forward by about a training stride per cycle, not by the learnt stride exactly
    step = truth.root_position[-1] - truth.root_position[0]
    assert 0.7 * model.stride_length_ < step[2] < 1.2 * model.stride_length_
    assert abs(step[2] - model.stride_length_) > 1e-3


def test_foot_lock_on_a_rig_without_toes(learnt, data_counts):
    """Auto leaves a rig it cannot lock as the angles put it; On refuses before keying anything."""
    from cyclic_motion.blender.rig import build_armature
    from cyclic_motion.core.foot_lock import scale_legs
    from cyclic_motion.core.skeleton import Skeleton

    skel = scale_legs(load_model(learnt).skeleton_, 1.15)
    keep = [j for j, n in enumerate(skel.names) if "Toe" not in n]
    new = {j: i for i, j in enumerate(keep)}
    ends = skel.end_offsets[keep].copy()
    for side in ("Left", "Right"):
        ends[new[skel.index(f"{side}Foot")]] = skel.offsets[skel.index(f"{side}ToeBase")]
    toeless = Skeleton(tuple(skel.names[j] for j in keep), [new.get(int(skel.parents[j]), -1) for j in keep],
                       skel.offsets[keep], tuple(skel.orders[j] for j in keep), ends, skel.unit_scale)
    rig = build_armature(bpy.context, toeless, "NoToes")
    for o in bpy.data.objects:
        o.select_set(o in (learnt, rig))
    bpy.context.view_layer.objects.active = rig
    before = data_counts()
    with pytest.raises(RuntimeError, match="toe bones"):
        bpy.ops.cyclic_motion.retarget(foot_lock="ON")
    assert data_counts() == before
    assert bpy.ops.cyclic_motion.retarget(foot_lock="AUTO") == {"FINISHED"}
    assert all("GENERATED" not in t for t in _leg_bone_key_types(rig).values())


def test_bake_onto_an_armature_with_longer_legs_locks_by_default(learnt, mocap_dir):
    """The model on a rig whose legs are 15 % longer than its skeleton's: Bake scales the root's travel
    with the legs and Auto pins the feet (Generated keys on the legs), the cycle still closing."""
    from cyclic_motion.blender.action_io import keys_fps
    from cyclic_motion.blender.model_store import store_model
    from cyclic_motion.blender.rig import build_armature
    from cyclic_motion.core.eigenwalk import repeat_cycle, walk_cycle
    from cyclic_motion.core.foot_lock import contact_slip_speed, scale_legs
    from cyclic_motion.core.skate import foot_skate

    model = load_model(learnt)
    rig = build_armature(bpy.context, scale_legs(model.skeleton_, 1.15), "LongLegs")
    store_model(rig, model)
    rig.cyclic_motion_walk.cycle_frames = 40
    bpy.context.view_layer.objects.active = rig
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    action = rig.animation_data.action
    assert action["cyclic_motion_eigenwalk"]["feet_locked"]
    assert any("GENERATED" in t for b, t in _leg_bone_key_types(rig).items() if b.endswith("Leg"))
    seq, _ = action_to_sequence(rig, keys_fps(action, bpy.context.scene))
    own = walk_cycle(model, [], 40).root_position
    ratio = (seq.root_position[-1, 2] - seq.root_position[0, 2]) / (own[-1, 2] - own[0, 2])
    assert 1.1 < ratio < 1.16, ratio
    legs = [i for i, c in enumerate(seq.channels) if "Leg" in c or "Foot" in c]
    np.testing.assert_allclose(seq.angles[-1, legs], seq.angles[0, legs], atol=1e-5)
    played = repeat_cycle(seq, 4)
    train = np.median([foot_skate(read_bvh(mocap_dir / f"{n}.bvh")).speed for n in WALKS])
    assert foot_skate(played).speed < train
    rig.cyclic_motion_walk.foot_lock = "OFF"
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    off, _ = action_to_sequence(rig, keys_fps(rig.animation_data.action, bpy.context.scene))
    assert not rig.animation_data.action["cyclic_motion_eigenwalk"]["feet_locked"]
    slip_off, slip_auto = contact_slip_speed(repeat_cycle(off, 4)), contact_slip_speed(played)
    assert slip_auto < 0.25 * slip_off, (slip_auto, slip_off)
    assert action.name in bpy.data.actions  # the locked bake is kept beside the new one
