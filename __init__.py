# Blender extension entry point: Blender imports this file (beside blender_manifest.toml).
# All code lives in the cyclic_motion package; see README.md.
from .cyclic_motion import register, unregister  # noqa: F401
