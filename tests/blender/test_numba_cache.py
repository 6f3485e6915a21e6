"""numba's cache directory inside Blender: the extension's user directory, not its own folder."""

from cyclic_motion.blender.numba_cache import extension_package


def test_the_extension_package_is_found_from_any_of_its_modules():
    assert extension_package("bl_ext.user_default.cyclic_motion.cyclic_motion.blender") == \
        "bl_ext.user_default.cyclic_motion"
    assert extension_package("bl_ext.blender_org.cyclic_motion") == "bl_ext.blender_org.cyclic_motion"
    # A development checkout imported as plain ``cyclic_motion`` keeps numba's default.
    assert extension_package("cyclic_motion.blender") is None
