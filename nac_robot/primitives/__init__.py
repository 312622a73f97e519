"""Movement primitives: discrete DMPs, their fit to a demonstration, and a learnable duration."""

from nac_robot.primitives.basis import (
    DEFAULT_ALPHA_X,
    basis_centres_widths,
    derivatives,
    phase_closed_form,
)
from nac_robot.primitives.dmp import DMP, DMPRollout, DMPStepper, rollout_together
from nac_robot.primitives.fitting import FitSettings, PrimitiveFit, fit_dmp, fit_primitive
from nac_robot.primitives.timing import LOG_TIME_SCALE_BOUNDS, timed_primitive

__all__ = [
    "DEFAULT_ALPHA_X",
    "DMP",
    "LOG_TIME_SCALE_BOUNDS",
    "DMPRollout",
    "DMPStepper",
    "FitSettings",
    "PrimitiveFit",
    "basis_centres_widths",
    "derivatives",
    "fit_dmp",
    "fit_primitive",
    "phase_closed_form",
    "rollout_together",
    "timed_primitive",
]
