"""Learners: the ask/tell interface, episodic NAC (Table 2), baselines, online NAC, the registry."""

from nac_robot.learners.actor_critic import ActorCriticSettings, NaturalActorCritic
from nac_robot.learners.cma_es import CMAES, CMAESSettings
from nac_robot.learners.enac import ENACSettings, EpisodicNAC
from nac_robot.learners.interface import (
    CriticInfo,
    Learner,
    MeanLearner,
    Proposal,
    UpdateInfo,
    checked_returns,
    update_rng,
)
from nac_robot.learners.power import PoWER, PoWERSettings
from nac_robot.learners.registry import (
    SETTINGS,
    LearnerSettings,
    build_learner,
    learner_name,
    make_settings,
    settings_from_json,
    settings_to_json,
)
from nac_robot.learners.vanilla import VanillaPolicyGradient, VanillaSettings
from nac_robot.policies.exploration import SEED_HIGH

__all__ = [
    "CMAES",
    "SEED_HIGH",
    "SETTINGS",
    "ActorCriticSettings",
    "CMAESSettings",
    "CriticInfo",
    "ENACSettings",
    "EpisodicNAC",
    "Learner",
    "LearnerSettings",
    "MeanLearner",
    "NaturalActorCritic",
    "PoWER",
    "PoWERSettings",
    "Proposal",
    "UpdateInfo",
    "VanillaPolicyGradient",
    "VanillaSettings",
    "build_learner",
    "checked_returns",
    "learner_name",
    "make_settings",
    "settings_from_json",
    "settings_to_json",
    "update_rng",
]
