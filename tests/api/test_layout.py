"""The tree shows the architecture: the library's packages hold most of the lines, no
folder of scripts outgrows the library's largest package, and no two of the library's
modules import each other at their top level (a cycle that works only by import order)."""

import ast
import os
import subprocess
import tomllib

from tests.conftest import ROOT

# folder -> package: the top-level folders the one import package is made of, as
# pyproject.toml maps them into wormfield
with open(os.path.join(ROOT, "pyproject.toml"), "rb") as _fh:
    PACKAGES = {folder: package for package, folder in
                tomllib.load(_fh)["tool"]["setuptools"]["package-dir"].items()}
SCRIPTS = ("studies", "benchmarks", "tools", "examples")


def _python_lines() -> dict:
    """Lines of tracked .py files by top-level folder."""
    files = subprocess.run(["git", "ls-files", "*.py"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    lines = {}
    for path in files:
        with open(os.path.join(ROOT, path), errors="replace") as fh:
            top = path.split("/")[0] if "/" in path else "."
            lines[top] = lines.get(top, 0) + sum(1 for _ in fh)
    return lines


def test_the_library_holds_most_of_the_lines_and_no_script_folder_outgrows_its_largest_package():
    lines = _python_lines()
    library = sum(lines.get(p, 0) for p in PACKAGES)
    assert library > sum(lines.values()) / 2, lines
    largest = max(lines.get(p, 0) for p in PACKAGES)
    assert all(lines.get(s, 0) < largest for s in SCRIPTS), lines


def _top_level_imports() -> dict:
    """module -> the library's modules it imports at its top level (imports inside
    functions run later and cannot make a cycle at import time)."""
    modules = {}
    for folder, name in PACKAGES.items():
        for f in os.listdir(os.path.join(ROOT, folder)):
            if f.endswith(".py"):
                modules[name if f == "__init__.py" else f"{name}.{f[:-3]}"] = os.path.join(ROOT, folder, f)
    graph = {}
    for module, path in modules.items():
        package = module if path.endswith("__init__.py") else module.rsplit(".", 1)[0]
        deps = set()
        with open(path) as fh:
            tree = ast.parse(fh.read())
        for node in tree.body:
            if isinstance(node, ast.ImportFrom):
                base = package
                for _ in range(max(node.level - 1, 0)):
                    base = base.rsplit(".", 1)[0]
                target = (base + ("." + node.module if node.module else "")) if node.level else node.module
                for alias in node.names:
                    deps.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in modules else target)
            elif isinstance(node, ast.Import):
                deps.update(alias.name for alias in node.names)
        graph[module] = {d for d in deps if d in modules and d != module}
    return graph


def test_no_import_cycles_among_the_librarys_modules():
    graph = _top_level_imports()
    assert len(graph) > 40 and graph["wormfield.simulation"], "the graph reads the modules' imports"
    state, path, cycles = {}, [], []

    def visit(module):
        state[module] = "open"
        path.append(module)
        for dep in sorted(graph[module]):
            if state.get(dep) == "open":
                cycles.append(path[path.index(dep):] + [dep])
            elif dep not in state:
                visit(dep)
        path.pop()
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module)
    assert not cycles, [" -> ".join(c) for c in cycles]
