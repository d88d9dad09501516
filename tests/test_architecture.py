"""The layout rules of issue 14, checked on the source (DESIGN.md, "Layout").

Every rule is read from the abstract syntax tree, so imports inside functions count as much
as those at the top of a module: a function-level import is still a dependency.
"""

import ast
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_array
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("processing", "cartgps_widgets")
MAX_MODULE_LINES = 700
MAX_PROCESS_SURVEY_LINES = 80


def _module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules():
    """Map module name to (path, parsed tree) for every module of the two packages."""
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found[_module_name(path)] = (path, ast.parse(path.read_text(encoding="utf-8")))
    return found


MODULES = _modules()


def _is_package(name):
    return MODULES[name][0].name == "__init__.py"


def _resolve(importer, node):
    """The absolute module named by an ``ImportFrom`` node inside module ``importer``."""
    if node.level == 0:
        return node.module
    base = importer.split(".")
    if not _is_package(importer):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(importer, tree):
    """Yield ``(module, imported_name_or_None)`` for every import in a module, at any depth."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(importer, node)
            for alias in node.names:
                yield module, alias.name


def _dependencies():
    """Edges between the project's own modules (a submodule import counts as its module)."""
    edges = set()
    for importer, (_, tree) in MODULES.items():
        for module, name in _imports(importer, tree):
            target = f"{module}.{name}" if name and f"{module}.{name}" in MODULES else module
            if target in MODULES and target != importer:
                edges.add((importer, target))
    return edges


def test_the_checker_sees_the_packages_and_their_imports():
    # guards against a checker that passes because it found nothing
    assert len(MODULES) > 40
    edges = _dependencies()
    assert ("processing.io", "processing.io._readers") in edges
    assert any(a == "processing.anomalies._fitting" and "dipoles" in b for a, b in edges)


def test_no_import_cycles_between_modules():
    names = sorted(MODULES)
    index = {name: i for i, name in enumerate(names)}
    edges = [(index[a], index[b]) for a, b in _dependencies()]
    rows, cols = np.array(edges).T
    graph = csr_array((np.ones(len(edges)), (rows, cols)), shape=(len(names), len(names)))
    _, labels = connected_components(graph, directed=True, connection="strong")
    cycles = [
        sorted(names[i] for i in np.flatnonzero(labels == label))
        for label in np.unique(labels)
        if np.count_nonzero(labels == label) > 1
    ]
    assert cycles == [], f"modules that import each other (directly or in a loop): {cycles}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_is_over_700_lines(name):
    path = MODULES[name][0]
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(ROOT)} has {lines} lines"


def test_no_private_name_is_imported_across_modules():
    # a package may import its own private submodules; nobody imports another module's _name
    offenders = []
    for importer, (path, tree) in MODULES.items():
        for module, name in _imports(importer, tree):
            if not module or module.split(".")[0] not in PACKAGES or name is None:
                continue
            if name.startswith("_") and f"{module}.{name}" not in MODULES:
                offenders.append(f"{path.relative_to(ROOT)}: {name} from {module}")
    assert offenders == []


def _package_of(name):
    return name if _is_package(name) else name.rpartition(".")[0]


def test_private_modules_are_imported_only_inside_their_own_package():
    # everything public of a subpackage is reached through its __init__ (harmonica's style)
    offenders = []
    for importer, target in _dependencies():
        private = [part for part in target.split(".") if part.startswith("_")]
        if not private:
            continue
        owner = target[: target.index("." + private[0])]
        if not (_package_of(importer) + ".").startswith(owner + "."):
            offenders.append(f"{importer} imports {target}")
    assert offenders == []


def test_process_survey_is_orchestration_only():
    path, tree = MODULES["processing.workflow._pipeline"]
    (function,) = [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.name == "process_survey"
    ]
    lines = function.end_lineno - function.lineno + 1
    assert lines <= MAX_PROCESS_SURVEY_LINES, f"process_survey is {lines} lines"


def test_no_test_imports_another_test_module():
    # shared set-up lives in tests/_helpers.py; a test module importing another runs its tests twice
    offenders = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                first = name.split(".")[0]
                if first in ("tests", "conftest") or first.startswith("test_"):
                    offenders.append(f"{path.relative_to(ROOT)} imports {name}")
    assert offenders == []


def test_tests_mirror_the_subpackages():
    subpackages = {path.parent.name for path in (ROOT / "processing").glob("*/__init__.py")} - {
        "_validation"
    }
    folders = {path.name for path in (ROOT / "tests").iterdir() if path.is_dir()}
    assert subpackages <= folders, f"no tests/ folder for {sorted(subpackages - folders)}"
