"""Environments for jaxphase (no import of jaxphase here).

MuJoCo picks its OpenGL backend once, when first imported: with no display, MUJOCO_GL unset and an EGL
library on the system, we ask for EGL (headless), so that the Fetch renderer works offscreen. Set
MUJOCO_GL yourself to choose another.

`import envs` registers the gymnasium ids (`envs.registration`); importing a JAX env module
(`envs.pyflags.env`, `envs.fetch.env`) installs `envs.brax_compat`, so Brax's trainers run on our envs.
The reference env (`envs.pyflags.reference`) still imports without JAX.
"""

import os as _os

if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    import ctypes.util as _ctypes_util

    if _ctypes_util.find_library("EGL"):
        _os.environ["MUJOCO_GL"] = "egl"

from envs import registration as _registration  # noqa: E402  (gymnasium ids; imports no JAX)

_registration.register_envs()
