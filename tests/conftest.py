"""Process settings for the tests, as the ``nac-robot`` entry point makes them for itself.

The library writes no environment variables; the tests import the T-ball world (and with it
dm_control's rendering module) directly, so they choose the headless OpenGL setting here, before
any test module is imported. A test that runs ``nac-robot`` in a subprocess passes its own.
"""

import os

os.environ.setdefault("MUJOCO_GL", "disable")
# the numerical core's matrices are small: one BLAS thread, as the entry point uses (this takes
# effect where numpy is not imported yet; subprocesses inherit it)
for _blas in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_blas, "1")
