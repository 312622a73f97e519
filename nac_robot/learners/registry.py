"""The one place learners are built: a learner's name, its settings, and the primitive it learns.

learn-swing, the comparison and the experiments all build their learners here, from one frozen
settings dataclass per learner (each field documented where it is declared, checked once):

============  ===================================================================================
``enac``      :class:`~nac_robot.learners.enac.EpisodicNAC` (Table 2; the batch critic is its
              ``reuse="none"``, ``max_critic_batches=1`` setting), :class:`ENACSettings`
``vanilla``   :class:`~nac_robot.learners.vanilla.VanillaPolicyGradient` (REINFORCE, GPOMDP),
              :class:`VanillaSettings`
``power``     :class:`~nac_robot.learners.power.PoWER`, :class:`PoWERSettings`
``cma_es``    :class:`~nac_robot.learners.cma_es.CMAES`, :class:`CMAESSettings`
============  ===================================================================================

Every learner explores a :class:`~nac_robot.primitives.dmp.DMP`'s flat parameter vector (and its
log time scale when the duration is learned); the learner itself never knows it is a DMP.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any

import numpy as np

from nac_robot.errors import ConfigError
from nac_robot.learners.cma_es import CMAES, CMAESSettings
from nac_robot.learners.enac import ENACSettings, EpisodicNAC
from nac_robot.learners.interface import Learner
from nac_robot.learners.power import PoWER, PoWERSettings
from nac_robot.learners.vanilla import (
    StepRewards,
    VanillaPolicyGradient,
    VanillaSettings,
    effort_step_rewards,
)
from nac_robot.policies.exploration import GaussianExploration
from nac_robot.primitives.dmp import DMP

LearnerSettings = ENACSettings | VanillaSettings | PoWERSettings | CMAESSettings
"""The settings of any learner of :data:`SETTINGS`."""

SETTINGS: dict[str, type[LearnerSettings]] = {
    "enac": ENACSettings,
    "vanilla": VanillaSettings,
    "power": PoWERSettings,
    "cma_es": CMAESSettings,
}
"""Each learner's settings dataclass, by the learner's name."""


def learner_name(settings: LearnerSettings) -> str:
    """The registry's name of the learner that ``settings`` configure."""
    for name, cls in SETTINGS.items():
        if type(settings) is cls:
            return name
    raise ConfigError(f"no learner takes settings of type {type(settings).__name__}")


def settings_to_json(settings: LearnerSettings) -> dict[str, Any]:
    """A learner's settings as JSON: the registry's name and every field."""
    return {"name": learner_name(settings), **dataclasses.asdict(settings)}


def settings_from_json(values: Mapping[str, Any]) -> LearnerSettings:
    """Inverse of :func:`settings_to_json` (a bad name or value is a ConfigError)."""
    fields = dict(values)
    if "name" not in fields:
        raise ConfigError("learner settings must name their learner ('name')")
    return make_settings(str(fields.pop("name")), fields)


def make_settings(
    name: str, values: Mapping[str, Any] | None = None, *, label: str | None = None
) -> LearnerSettings:
    """The settings of learner ``name`` with ``values`` (JSON numbers or strings from a command
    line) in place of their defaults; unknown names and bad values are a ConfigError, whose
    message names the settings ``label`` (default: ``name``)."""
    label = label or name
    if name not in SETTINGS:
        raise ConfigError(f"unknown learner {name!r}; known: {', '.join(SETTINGS)}")
    cls = SETTINGS[name]
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in (values or {}).items():
        if key not in known:
            raise ConfigError(
                f"learner {label!r} has no setting {key!r}; it has: {', '.join(sorted(known))}"
            )
        kwargs[key] = _coerce(f"{label}.{key}", hints[key], value)
    try:
        settings = cls(**kwargs)
        _probe(settings)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{label}: {exc}") from exc
    return settings


