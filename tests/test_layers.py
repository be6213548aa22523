"""The package's layering: every import points down, and no two modules import each other.

Ranks (lower first): the foundations (errors, units, registry, version) < physics < scene <
model, mesh < io, viz < pipeline < sweep < analysis < cli. A module may import modules of a
lower rank and of its own layer folder; layers of the same rank never import each other; no
module imports the package facade (``gpm_fields/__init__.py``). Imports inside functions count
too: deferring an import hides its cost, not its direction.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "gpm_fields"

RANKS = {
    "errors": 0,
    "units": 0,
    "registry": 0,
    "version": 0,
    "child": 0,
    "signals": 0,
    "physics": 1,
    "scene": 2,
    "model": 3,
    "mesh": 3,
    "io": 4,
    "viz": 4,
    "pipeline": 5,
    "sweep": 6,
    "analysis": 7,
    "cli": 8,
}


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = module_files()


def imported_modules(name: str, path: Path) -> set[str]:
    """The package modules that ``name`` imports (``from a import b`` counts as a.b when b is a module)."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.split(".")[0] == "gpm_fields")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.split(".")[0] == "gpm_fields":
                target = node.module
            else:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in MODULES else target)
    found.discard(name)
    return {m for m in found if m in MODULES}


GRAPH = {name: imported_modules(name, path) for name, path in MODULES.items()}


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_layer_has_a_rank():
    unranked = sorted({layer(m) for m in MODULES if m != "gpm_fields"} - set(RANKS))
    assert not unranked, f"give these layers a rank in tests/test_layers.py: {unranked}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "gpm_fields"))
def test_imports_point_down(module):
    mine = layer(module)
    for target in sorted(GRAPH[module]):
        assert target != "gpm_fields", f"{module} imports the package facade; import the module it needs"
        theirs = layer(target)
        if theirs == mine or (RANKS[mine] == 0 and RANKS[theirs] == 0):
            continue
        assert RANKS[theirs] < RANKS[mine], (
            f"{module} (layer {mine}, rank {RANKS[mine]}) imports {target} "
            f"(layer {theirs}, rank {RANKS[theirs]}): imports must point to lower layers"
        )


def test_no_import_cycles():
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for target in GRAPH[node]:
            if state.get(target) == 1:
                cycle = stack[stack.index(target) :] + [target]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if target not in state:
                visit(target)
        stack.pop()
        state[node] = 2

    for module in sorted(m for m in MODULES if m != "gpm_fields"):
        if module not in state:
            visit(module)


def test_the_checker_sees_relative_and_deferred_imports():
    # A known downward edge through a function-local relative import, and a package re-export.
    assert "gpm_fields.mesh" in GRAPH["gpm_fields.pipeline.effects.mesh"]
    assert "gpm_fields.scene.schema" in GRAPH["gpm_fields.scene"]
