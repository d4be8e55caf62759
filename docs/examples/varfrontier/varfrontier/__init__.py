"""varfrontier: an example third-party planner for ipp-gym (docs/adding_a_planner.md)."""

from varfrontier.planner import VarFrontier

__all__ = ["VarFrontier"]
__version__ = "0.1.0"
