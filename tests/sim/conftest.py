"""MuJoCo picks its OpenGL backend when first imported: offscreen EGL, before any test imports it."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
