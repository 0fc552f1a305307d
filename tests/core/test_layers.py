"""The core is layered (README, "Layout"): no module imports from a floor above its own."""

from __future__ import annotations

import ast
from pathlib import Path

import curriculum_rl

ROOT = Path(curriculum_rl.__file__).parent

# Module prefix -> floor; the longest matching prefix wins.
FLOORS = {
    "config.errors": 1,
    "config.schema": 1,
    "registry": 2,
    "envs": 2,
    "models": 2,
    "curriculum": 2,
    "config.overrides": 2,
    "run_objects": 3,
    "config": 4,
    "gym_ids": 4,
    "gymnasium_task": 4,
    "train": 5,
    "video": 5,
    "interop": 6,
    "status": 6,
    "analysis": 7,
    "analysis.cli": 8,
    "cli": 8,
    "help": 8,
}


def floor_of(module: str) -> int | None:
    """The floor of ``curriculum_rl.<module>`` (``None``: the package's public API)."""
    best = None
    for prefix, floor in FLOORS.items():
        if module == prefix or module.startswith(prefix + "."):
            if best is None or len(prefix) > len(best[0]):
                best = (prefix, floor)
    return None if best is None else best[1]


def imports_of(path: Path) -> list[str]:
    """Every ``curriculum_rl.*`` module a file imports, at module level or inside functions."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found += [n[len("curriculum_rl.") :] for n in names if n.startswith("curriculum_rl.")]
    return found


def test_every_core_module_has_a_floor():
    missing = []
    for path in ROOT.rglob("*.py"):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        if module not in ("__init__", "conf") and floor_of(module) is None:
            missing.append(module)
    assert not missing, f"give these modules a floor in FLOORS and the README: {missing}"


def test_no_module_imports_from_a_higher_floor():
    upward = []
    for path in ROOT.rglob("*.py"):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        own = floor_of(module)
        if own is None:
            continue
        for target in imports_of(path):
            theirs = floor_of(target)
            if theirs is not None and theirs > own:
                upward.append(f"{module} (floor {own}) imports {target} (floor {theirs})")
    assert not upward, "\n".join(upward)


def test_the_check_sees_an_upward_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from curriculum_rl.cli import main\n")
    assert imports_of(bad) == ["cli"] and floor_of("cli") > floor_of("registry")
