"""Learners: the ask/tell interface, episodic NAC (batch, Table 2), baselines, online NAC."""

from nac_robot.learners.actor_critic import ActorCriticSettings, NaturalActorCritic
from nac_robot.learners.cma_es import CMAES
from nac_robot.learners.enac import EpisodicNAC
from nac_robot.learners.interface import (
    SEED_HIGH,
    Learner,
    MeanLearner,
    Proposal,
    UpdateInfo,
    checked_returns,
    perturbation_proposal,
    update_rng,
)
from nac_robot.learners.power import PoWER
from nac_robot.learners.table2 import Table2NAC, Table2Settings, Table2UpdateInfo
from nac_robot.learners.vanilla import VanillaPolicyGradient

__all__ = [
    "CMAES",
    "SEED_HIGH",
    "ActorCriticSettings",
    "EpisodicNAC",
    "Learner",
    "MeanLearner",
    "NaturalActorCritic",
    "PoWER",
    "Proposal",
    "Table2NAC",
    "Table2Settings",
    "Table2UpdateInfo",
    "UpdateInfo",
    "VanillaPolicyGradient",
    "checked_returns",
    "perturbation_proposal",
    "update_rng",
]
