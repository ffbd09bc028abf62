"""Environments for jaxphase (no import of jaxphase here).

MuJoCo picks its OpenGL backend once, when first imported: with no display and MUJOCO_GL unset we ask for
EGL (headless), so that the Fetch renderer works offscreen. Set MUJOCO_GL yourself to choose another.
"""

import os as _os

if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"
