"""Build the Blender extension zip(s) with Blender's own extension tool, wheels bundled.

    python tools/build_extension.py [--platforms linux-x64,windows-x64,macos-arm64] [--out dist]

Downloads (pip, into dist/wheels, reused by later builds) scipy,
opencv-contrib-python-headless, numba and llvmlite wheels (and the pure-Python threadpoolctl) for
every platform the manifest claims and for both Python ABIs of the supported
Blender versions (3.11: Blender 4.5/5.0, 3.13: Blender 5.1+). numpy is not
bundled: Blender ships it, and these wheels
work against Blender 4.5's numpy 1.26 and 5.2's numpy 2.x. The package is staged
with a manifest that lists the wheels and platforms, built with
``blender_ext.py build --split-platforms`` (one zip per platform keeps each small)
and every zip is checked with ``blender_ext.py validate``.
"""

import argparse
import glob
import os
import pathlib
import re
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: Pinned bundled packages: versions whose wheels work with each Blender's numpy.
PACKAGES = {"scipy": "1.15.3", "opencv-contrib-python-headless": "4.11.0.86", "numba": "0.68.1", "llvmlite": "0.50.0"}
#: Pure-Python bundled packages: one ``py3-none-any`` wheel serves every platform and Python.
PURE_PACKAGES = {"threadpoolctl": "3.8.0"}
#: Python ABIs of the supported Blender versions.
PYTHONS = ("311", "313")
#: Blender platform -> pip platform tags (newest first; pip takes the first that exists).
PLATFORMS = {
    "linux-x64": ["manylinux_2_28_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_14_0_arm64", "macosx_13_0_arm64", "macosx_12_0_arm64", "macosx_11_0_arm64"],
}
#: What goes into the package (relative to the repository).
CONTENT = ("__init__.py", "cyclic_motion", "README.md", "LICENSE")


def blender_ext():
    """Path of Blender's extension tool inside the installed bpy wheel."""
    import importlib.util

    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("build_extension: the bpy module is needed (it ships Blender's extension tool)")
    hits = glob.glob(os.path.join(spec.submodule_search_locations[0], "*", "scripts", "addons_core", "bl_pkg", "cli",
                                  "blender_ext.py"))
    if not hits:
        sys.exit("build_extension: blender_ext.py not found in the bpy module")
    return hits[0]


def download(platform, wheel_dir):
    """Download the wheels of one platform for every Python ABI; return their paths."""
    got = []
    for py in PYTHONS:
        for name, version in PACKAGES.items():
            abi = "abi3" if name.startswith("opencv") else f"cp{py}"
            if name.startswith("opencv") and py != PYTHONS[0]:
                continue  # one abi3 wheel serves every Python
            cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check", "--no-deps",
                   "--only-binary=:all:", "--python-version", py, "--implementation", "cp", "--abi", abi,
                   "--dest", str(wheel_dir), f"{name}=={version}"]
            for tag in PLATFORMS[platform]:
                cmd += ["--platform", tag]
            before = set(os.listdir(wheel_dir))
            subprocess.run(cmd, check=True)
            norm = name.replace("-", "_")
            pattern = re.compile(rf"^{norm}-{re.escape(version)}-.*({'|'.join(map(re.escape, PLATFORMS[platform]))}).*\.whl$")
            matches = [f for f in os.listdir(wheel_dir) if pattern.match(f)
                       and (abi == "abi3" or f"-cp{py}-" in f)]
            if not matches:
                sys.exit(f"build_extension: no {name} {version} wheel for {platform} / cp{py} "
                         f"(new files: {sorted(set(os.listdir(wheel_dir)) - before)})")
            got.append(wheel_dir / sorted(matches)[0])
    return got


def download_pure(wheel_dir):
    """Download the :data:`PURE_PACKAGES` wheels; return their paths."""
    got = []
    for name, version in PURE_PACKAGES.items():
        subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
                        "--no-deps", "--only-binary=:all:", "--dest", str(wheel_dir), f"{name}=={version}"],
                       check=True)
        wheel = wheel_dir / f"{name.replace('-', '_')}-{version}-py3-none-any.whl"
        if not wheel.exists():
            sys.exit(f"build_extension: no pure-Python wheel {wheel.name} for {name} {version}")
        got.append(wheel)
    return got


def stage(platforms, wheels, stage_dir):
    """Copy the add-on into ``stage_dir`` with a manifest listing the wheels."""
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    stage_dir.mkdir(parents=True)
    for item in CONTENT:
        src = ROOT / item
        if src.is_dir():
            shutil.copytree(src, stage_dir / item, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif src.exists():
            shutil.copy2(src, stage_dir / item)
    (stage_dir / "wheels").mkdir()
    for w in wheels:
        shutil.copy2(w, stage_dir / "wheels" / w.name)
    manifest = (ROOT / "blender_manifest.toml").read_text()
    extra = ("platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]\n"
             + "wheels = [\n" + "".join(f'  "./wheels/{w.name}",\n' for w in wheels) + "]\n")
    manifest = manifest.replace("\n[permissions]", "\n" + extra + "\n[permissions]", 1)
    (stage_dir / "blender_manifest.toml").write_text(manifest)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--platforms", default=",".join(PLATFORMS), help="comma-separated Blender platforms")
    ap.add_argument("--out", default=str(ROOT / "dist"))
    args = ap.parse_args(argv)
    platforms = [p for p in args.platforms.split(",") if p]
    unknown = [p for p in platforms if p not in PLATFORMS]
    if unknown:
        sys.exit(f"build_extension: unknown platform(s) {unknown}; known: {list(PLATFORMS)}")
    out = pathlib.Path(args.out).resolve()
    wheel_dir = out / "wheels"
    wheel_dir.mkdir(parents=True, exist_ok=True)
    wheels = download_pure(wheel_dir)
    for p in platforms:
        wheels += download(p, wheel_dir)
    stage_dir = out / "stage"
    stage(platforms, wheels, stage_dir)
    tool = blender_ext()
    for old in out.glob("cyclic_motion-*.zip"):
        old.unlink()
    subprocess.run([sys.executable, tool, "build", "--source-dir", str(stage_dir), "--output-dir", str(out),
                    "--split-platforms"], check=True)
    zips = sorted(out.glob("cyclic_motion-*.zip"))
    if not zips:
        sys.exit("build_extension: the build produced no zip")
    for z in zips:
        subprocess.run([sys.executable, tool, "validate", str(z)], check=True)
        print(f"{z.name}: {z.stat().st_size / 1e6:.1f} MB, validated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
