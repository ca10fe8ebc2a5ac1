"""Imports point one way (docs/architecture.md): a layer may import only layers before it."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "motionsynth"
LAYERS = [
    "core",
    "formats",
    "data",
    "models",
    "training",
    "generation",
    "evaluation",
    "viz",
    "export",
    "workflows",
    "api",
    "cli",
]
PURE = {"models": {"core"}}  # models are pure modules: nothing of files, data sets or devices


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "motionsynth" and parts[1] in LAYERS else None


def imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_no_upward_imports():
    problems = []
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE.parent).with_suffix("")
        here = layer_of(".".join(relative.parts))
        if here is None:
            continue
        for module in imports(path):
            there = layer_of(module)
            if there is None or there == here:
                continue
            allowed = PURE.get(here)
            if LAYERS.index(there) > LAYERS.index(here) or (allowed is not None and there not in allowed):
                problems.append(f"{relative}: {here} imports {module}")
    assert not problems, "\n".join(problems)
