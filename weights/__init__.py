"""Pretrained checkpoints shipped with uadlib (installed as the data package ``uadlib.weights``).

Each ``NAME.pt`` is trained by the recipe ``recipes/NAME.yaml``; its training log and metrics lie
beside it (``NAME.results.csv``, ``NAME.metrics.json``). See ``weights/README.md``.
"""
