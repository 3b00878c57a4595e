"""Every third-party module that the project imports is declared in ``pyproject.toml``.

A module that arrives only through another package (``annotated_types`` through pydantic, ``scs``
through cvxpy) or that a developer installed by hand (slycot, once) works on one machine and fails
on a fresh one. This test reads every tracked Python file's imports with ``ast`` (imports inside
functions and ``try`` blocks included), maps each module to the distribution that provides it, and
compares with ``[project].dependencies`` plus every optional group.

The checker is first shown to fail: on a synthetic file that imports an undeclared module.
"""

from __future__ import annotations

import ast
import importlib.metadata as md
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def declared_distributions(pyproject: Path) -> set[str]:
    """Normalised names of the distributions that ``pyproject`` declares (extras included)."""
    project = tomllib.loads(pyproject.read_text())["project"]
    specs = list(project.get("dependencies", []))
    for group in project.get("optional-dependencies", {}).values():
        specs += group
    names = set()
    for spec in specs:
        names.add(_norm(re.split(r"[\s\[<>=!~;]", spec, maxsplit=1)[0]))
        extras = re.match(r"[^\[]+\[([^\]]+)\]", spec)
        if extras:   # dask[distributed] brings the distribution of that name
            names |= {_norm(x) for x in extras.group(1).split(",")}
    return names


def imported_modules(files: list[Path], own: set[str]) -> dict[str, Path]:
    """Top-level third-party module -> first file that imports it."""
    found: dict[str, Path] = {}
    for path in files:
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top not in own and top != "__future__":
                    found.setdefault(top, path)
    return found


def undeclared(files: list[Path], own: set[str], declared: set[str]) -> list[str]:
    """One line per imported module that no declared distribution provides."""
    providers = md.packages_distributions()
    out = []
    for module, where in sorted(imported_modules(files, own).items()):
        dists = {_norm(d) for d in providers.get(module, [])}
        if not dists & declared:
            out.append(f"{module} (imported in {where.relative_to(ROOT) if where.is_relative_to(ROOT) else where}; "
                       f"provided by {sorted(dists) or 'nothing installed'})")
    return out


def _tracked_python_files() -> list[Path]:
    listed = subprocess.run(["git", "ls-files", "*.py"], cwd=ROOT, capture_output=True, text=True, check=True)
    return [ROOT / p for p in listed.stdout.split()]


def _own_packages(files: list[Path]) -> set[str]:
    """Top-level packages, and every module's own name (a benchmark imports its sibling script)."""
    return {p.relative_to(ROOT).parts[0].removesuffix(".py") for p in files} | {p.stem for p in files}


def test_every_import_is_declared():
    files = _tracked_python_files()
    assert len(files) > 50   # the listing worked
    assert undeclared(files, _own_packages(files), declared_distributions(ROOT / "pyproject.toml")) == []


def test_the_check_fails_on_an_undeclared_import(tmp_path):
    files = _tracked_python_files()
    declared = declared_distributions(ROOT / "pyproject.toml")
    # pydantic's own dependency: installed here, but not declared by the project
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    import pydantic_core\n")
    lines = undeclared(files + [probe], _own_packages(files), declared)
    assert len(lines) == 1 and lines[0].startswith("pydantic_core (imported in")
    # a module that nothing installed provides is reported too
    probe.write_text("try:\n    import not_a_real_module_xyz\nexcept ImportError:\n    pass\n")
    lines = undeclared(files + [probe], _own_packages(files), declared)
    assert lines == [f"not_a_real_module_xyz (imported in {probe}; provided by nothing installed)"]
