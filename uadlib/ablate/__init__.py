"""Ablation and comparison tables from one recipe: every arm trained, evaluated and profiled alike.

``run(recipe) -> results folder`` (``table.md``, ``table.csv``, ``plot.png``, ``arms/NAME/``);
``uad-ablate`` (``uadlib.cli.ablate``) is the command line. Recipes: :mod:`uadlib.ablate.recipe`;
shipped ones in ``recipes/ablate`` resolve by name. See docs/ablate.md.
"""

from uadlib.ablate.recipe import Arm, Recipe, RecipeError, parse_recipe, read_recipe
from uadlib.ablate.runner import emit, run
from uadlib.ablate.table import collect, write_table

__all__ = [
    "Arm",
    "Recipe",
    "RecipeError",
    "collect",
    "emit",
    "parse_recipe",
    "read_recipe",
    "run",
    "write_table",
]
