"""The import graph of the packages: dependencies point one way, with no circle and no import by string.

The layers, from the ground up::

    safeio     errors, descriptions, checks, atomic files   (imports nothing of the project)
    nonlinear  vehicle model, plant, simulator, nonlinear controllers
    lpv        linearisation, LMI synthesis, scheduled linear controllers
    hmv        the controller registry and the public entry points
    analysis   metrics, studies, claims, figures
    workbench  command line and report

A module may import its own package and the layers below it. Every import counts, those inside
functions included. The checks are first shown to fail on small synthetic trees.
Modules over 800 lines are listed for review (a size report, not a cap on a module's job).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench")
#: Modules longer than this are listed for review (the size report).
REVIEW_LINES = 800
#: modules a reviewer has read and kept over the review size: the lines they were reviewed at (a
#: module that grows past them is listed again) and the reason
KEPT_ON_REVIEW = {
    "nonlinear.controllers.ptadp": (
        1060,
        "one job, the compiled PT-ADP step (the printed law and its variants, on shared scalar "
        "helpers, its parameters read by name from PtadpParams); ruff's format writes its "
        "arithmetic on 3-tuples one term a line",
    ),
}


def module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules(root: Path, packages=LAYERS) -> dict[str, Path]:
    return {module_name(root, p): p for pkg in packages for p in sorted((root / pkg).rglob("*.py"))}


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    """The longest project module that ``name`` refers to (``a.b.c`` -> ``a.b`` if ``c`` is a name)."""
    while name:
        if name in known:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, path: Path, known: dict[str, Path]) -> set[str]:
    """Project modules imported by ``module`` anywhere in its source (relative imports resolved)."""
    out = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        out |= {r for r in (_resolve(n, known) for n in names) if r and r != module}
    return out


def string_imports(path: Path, packages=LAYERS) -> list[str]:
    """``import_module``/``__import__`` calls whose argument names a project module or is not a literal."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call):
            fn = node.func
            name = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")
            if name in ("import_module", "__import__"):
                arg = node.args[0] if node.args else None
                literal = isinstance(arg, ast.Constant) and isinstance(arg.value, str)
                if not literal or arg.value.split(".")[0] in packages:
                    found.append(f"{path.name}:{node.lineno}")
    return found


def upward_imports(graph: dict[str, set[str]], layers=LAYERS) -> list[str]:
    rank = {pkg: i for i, pkg in enumerate(layers)}
    return sorted(
        f"{m} -> {t}"
        for m, targets in graph.items()
        for t in targets
        if rank[t.split(".")[0]] > rank[m.split(".")[0]]
    )


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def import_graph(root: Path, packages=LAYERS) -> dict[str, set[str]]:
    known = project_modules(root, packages)
    return {m: imports_of(m, p, known) for m, p in known.items()}


# --- the checks shown to fail on synthetic trees ---------------------------------------------


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_an_upward_import_is_found(tmp_path):
    root = _tree(
        tmp_path,
        {
            "low/__init__.py": "",
            "low/a.py": "def f():\n    from high.b import g\n",
            "high/__init__.py": "",
            "high/b.py": "from low.a import f\n",
        },
    )
    graph = import_graph(root, ("low", "high"))
    assert upward_imports(graph, ("low", "high")) == ["low.a -> high.b"]


def test_a_circle_is_found(tmp_path):
    root = _tree(
        tmp_path,
        {
            "p/__init__.py": "",
            "p/a.py": "from p import b\n",
            "p/b.py": "from .c import x\n",
            "p/c.py": "def x():\n    import p.a\n",
        },
    )
    assert circles(import_graph(root, ("p",))) == [["p.a", "p.b", "p.c"]]


def test_an_import_by_string_is_found(tmp_path):
    root = _tree(
        tmp_path,
        {
            "p/__init__.py": "",
            "p/a.py": "from importlib import import_module\n"
            "m = import_module('p.b')\nn = import_module('json')\n",
        },
    )
    assert string_imports(root / "p" / "a.py", ("p",)) == ["a.py:2"]


# --- the project --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph():
    return import_graph(ROOT)


def test_every_package_is_in_a_layer():
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"tests", "benchmarks", "docs"}
    assert packages == set(LAYERS)


def test_no_import_points_up_a_layer(graph):
    assert upward_imports(graph) == []


def test_no_circle(graph):
    assert circles(graph) == []


def test_no_import_by_string():
    assert [s for p in project_modules(ROOT).values() for s in string_imports(p)] == []


def test_the_ground_imports_nothing_of_the_project(graph):
    assert all(
        t.startswith("safeio") for m, ts in graph.items() if m.startswith("safeio") for t in ts
    )


def oversized_modules(root: Path, limit: int = REVIEW_LINES, packages=LAYERS) -> dict[str, int]:
    """The modules longer than ``limit`` lines, with their line counts, longest first."""
    sizes = {m: len(p.read_text().splitlines()) for m, p in project_modules(root, packages).items()}
    return dict(sorted(((m, n) for m, n in sizes.items() if n > limit), key=lambda mn: -mn[1]))


def test_the_size_report_lists_exactly_the_long_modules(tmp_path):
    root = _tree(
        tmp_path,
        {
            "safeio/short.py": "x = 1\n" * 10,
            "safeio/long.py": "x = 1\n" * 12,
            "safeio/longer.py": "x = 1\n" * 20,
        },
    )
    assert list(oversized_modules(root, limit=10, packages=("safeio",)).items()) == [
        ("safeio.longer", 20),
        ("safeio.long", 12),
    ]


def test_no_module_is_over_the_review_size():
    """The review gate: a module over 800 lines is listed here, to be split by job or kept on review.

    Length is not the measure of a module's job; this lists the outliers for a reviewer.
    """
    report = oversized_modules(ROOT)
    unreviewed = {
        m: n for m, n in report.items() if m not in KEPT_ON_REVIEW or n > KEPT_ON_REVIEW[m][0]
    }
    assert unreviewed == {}, "modules over 800 lines, for review: " + ", ".join(
        f"{m} ({n} lines)" for m, n in unreviewed.items()
    )
