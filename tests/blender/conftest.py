"""Blender tier: the add-on registered once in this bpy process; each test starts from an empty scene."""

import bpy
import pytest

import cyclic_motion


@pytest.fixture(scope="session", autouse=True)
def addon():
    registered = hasattr(bpy.types, "CYCLIC_MOTION_OT_import_mocap")
    if not registered:
        cyclic_motion.register()
    yield
    if not registered:
        cyclic_motion.unregister()


@pytest.fixture
def empty_scene():
    """An empty factory scene; returns bpy.context."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context


def _data_counts():
    return {k: len(getattr(bpy.data, k)) for k in ("objects", "armatures", "actions", "meshes", "images", "cameras")}


@pytest.fixture
def data_counts():
    """A function returning the numbers of the data-blocks an operator could leave behind."""
    return _data_counts
