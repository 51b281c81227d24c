"""The house rules: one import name, no import cycles, server and viewer apart from the client."""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parent.parent
PACKAGE_DIRS = {
    "footfall": TOP / "footfall",
    "footfall.client": TOP / "client",
    "footfall.evaluation": TOP / "evaluation",
    "footfall.proto": TOP / "proto",
    "footfall.server": TOP / "server",
    "footfall.solver": TOP / "solver",
    "footfall.viewer": TOP / "viewer",
}


def project_modules() -> dict[str, Path]:
    """Every module of the installed package by dotted name, from the package-dir mapping."""
    modules: dict[str, Path] = {}
    for package, folder in PACKAGE_DIRS.items():
        # compiled kernels count by their stubs (``_analytic.pyi``): modules without imports
        for path in sorted(folder.rglob("*.py*")):
            if "__pycache__" in path.parts or path.suffix not in (".py", ".pyi"):
                continue
            parts = path.relative_to(folder).with_suffix("").parts
            name = ".".join((package, *parts))
            modules.setdefault(name.removesuffix(".__init__"), path)
    return modules


def imported_modules(path: Path, name: str, modules: dict[str, Path]) -> set[str]:
    """The project modules that ``path`` imports anywhere (lazily and for type checks too)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            # ``from package import module`` depends on the module; any other name, on base
            targets = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module name to the project modules it imports."""
    modules = project_modules()
    return {name: imported_modules(path, name, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in graph.get(node, ()):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_cycle_finder_sees_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_import_graph_resolves_from_imports_to_modules():
    graph = import_graph()
    assert "footfall.state" in graph["footfall.server.codec"]
    assert "footfall.client.sources" in graph["footfall.client.cli"]


def test_no_import_cycle_between_files():
    assert cycles(import_graph()) == []


@pytest.mark.parametrize("side", ["footfall.server", "footfall.viewer", "footfall.solver"])
def test_side_imports_nothing_of_the_client(side):
    offending = {
        name: sorted(target for target in targets if target.startswith("footfall.client"))
        for name, targets in import_graph().items()
        if name.startswith(side)
    }
    assert {name: targets for name, targets in offending.items() if targets} == {}


def test_live_client_imports_nothing_of_the_offline_evaluation():
    offending = {
        name: sorted(t for t in targets if t.startswith("footfall.evaluation"))
        for name, targets in import_graph().items()
        if name.startswith("footfall.client")
    }
    assert {name: targets for name, targets in offending.items() if targets} == {}


def test_no_top_level_package_but_footfall_is_importable():
    code = (
        "import importlib.util, sys\n"
        f"sys.path = [p for p in sys.path if p not in ('', {str(TOP)!r})]\n"
        "import footfall.client, footfall.server, footfall.evaluation\n"
        "names = ('client', 'evaluation', 'proto', 'server', 'solver', 'viewer')\n"
        "print(','.join(n for n in names if importlib.util.find_spec(n) is not None))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd="/"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == ""


def test_python_dash_m_footfall_is_the_command():
    result = subprocess.run(
        [sys.executable, "-m", "footfall", "--help"],
        capture_output=True, text=True, timeout=60, cwd="/",
    )
    assert result.returncode == 0, result.stderr
    assert "reconstruct" in result.stdout and "usage: footfall" in result.stdout


@pytest.mark.slow
def test_wheel_installs_one_top_level_name(tmp_path):
    """``pip install .`` puts ``footfall`` and its dist-info in site-packages, nothing else."""
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "--wheel-dir", str(tmp_path), str(TOP)],
        capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    (wheel,) = tmp_path.glob("footfall-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names}
    assert {top for top in tops if not top.endswith(".dist-info")} == {"footfall"}
    for expected in (
        "footfall/client/avatar.py",
        "footfall/evaluation/eval_cli.py",
        "footfall/proto/footfall/v1/footfall_pb2.py",
        "footfall/server/scene.py",
        "footfall/solver/planner.py",
        "footfall/viewer/renderer.py",
        "footfall/state.py",
        "footfall/__main__.py",
    ):
        assert expected in names
    kernels = [name for name in names if name.endswith(".so")]
    assert len(kernels) == 6 and all(name.startswith("footfall/") for name in kernels), kernels
