"""Several models on one armature (a walk and a run): the chosen one drives the sliders and Bake;
files with the single model of store version 1 still load; separate armatures keep their own."""

import bpy
import numpy as np
import pytest

from cyclic_motion.blender.actions import channelbag_of
from cyclic_motion.blender.eigenwalk import cached_model
from cyclic_motion.blender.model_store import (LEGACY_PROP, STORE, _flatten, active_model_name, has_model,
                                               load_model, model_names, model_plots)
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel

WALKS = ("07_01", "07_02", "07_03")
RUNS = ("09_01", "09_02", "09_05")


def _learn(names, holder, model_name):
    for o in bpy.data.objects:
        o.select_set(o.name in names)
    bpy.context.view_layer.objects.active = holder
    bpy.context.scene.cyclic_motion_learn.model_name = model_name
    assert bpy.ops.cyclic_motion.learn_model() == {"FINISHED"}


@pytest.fixture
def walk_and_run(empty_scene, mocap_dir):
    """Three walks and three runs imported; a walk model and a run model learnt onto the first walk."""
    for name in WALKS + RUNS:
        assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / f"{name}.bvh")) == {"FINISHED"}
    holder = bpy.data.objects[WALKS[0]]
    _learn(WALKS, holder, "walk")
    _learn(RUNS, holder, "run")
    return holder


def _baked_cycle_frames(obj):
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    fc = next(iter(channelbag_of(obj).fcurves))
    frames = [k.co[0] for k in fc.keyframe_points]
    return frames[-1] - frames[0]


def test_walk_and_run_on_one_armature_and_the_choice_drives_bake(walk_and_run, mocap_dir):
    holder = walk_and_run
    assert model_names(holder) == ["run", "walk"] and active_model_name(holder) == "run"
    run, walk = load_model(holder, "run"), load_model(holder, "walk")
    assert set(run.sources_) == set(RUNS) and set(walk.sources_) == set(WALKS)
    # the runs are short takes (1.4-1.7 cycles of ~90 frames at 120 fps), the walks ~130-146 frames
    assert np.all((run.periods_ > 80) & (run.periods_ < 100)) and np.all(walk.periods_ > 120)
    # each model keeps its own plots
    assert model_plots(holder, "run") != model_plots(holder, "walk")
    assert all(bpy.data.images.get(n) is not None for n in model_plots(holder, "run") + model_plots(holder, "walk"))
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    w = holder.cyclic_motion_walk
    assert w.model == "run" and cached_model(holder).sources_ == run.sources_
    assert _baked_cycle_frames(holder) == max(2, round(run.period_seconds_ * fps))
    w.model = "walk"  # the user's pick in the panel
    assert active_model_name(holder) == "walk" and cached_model(holder).sources_ == walk.sources_
    assert _baked_cycle_frames(holder) == max(2, round(walk.period_seconds_ * fps))
    # the baked run is a run: its knee flexes further than the walk's (CMU: ~120 deg against ~70)
    w.model = "run"
    knee_run = np.ptp(run.evaluate(np.linspace(0, 1, 200))[:, run.channels_.index("LeftLeg:Xrotation")])
    knee_walk = np.ptp(walk.evaluate(np.linspace(0, 1, 200))[:, walk.channels_.index("LeftLeg:Xrotation")])
    assert np.degrees(knee_run - knee_walk) > 20  # radians in the model
    # removing the chosen model leaves the other one chosen
    assert bpy.ops.cyclic_motion.remove_model() == {"FINISHED"}
    assert model_names(holder) == ["walk"] and w.model == "walk"


def test_models_on_separate_armatures_stay_apart(walk_and_run):
    other = bpy.data.objects[RUNS[0]]
    _learn(RUNS, other, "run")
    assert model_names(other) == ["run"] and model_names(walk_and_run) == ["run", "walk"]
    walk_and_run.cyclic_motion_walk.model = "walk"
    assert active_model_name(other) == "run"
    assert load_model(other).sources_ == load_model(walk_and_run, "run").sources_


def test_store_version_1_file_loads_and_migrates(empty_scene, mocap_dir, tmp_path):
    # a .blend of the previous version: one model in obj["cyclic_motion_model"], plots beside it
    seqs = [read_sequence(mocap_dir / f"{n}.bvh") for n in WALKS]
    model = CyclicMotionModel().fit(seqs)
    assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / f"{WALKS[0]}.bvh")) == {"FINISHED"}
    obj = bpy.data.objects[WALKS[0]]
    obj[LEGACY_PROP] = _flatten(model.to_dict())
    obj["cyclic_motion_plots"] = ["CM SNR"]
    blend = tmp_path / "v1.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    obj = bpy.data.objects[WALKS[0]]
    assert has_model(obj) and model_names(obj) == ["model"] and obj.cyclic_motion_walk.model == "model"
    assert model_plots(obj) == ["CM SNR"]
    np.testing.assert_array_equal(load_model(obj).mean_coef_, model.mean_coef_)
    # storing a second model moves the first into the store, unchanged
    bpy.context.view_layer.objects.active = obj
    path = tmp_path / "run.npz"
    CyclicMotionModel().fit([read_sequence(mocap_dir / f"{n}.bvh") for n in RUNS]).save(path)
    assert bpy.ops.cyclic_motion.import_model(filepath=str(path)) == {"FINISHED"}
    assert LEGACY_PROP not in obj.keys() and STORE in obj.keys()
    assert model_names(obj) == ["model", "run"] and active_model_name(obj) == "run"
    np.testing.assert_array_equal(load_model(obj, "model").mean_coef_, model.mean_coef_)
    assert model_plots(obj, "model") == ["CM SNR"]


def test_unknown_store_version_is_refused(empty_scene, mocap_dir):
    assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / f"{WALKS[0]}.bvh")) == {"FINISHED"}
    obj = bpy.data.objects[WALKS[0]]
    obj[STORE] = {"store_version": 99, "active": "", "models": {}, "plots": {}}
    with pytest.raises(Exception, match="store version 99"):
        load_model(obj)
