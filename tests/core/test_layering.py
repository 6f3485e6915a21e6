"""The layering of docs/ARCHITECTURE.md: core imports neither Blender nor OpenCV,
tracking imports no Blender module. Checked in a fresh interpreter whose import
system refuses those modules, importing every module of the layer."""

import pathlib
import subprocess
import sys
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _modules(layer):
    base = ROOT / "cyclic_motion" / layer
    return sorted(
        "cyclic_motion." + ".".join(p.relative_to(ROOT / "cyclic_motion").with_suffix("").parts)
        for p in base.rglob("*.py")
    )


def _import_blocked(modules, blocked):
    code = textwrap.dedent(
        f"""
        import importlib, sys
        BLOCKED = {tuple(blocked)!r}
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split('.')[0] in BLOCKED:
                    raise ImportError('blocked by the layering test: ' + name)
        sys.meta_path.insert(0, Block())
        for m in {list(modules)!r}:
            importlib.import_module(m)
        leaked = [b for b in BLOCKED if b in sys.modules]
        assert not leaked, leaked
        print(len({list(modules)!r}))
        """
    )
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)


@pytest.mark.parametrize(
    "layer, blocked",
    [("core", ("bpy", "mathutils", "bpy_extras", "cv2")), ("tracking", ("bpy", "mathutils", "bpy_extras"))],
)
def test_layer_imports_without_blocked_modules(layer, blocked):
    modules = _modules(layer)
    assert modules, f"no modules found in {layer}"
    result = _import_blocked(modules, blocked)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout.strip()) == len(modules)


def test_command_line_and_package_import_without_blender():
    modules = ["cyclic_motion", "cyclic_motion.cli"] + [
        "cyclic_motion.commands." + p.stem for p in (ROOT / "cyclic_motion" / "commands").glob("*.py")
    ]
    result = _import_blocked(modules, ("bpy", "mathutils", "bpy_extras"))
    assert result.returncode == 0, result.stderr


def test_the_block_itself_works():
    # A check that cannot fail proves nothing: importing a blocked module must fail.
    result = _import_blocked(["cyclic_motion.blender"], ("bpy",))
    assert result.returncode != 0 and "blocked by the layering test" in result.stderr
