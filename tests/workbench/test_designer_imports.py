"""The browser designer is a client of the library: nothing it imports reaches the command line.

The designer's modules (``workbench.designer*``) and every project module they import, directly
or through others, anywhere in their source (imports inside functions included), must be outside
``workbench.cli*``. The walk of :mod:`tests.test_architecture` finds the imports; the check is
first shown to catch a command-line import hidden two modules away, inside a function.
"""

from __future__ import annotations

from pathlib import Path

from tests.test_architecture import ROOT, imports_of, project_modules


def designer_reach(root: Path) -> dict[str, list[str]]:
    """Every project module the designer's modules reach, with the import chain that reaches it."""
    known = project_modules(root)
    chains = {m: [m] for m in known if m.startswith("workbench.designer")}
    todo = list(chains)
    while todo:
        module = todo.pop()
        for target in imports_of(module, known[module], known):
            if target not in chains:
                chains[target] = chains[module] + [target]
                todo.append(target)
    return chains


def command_line_imports(root: Path) -> list[str]:
    """The import chains from a designer module into ``workbench.cli*``."""
    return sorted(" -> ".join(chain) for module, chain in designer_reach(root).items()
                  if module.startswith("workbench.cli"))


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for layer in ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench"):
        (tmp_path / layer).mkdir(exist_ok=True)
        (tmp_path / layer / "__init__.py").touch()
    return tmp_path


def test_the_check_finds_a_command_line_import_two_modules_away(tmp_path):
    root = _tree(tmp_path, {
        "workbench/designer/app.py": "from workbench.designer import model\n",
        "workbench/designer/model.py": "def run():\n    from workbench.helpers import go\n",
        "workbench/helpers.py": "def go():\n    from workbench.cli.lpv import main\n",
        "workbench/cli/lpv.py": "def main():\n    pass\n",
        "lpv/design.py": "X = 1\n",
    })
    assert command_line_imports(root) == ["workbench.designer.model -> workbench.helpers -> workbench.cli.lpv"]
    (root / "workbench/helpers.py").write_text("def go():\n    from lpv.design import X\n")
    assert command_line_imports(root) == []
    assert "lpv.design" in designer_reach(root)


def test_the_designer_imports_nothing_from_the_command_line():
    reach = designer_reach(ROOT)
    assert "workbench.designer.model" in reach and "lpv.synthesis.pdlf_pipeline" in reach
    assert command_line_imports(ROOT) == []