def _probe(settings: LearnerSettings) -> None:
    """Build the learner of ``settings`` on two parameters, so that a bad value is reported
    when the settings are made, by the learner's own checks (they are written once, there)."""
    if isinstance(settings, CMAESSettings):
        _learner(settings, np.zeros(2), None)
    elif not isinstance(settings, ENACSettings):  # ENACSettings checks itself
        per_step = settings.exploration == "per_step"  # a 2-step, 1-joint stand-in primitive
        exploration = GaussianExploration(
            kind=settings.exploration,
            jacobian=np.ones((2, 1, 2)) if per_step else None,
            n_w=2,
            sigma0=settings.sigma0,
            learn_sigma=settings.learn_sigma,
        )
        _learner(settings, np.zeros(2), exploration)


def _learner(
    settings: LearnerSettings,
    theta0: np.ndarray,
    exploration: GaussianExploration | None,
    *,
    seed: int = 0,
    step_rewards: StepRewards | None = None,
) -> Learner:
    """The learner of ``settings`` from ``theta0`` (``exploration``: None for CMA-ES)."""
    if isinstance(settings, CMAESSettings):
        return CMAES(theta0, settings.sigma0, batch_size=settings.batch_size, seed=seed)
    assert exploration is not None
    if isinstance(settings, ENACSettings):
        return EpisodicNAC(theta0, exploration, settings, seed=seed)
    if isinstance(settings, VanillaSettings):
        return VanillaPolicyGradient(
            theta0,
            exploration,
            estimator=settings.estimator,
            batch_size=settings.batch_size,
            step_size=settings.step_size,
            step_rule=settings.step_rule,
            seed=seed,
            step_rewards=step_rewards,
        )
    return PoWER(
        theta0,
        batch_size=settings.batch_size,
        n_best=settings.n_best,
        beta=settings.beta,
        seed=seed,
        exploration=exploration,
    )


def _coerce(name: str, hint: Any, value: Any) -> Any:
    """``value`` as the field type ``hint`` (bool, int, float, or one of a Literal's strings)."""
    if typing.get_origin(hint) is typing.Literal:
        if value not in typing.get_args(hint):
            choices = ", ".join(map(str, typing.get_args(hint)))
            raise ConfigError(f"{name} must be one of {choices}; got {value!r}")
        return value
    try:
        if hint is bool:
            if str(value).lower() not in ("true", "false", "1", "0"):
                raise ValueError(value)
            return str(value).lower() in ("true", "1")
        if hint is int and float(value) != int(float(value)):
            raise ValueError(value)
        return hint(float(value)) if hint is int else hint(value)
    except (TypeError, ValueError) as exc:
        kind = {int: "an integer", float: "a number", bool: "true or false"}.get(hint, str(hint))
        raise ConfigError(f"{name} must be {kind}, got {value!r}") from exc


def build_learner(
    settings: LearnerSettings,
    dmp: DMP,
    *,
    seed: int,
    duration_sigma0: float | None = None,
    effort_per_unit: float = 0.0,
) -> Learner:
    """The learner that ``settings`` configure, starting from the primitive ``dmp``'s parameters;
    with ``duration_sigma0`` it learns the duration too (the log time scale, from 0, with this
    initial standard deviation). ``effort_per_unit`` is the swing's effort weight, which GPOMDP
    credits per step (:func:`~nac_robot.learners.vanilla.effort_step_rewards`)."""
    theta0 = dmp.get_params()
    if duration_sigma0 is not None:
        theta0 = np.append(theta0, 0.0)  # log time scale: start at the primitive's duration
    exploration = None
    if isinstance(settings, CMAESSettings):
        if duration_sigma0 is not None:
            raise ConfigError("cma_es learns the primitive's parameters only (no duration)")
    else:
        exploration = settings.build(dmp, duration_sigma0)
    gpomdp = isinstance(settings, VanillaSettings) and settings.estimator == "gpomdp"
    if gpomdp and duration_sigma0 is not None:
        raise ConfigError(
            "gpomdp credits the effort per step of the primitive at its own duration: learn it "
            "without the duration"
        )
    step_rewards = effort_step_rewards(dmp, effort_per_unit) if gpomdp else None
    return _learner(settings, theta0, exploration, seed=seed, step_rewards=step_rewards)
