"""The shipped trained policies as package data (``ipp_gym.models``), read through
:mod:`ipp_gym.resources`; how each was made: ``README.md`` beside them. No code lives here."""
