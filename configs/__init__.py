"""Model configs (``models/``) and dataset configs (``data/``), installed as ``uadlib.configs``.

This file only makes the folder an importable data package so that the YAML files ship in the wheel
and resolve through :mod:`importlib.resources` (see :mod:`uadlib.core.resources`).
"""
