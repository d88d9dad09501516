"""The conventions page (docs/conventions.md) against the code, so that it cannot rot silently.

Every ``file.py:name`` the page cites must be defined in that file, every module it names
must exist, and every module docstring that states axes, angles or units at length must
point to the page instead. The code is read with :mod:`ast`, not imported, so a name that
is only forwarded by a module ``__getattr__`` does not count as defined.
"""

import ast
import re

import pytest
from _helpers import ROOT

PAGE = ROOT / "docs" / "conventions.md"
POINTER = "docs/conventions.md"
DIFFERS = "Where the code still differs"

#: A cited definition: ``processing/dipoles/_dipole.py:emi_response`` or ``pkg/mod.py:Cls.meth``.
CITATION = re.compile(r"`((?:processing|cartgps_widgets)/[\w/]+\.py):([A-Za-z_][\w.]*)`")
#: A cited module file, with or without a name after it.
MODULE_FILE = re.compile(r"`((?:processing|cartgps_widgets)/[\w/]+\.py)(?::[\w.]*)?`")
#: A dotted reference such as ``processing.positioning.mast_offset``.
DOTTED = re.compile(r"`((?:processing|cartgps_widgets)(?:\.[A-Za-z_]\w*)+)`")

#: What a docstring says when it restates the conventions (case-sensitive where marked).
CONVENTION_TERMS = {
    "clockwise": re.compile(r"clockwise", re.IGNORECASE),
    "degrees": re.compile(r"\bdegrees\b", re.IGNORECASE),
    "radians": re.compile(r"\bradians?\b", re.IGNORECASE),
    "world frame": re.compile(r"east-north-up|\bENU\b"),
    "body frame": re.compile(r"forward-right-down|\bFRD\b"),
    "NED frame": re.compile(r"north-east-down|\bNED\b"),
    "metres": re.compile(r"\bmetres\b", re.IGNORECASE),
    "nT": re.compile(r"\bnT\b"),
    "A·m²": re.compile(r"A·m²"),
    "mV": re.compile(r"\bmV\b"),
    "UTC": re.compile(r"\bUTC\b"),
    "axis order": re.compile(r"easting,\s+northing,?\s+(?:and\s+)?upward", re.IGNORECASE),
    "angle sign": re.compile(r"positive\s+(?:down|up|right|nose)", re.IGNORECASE),
}
#: Distinct convention terms from which a module docstring restates conventions at length.
AT_LENGTH = 3


def _page():
    return PAGE.read_text(encoding="utf-8")


def _section(text, title):
    """The body of the ``## title`` section of a markdown text (up to the next ``## ``)."""
    match = re.search(rf"^## {re.escape(title)}\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
    if match is None:
        raise AssertionError(f"{PAGE.name} has no section '## {title}'")
    return match.group(1)


def _defined(body):
    """Names a module or class body binds: defs, classes, assignments, imports."""
    names = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names[node.name] = node
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                for leaf in ast.walk(target):
                    if isinstance(leaf, ast.Name):
                        names[leaf.id] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names[node.target.id] = node
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for alias in node.names:
                names[(alias.asname or alias.name).split(".")[0]] = node
    return names


def _defines(path, dotted):
    """Whether the module file ``path`` defines ``dotted`` (``name`` or ``Class.attr``)."""
    body = ast.parse(path.read_text(encoding="utf-8")).body
    for part in dotted.split("."):
        node = _defined(body).get(part)
        if node is None:
            return False
        body = node.body if isinstance(node, ast.ClassDef) else []
    return True


def _module_file(dotted_module):
    """The file of a dotted module (``a.b`` -> a/b.py or a/b/__init__.py), or None."""
    base = ROOT.joinpath(*dotted_module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _resolves(dotted):
    """Whether ``processing.mod.name`` names an existing module, or a name defined in one."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        path = _module_file(".".join(parts[:cut]))
        if path is not None:
            rest = ".".join(parts[cut:])
            return not rest or _defines(path, rest)
    return False


def _restates_conventions(docstring):
    """The convention terms a docstring uses, when it uses at least :data:`AT_LENGTH`."""
    found = sorted(name for name, pattern in CONVENTION_TERMS.items() if pattern.search(docstring))
    return found if len(found) >= AT_LENGTH else []


def test_page_exists_and_has_its_sections():
    text = _page()
    for title in ("Axes", "Angles", "Units", "Time", "Progress", "QGIS", DIFFERS):
        _section(text, title)


def test_every_cited_definition_exists():
    # every citation on the page, not only in the to-do section: that section shrinks as
    # its entries are fixed and deleted, while the other sections cite the code they describe
    citations = CITATION.findall(_page())
    assert len(CITATION.findall(_section(_page(), DIFFERS))) <= len(citations)
    # a handful of citations at the very least: guards against a pattern that finds nothing
    assert len(citations) >= 10, citations
    missing = []
    for file, name in citations:
        path = ROOT / file
        if not path.is_file():
            missing.append(f"{file} (no such file)")
        elif not _defines(path, name):
            missing.append(f"{file}:{name} (not defined there)")
    assert not missing, f"{PAGE.name} '{DIFFERS}' cites what does not exist: {missing}"


def test_every_named_module_exists():
    text = _page()
    files = set(MODULE_FILE.findall(text))
    dotted = set(DOTTED.findall(text))
    assert files and dotted
    missing = sorted(f for f in files if not (ROOT / f).is_file())
    missing += sorted(d for d in dotted if not _resolves(d))
    assert not missing, f"{PAGE.name} names modules or names that do not exist: {missing}"


def test_readme_points_to_the_page():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert f"({POINTER})" in readme, "README.md should link docs/conventions.md"


def test_module_docstrings_that_restate_conventions_point_to_the_page():
    offenders = []
    for path in sorted((ROOT / "processing").rglob("*.py")):
        docstring = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        terms = _restates_conventions(docstring)
        if terms and POINTER not in docstring:
            offenders.append(f"{path.relative_to(ROOT)} ({', '.join(terms)})")
    assert not offenders, (
        "these module docstrings state axes, angles or units at length without pointing "
        f"to {POINTER}: {offenders}"
    )


@pytest.mark.parametrize(
    ("docstring", "restates"),
    [
        (
            "Frames: world east-north-up (ENU), body forward-right-down (FRD); heading in "
            "degrees clockwise from north.",
            True,
        ),
        ("Readers for NMEA logs; one row per GGA sentence.", False),
        ("Sparse HMM: predecessor lists, in-degrees kept small.", False),
    ],
)
def test_the_restatement_detector(docstring, restates):
    assert bool(_restates_conventions(docstring)) is restates


def test_the_definition_check_can_fail(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("X = 1\nclass A:\n    def f(self):\n        pass\n", encoding="utf-8")
    assert _defines(module, "X") and _defines(module, "A.f")
    assert not _defines(module, "f") and not _defines(module, "A.g") and not _defines(module, "Y")
