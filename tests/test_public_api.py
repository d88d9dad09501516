"""Every name the README or a notebook uses is public: importable from a package ``__init__``.

The README's Python blocks and every notebook's code cells are parsed; each
``import``/``from ... import`` of the project's packages, and each attribute read off an
imported project module (``cg.read_survey``, ``processing.workflow.process``), must resolve
without going through a private (``_``-prefixed) module or name.
"""

import ast
import importlib
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("processing", "cartgps_widgets")
NOTEBOOKS = sorted(ROOT.glob("notebooks/*.ipynb")) + sorted(
    ROOT.glob("processing/**/notebooks/*.ipynb")
)


def _readme_blocks():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


def _notebook_source(path):
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    lines = []
    for cell in cells:
        if cell["cell_type"] != "code":
            continue
        source = "".join(cell["source"])
        # IPython magics and shell escapes are not Python
        lines.extend(
            line for line in source.splitlines() if not line.lstrip().startswith(("%", "!"))
        )
    return "\n".join(lines)


SOURCES = [("README.md", block) for block in _readme_blocks()] + [
    (str(path.relative_to(ROOT)), _notebook_source(path)) for path in NOTEBOOKS
]


def _uses(source):
    """Yield ``(dotted module, attribute or None)`` for every use of the project's API."""
    tree = ast.parse(source)
    aliases = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in PACKAGES:
                    yield alias.name, None
                    aliases[alias.asname or alias.name.split(".")[0]] = (
                        alias.name if alias.asname else alias.name.split(".")[0]
                    )
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.split(".")[0] in PACKAGES:
                for alias in node.names:
                    yield node.module, alias.name
    for node in ast.walk(tree):
        # a chain such as cg.workflow.process: resolve it one attribute at a time
        if isinstance(node, ast.Attribute):
            chain = []
            inner = node
            while isinstance(inner, ast.Attribute):
                chain.append(inner.attr)
                inner = inner.value
            if isinstance(inner, ast.Name) and inner.id in aliases:
                yield aliases[inner.id], ".".join(reversed(chain))


def test_the_sources_are_found_and_use_the_api():
    # guards against a check that passes because it read nothing
    assert len(NOTEBOOKS) >= 5
    assert sum(1 for _, source in SOURCES for _ in _uses(source)) > 20


@pytest.mark.parametrize("where, source", SOURCES, ids=[where for where, _ in SOURCES])
def test_only_public_names_are_used(where, source):
    problems = []
    for module, attribute in _uses(source):
        parts = module.split(".") + (attribute.split(".") if attribute else [])
        if any(part.startswith("_") for part in parts):
            problems.append(f"{module} {attribute}: private")
            continue
        target = importlib.import_module(module)
        for part in attribute.split(".") if attribute else []:
            if not hasattr(target, part):
                problems.append(f"{module}: no public {attribute}")
                break
            target = getattr(target, part)
            if not callable(target) and not hasattr(target, "__dict__"):
                break  # a value (a constant); its attributes are not the API
    assert problems == [], f"{where}: {problems}"
