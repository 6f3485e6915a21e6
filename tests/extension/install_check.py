"""Install the built extension zip as Blender does and use it (run by test_installed_extension.py).

    python install_check.py ZIP USER_RESOURCES_DIR MOCAP_DIR

Runs in a Python whose bpy has no scipy or OpenCV of its own, with
BLENDER_USER_RESOURCES pointing at a fresh directory, so the bundled wheels are
the only scipy/cv2 that can be imported. Prints one JSON line of findings.
"""

import glob
import importlib
import json
import os
import sys

zip_path, user_dir, mocap_dir = sys.argv[1:4]
assert os.environ.get("BLENDER_USER_RESOURCES") == user_dir
import bpy  # noqa: E402

out = {"blender": bpy.app.version_string}
for mod in ("scipy", "cv2", "threadpoolctl", "numba"):
    try:
        importlib.import_module(mod)
        out[f"{mod}_before_install"] = True
    except ImportError:
        out[f"{mod}_before_install"] = False
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
pkg = importlib.import_module("bl_ext.user_default.cyclic_motion")
out["package"] = pkg.__name__
core_model = importlib.import_module("bl_ext.user_default.cyclic_motion.cyclic_motion.core.model")
mocap_io = importlib.import_module("bl_ext.user_default.cyclic_motion.cyclic_motion.core.mocap_io")
# The tracker (numpy, scipy, cv2, threadpoolctl) imports from the installed package.
importlib.import_module("bl_ext.user_default.cyclic_motion.cyclic_motion.tracking.engine")
import scipy  # noqa: E402
import cv2  # noqa: E402
import threadpoolctl  # noqa: E402
import numba  # noqa: E402

out["scipy_file"] = scipy.__file__
out["cv2_file"] = cv2.__file__
out["threadpoolctl_file"] = threadpoolctl.__file__
out["numba_file"] = numba.__file__
out["numpy"] = __import__("numpy").__version__
files = sorted(glob.glob(os.path.join(mocap_dir, "07_0*.bvh")))
seqs = [mocap_io.read_sequence(f) for f in files]
model = core_model.CyclicMotionModel().fit(seqs)
walk = model.synthesize(coeffs=[1.0], n_cycles=2)
out["periods"] = [float(p) for p in model.periods_]
out["converged"] = bool(model.converged_)
out["synth_frames"] = int(walk.n_frames)
out["synth_finite"] = bool(__import__("numpy").isfinite(walk.angles).all())
# The tracker's compiled kernels run in this Python (numba from the zip): a few
# frames of the shipped footage with the model just learned.
# Through the package's public API, as a pipeline script in Blender would call it.
api = importlib.import_module("bl_ext.user_default.cyclic_motion.cyclic_motion")
footage = os.path.join(os.path.dirname(mocap_dir), "footage")
result = api.track(footage, model, particles=300, seed=0, frames=4)
out["track_frames"] = int(result.n_frames)
out["track_finite"] = bool(__import__("numpy").isfinite(result.joints).all())
out["numba_cache_dir"] = os.environ.get("NUMBA_CACHE_DIR", "")
out["numba_cache_files"] = len(glob.glob(os.path.join(out["numba_cache_dir"], "**", "*.nbi"), recursive=True))
out["extension_dir"] = os.path.dirname(pkg.__file__)
# The operators are registered by the installed add-on.
bpy.ops.cyclic_motion.import_mocap(filepath=files[0])
out["imported_action"] = bpy.context.view_layer.objects.active.animation_data.action.name
print("RESULT " + json.dumps(out))
sys.stdout.flush()
os._exit(0)
