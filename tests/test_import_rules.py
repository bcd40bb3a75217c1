"""The import rules of docs/architecture.md, checked on the source of every module under uadlib/.

Every ``import`` counts, lazy ones inside functions too: a rule that holds only at module level would let
a deployment module pull in torch the first time a code path runs.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "uadlib"

FLOOR = {"core"}
# the deployment side: numpy, OpenCV and onnxruntime only
APPLICATIONS = {"runtime", "stereo", "avoid", "track", "mapping", "landing", "road", "vehicle"}
# the simulated worlds (renderers, scene catalogues) and the closed loops that fly the applications through them
WORLDS, SIMULATIONS = {"worlds"}, {"sim"}
DEPLOYMENT = APPLICATIONS | WORLDS | SIMULATIONS
TORCH_FREE = FLOOR | DEPLOYMENT


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out.append((".".join(parts), path))
    return out


def _imports(module: str, path: Path) -> set[str]:
    """Absolute names of every module that ``module`` imports (relative imports resolved)."""
    is_pkg = path.name == "__init__.py"
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names.add(target)
            names.update(f"{target}.{alias.name}" for alias in node.names)
    return names


def _package_of(name: str) -> str | None:
    """``uadlib.stereo.disparity`` -> ``stereo``; ``uadlib`` itself and non-uadlib names -> None."""
    parts = name.split(".")
    return parts[1] if parts[0] == "uadlib" and len(parts) > 1 else None


MODULES = _modules()
GRAPH = {mod: _imports(mod, path) for mod, path in MODULES}


def _violations(sources: set[str], allowed) -> list[str]:
    bad = []
    for mod, names in GRAPH.items():
        if _package_of(mod) not in sources:
            continue
        own = _package_of(mod)
        for name in sorted(names):
            target = _package_of(name)
            if target is not None and target != own and not allowed(own, target):
                bad.append(f"{mod} imports {name}")
    return bad


TRAINING = {"registry", "nn", "models", "ops", "losses", "data", "engine", "metrics", "profile", "ablate", "export"}
# The one seam: every import from the training side into the deployment side, by module prefix, with its reason.
SEAM = (
    ("uadlib.data.synth", "uadlib.worlds", "the synthetic data generators draw the simulated worlds"),
    ("uadlib.engine.action", "uadlib.track", "the action network trains on the tracker's actions, patches, evaluation"),
    ("uadlib.engine.action.run", "uadlib.worlds.pursuit", "its training sequences come from the pursuit world"),
    ("uadlib.models.action_net", "uadlib.track.actions", "the action set fixes the network's output size"),
    ("uadlib.export.action", "uadlib.track", "the action-net writer uses its reader's format tag and action names"),
    ("uadlib.models.predictor", "uadlib.runtime", "the torch detector shares the runtime's pre- and post-processing"),
    ("uadlib.engine.onnx_backend", "uadlib.runtime", "evaluating an exported file runs it in the runtime"),
    ("uadlib.export", "uadlib.runtime", "an exported file is verified and measured in the runtime that reads it"),
)


def _crossings() -> list[tuple[str, str]]:
    """(module, imported name) for every training-side import of a deployment-side module."""
    return [
        (mod, name)
        for mod, names in sorted(GRAPH.items())
        if _package_of(mod) in TRAINING
        for name in sorted(names)
        if _package_of(name) in DEPLOYMENT
    ]


def _on_seam(mod: str, name: str) -> tuple[str, str, str] | None:
    for entry in SEAM:
        src, dst, _ = entry
        if (mod == src or mod.startswith(src + ".")) and (name == dst or name.startswith(dst + ".")):
            return entry
    return None


def test_the_training_side_reaches_the_deployment_side_only_through_the_seam():
    assert [f"{m} imports {n}" for m, n in _crossings() if _on_seam(m, n) is None] == []


def test_every_seam_entry_is_still_used():
    used = {_on_seam(m, n) for m, n in _crossings()}
    assert [entry[:2] for entry in SEAM if entry not in used] == []


def test_the_rules_see_every_package():
    packages = {_package_of(m) for m, _ in MODULES} - {None}
    assert {"core", "stereo", "mapping", "engine", "models"} <= packages


def test_the_floor_imports_no_other_uadlib_package():
    assert _violations(FLOOR, lambda own, target: False) == []


def test_the_deployment_side_imports_only_the_floor_and_itself():
    assert _violations(DEPLOYMENT, lambda own, target: target in FLOOR | DEPLOYMENT) == []


def test_no_application_imports_the_simulation_package():
    assert _violations(APPLICATIONS | FLOOR, lambda own, target: target != "sim") == []


def test_the_worlds_import_no_application_and_no_simulation():
    assert _violations(WORLDS, lambda own, target: target in FLOOR) == []


def test_the_synthetic_data_renders_the_worlds_but_never_imports_the_simulations():
    """The training side's one way into the simulated worlds: ``data`` (the synthetic generators) may read
    ``worlds``; the closed loops in ``sim`` import the applications and stay out of a data loader."""
    assert _violations({"data"}, lambda own, target: target not in SIMULATIONS | APPLICATIONS) == []


def test_importing_the_engine_loads_no_application_and_no_simulation():
    """``import uadlib.engine`` in a fresh interpreter: training needs none of the vehicle's applications
    (the source rules above cannot see this: a chain of allowed imports may still end in one)."""
    code = (
        "import sys, uadlib.engine\n"
        "banned = ('road', 'landing', 'mapping', 'avoid', 'sim')\n"
        "print(sorted(m for m in sys.modules if m.startswith('uadlib.') and m.split('.')[1] in banned))\n"
        "print(sum(m.startswith('uadlib') for m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    banned, count = proc.stdout.split("\n")[:2]
    assert banned == "[]"
    # the engine is the trainer, not the library: it loads under half of uadlib's modules (134 of 301 at
    # the time of writing; 198 of 252 when data generation still pulled in every simulation)
    assert int(count) < len(MODULES) / 2


def test_only_entry_points_import_cli():
    everything = {_package_of(m) for m, _ in MODULES} - {None, "cli"}
    assert _violations(everything, lambda own, target: target != "cli") == []


@pytest.mark.parametrize("banned", ["torch", "torchvision"])
def test_torch_free_packages_never_import_torch(banned):
    bad = [
        f"{mod} imports {name}"
        for mod, names in GRAPH.items()
        if _package_of(mod) in TORCH_FREE
        for name in names
        if name == banned or name.startswith(f"{banned}.")
    ]
    assert bad == []


def test_the_rule_checker_resolves_relative_imports(tmp_path):
    pkg = tmp_path / "uadlib" / "road"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .planner import x\nfrom ..sim import world\n")
    (pkg / "planner.py").write_text("from . import qp\nfrom ..core.boxes import xywh2xyxy\n")
    assert _imports("uadlib.road", pkg / "__init__.py") >= {"uadlib.road.planner", "uadlib.sim.world"}
    assert _imports("uadlib.road.planner", pkg / "planner.py") >= {"uadlib.road.qp", "uadlib.core.boxes"}
