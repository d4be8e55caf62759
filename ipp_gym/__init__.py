"""ipp-gym: a benchmark for UAV target search by informative path planning.

The core (world, sensors, maps, metrics, scenarios) is plain numpy/scipy; only
``ipp_gym.envs`` knows Gymnasium or PettingZoo.
"""

__version__ = "0.1.0"
