"""Process settings for the tests, as the ``nac-robot`` entry point makes them for itself.

The library writes no environment variables; the tests import the T-ball world (and with it
dm_control's rendering module) directly, so they choose the headless OpenGL setting here, before
any test module is imported. A test that runs ``nac-robot`` in a subprocess passes its own.
"""

import os

os.environ.setdefault("MUJOCO_GL", "disable")
