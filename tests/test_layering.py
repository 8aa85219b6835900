"""The import graph of the package, read from the source (ast, nothing executed).

Layers: :mod:`footforce` (the exception tree, optional imports) imports none of the three
packages; :mod:`footforce.allocation` and :mod:`footforce.dynamics` import neither each
other nor anything above them; :mod:`footforce.control` uses both, the benchmarks use all three. Nothing imports the
command line (:mod:`footforce.benchmarks.cli`): argparse and exit codes stay there, and no
other module imports argparse. MuJoCo is imported only under :mod:`footforce.control`
(the simulation), never by the dynamics or the benchmarks. No module imports itself back
through others, at module level or inside a function. The alias modules of moved paths
(:data:`footforce._moved.MOVED`) forward to their new home by name, not by import.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIRS = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["package-dir"]
CLI = "footforce.benchmarks.cli"
#: layer -> the layers its modules may import
MAY_IMPORT = {
    "footforce": {"footforce"},
    "footforce.allocation": {"footforce", "footforce.allocation"},
    "footforce.dynamics": {"footforce", "footforce.dynamics"},
    "footforce.control": {"footforce", "footforce.allocation", "footforce.dynamics", "footforce.control"},
    "footforce.benchmarks": {"footforce", "footforce.allocation", "footforce.dynamics", "footforce.control",
                             "footforce.benchmarks"},
}


def package_modules() -> dict[str, Path]:
    """Every module of the distribution: dotted name -> source file."""
    modules = {}
    for package, folder in PACKAGE_DIRS.items():
        base = ROOT / folder
        for path in base.rglob("*.py"):
            parts = path.relative_to(base).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            name = ".".join((package, *parts))
            if package == "footforce" and parts and f"footforce.{parts[0]}" in PACKAGE_DIRS:
                continue  # a folder of another top-level package (none today)
            modules[name] = path
    return modules


MODULES = package_modules()


def third_party_imports(path: Path) -> set[str]:
    """The top-level names of every module ``path`` imports anywhere (lazy imports too),
    and of the modules it asks :func:`footforce._optional.require` for."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.add(node.module.split(".")[0])
        elif (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "require" and node.args
              and isinstance(node.args[0], ast.Constant)):
            found.add(str(node.args[0].value).split(".")[0])
    return found


def imports_of(name: str, path: Path) -> set[str]:
    """The package modules ``name`` imports anywhere in its source (lazy imports too):
    ``from P import x`` counts as P.x when that is a module, else as P."""
    found = set()
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against this module's package
                anchor = name.split(".") if is_package else name.split(".")[:-1]
                base = ".".join(anchor[: len(anchor) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in MODULES and t != name}
    return found


GRAPH = {name: imports_of(name, path) for name, path in MODULES.items()}


def layer(name: str) -> str:
    return max((p for p in MAY_IMPORT if name == p or name.startswith(p + ".")), key=len)


def test_the_graph_sees_the_packages():
    assert {"footforce.errors", "footforce.allocation.registry", "footforce.dynamics.gait", CLI} <= set(MODULES)
    assert "footforce.allocation.registry" in GRAPH["footforce.allocation"]
    assert "footforce.benchmarks.sweep" in GRAPH[CLI]  # imported inside a function: still an edge


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_upward_import(name):
    allowed = MAY_IMPORT[layer(name)]
    wrong = sorted(t for t in GRAPH[name] if layer(t) not in allowed)
    assert not wrong, f"{name} ({layer(name)}) imports {wrong}; it may import only {sorted(allowed)}"


def test_nothing_imports_the_command_line():
    assert [name for name, targets in GRAPH.items() if CLI in targets] == []


def test_no_import_cycle():
    """Depth-first search for a back edge; the cycle is printed as a path."""
    state: dict[str, str] = {}  # name -> "open" while on the stack, "done" after
    stack: list[str] = []

    def visit(name: str) -> list[str] | None:
        state[name] = "open"
        stack.append(name)
        for target in sorted(GRAPH[name]):
            if state.get(target) == "open":
                return stack[stack.index(target):] + [target]
            if target not in state and (cycle := visit(target)):
                return cycle
        stack.pop()
        state[name] = "done"
        return None

    for name in sorted(GRAPH):
        if name not in state and (cycle := visit(name)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_argparse_only_in_the_command_line():
    users = sorted(name for name, path in MODULES.items() if "argparse" in third_party_imports(path))
    assert users == [CLI], f"argparse is imported by {users}; only {CLI} may"


@pytest.mark.parametrize("package", ["footforce.dynamics", "footforce.benchmarks", "footforce.allocation"])
def test_mujoco_only_under_control(package):
    users = sorted(name for name, path in MODULES.items() if layer(name) == package
                   and "mujoco" in third_party_imports(path))
    assert not users, f"{users} import mujoco; the simulation lives in footforce.control"


def test_the_checks_see_mujoco_and_argparse():
    assert "mujoco" in third_party_imports(MODULES["footforce.control.mujoco_model"])
    assert "argparse" in third_party_imports(MODULES[CLI])


def test_moved_modules_are_aliases_of_an_existing_home():
    from footforce._moved import MOVED

    for old, new in MOVED.items():
        assert old in MODULES and new in MODULES, (old, new)
        assert GRAPH[old] == {"footforce._moved"}, f"{old} imports {GRAPH[old]}: an alias imports only footforce._moved"



#: the modules that build robots: the only ones that may ask which kind a robot is
ROBOT_BUILDERS = {"footforce.dynamics.robot", "footforce.dynamics.urdf", "footforce.dynamics.dh_model", "footforce.dynamics.config"}


def robot_kind_checks(path: Path) -> list[int]:
    """Lines of ``isinstance(x, Robot | UrdfRobot | ...)`` calls in ``path``."""
    kinds = {"Robot", "UrdfRobot"}
    lines = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance" and len(node.args) == 2:
            names = {n.id if isinstance(n, ast.Name) else getattr(n, "attr", None) for n in ast.walk(node.args[1])}
            if names & kinds:
                lines.append(node.lineno)
    return lines


def test_no_robot_kind_checks_outside_the_robot_builders():
    found = {name: lines for name, path in MODULES.items() if name not in ROBOT_BUILDERS
             and (lines := robot_kind_checks(path))}
    assert not found, f"isinstance on the robot's kind outside {sorted(ROBOT_BUILDERS)}: {found}"


def test_the_kind_check_finds_one(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("def f(robot):\n    return isinstance(robot, dynamics.UrdfRobot)\n")
    assert robot_kind_checks(source) == [2]
