"""Environments: the only package that knows Gymnasium (and, later, PettingZoo)."""

from ipp_gym.envs.search import PlanningContext, SearchEnv, WaypointMapping

__all__ = ["SearchEnv", "PlanningContext", "WaypointMapping"]
