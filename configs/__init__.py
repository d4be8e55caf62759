"""The shipped configs as package data (``ipp_gym.configs``): ``scenarios/``, ``agents/`` and
``experiments/`` YAML files, read through :mod:`ipp_gym.resources`. No code lives here."""
