"""irss-mj: an interactive robot soccer system (MiroSot 3 vs 3) in MuJoCo and dm_control."""

import os

# Headless by default: dm_control picks its GL backend at import, and without a display
# GLFW only prints a warning. EGL (Mesa's software EGL here) renders offscreen.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
