"""numpydoc validation of the public API's docstrings.

The public names are those in ``__all__`` of every module of the packages (a module without
``__all__``: its functions and classes whose names do not start with ``_``), each checked where it
is defined. The codes checked:

* GL08 (no docstring), for functions and classes;
* PR01 (a parameter not documented) and PR02 (a documented parameter that does not exist), for
  functions against their signature and for classes against their constructor's;
* RT01 (no Returns section) for functions that return a value.

Dataclasses and pydantic models: their constructor's parameters are their fields. A field counts
as documented when the class docstring names it under "Parameters" or "Attributes" (numpydoc's
own check accepts only "Parameters"; for a record type "Attributes" says the same), and a pydantic
field also when it carries ``Field(description=...)`` (the text the model's schema and its error
messages show).

A class whose constructor is inherited from outside the project (an ``argparse`` formatter, a
warning class) documents no constructor parameters of its own.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil

from numpydoc.docscrape import ClassDoc
from numpydoc.validate import validate

PACKAGES = ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench")
CODES = ("GL08", "PR01", "PR02", "RT01")



def modules():
    """Every module of PACKAGES, by name (``__main__`` modules left out: they run a program)."""
    for package in PACKAGES:
        yield package
        root = importlib.import_module(package)
        for info in pkgutil.walk_packages(root.__path__, prefix=f"{package}."):
            if not info.name.endswith("__main__"):
                yield info.name


def public_names(module_name: str):
    """The ``module.name`` of each public function and class of a module, and the object."""
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, obj in vars(module).items() if not n.startswith("_")
                 and (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module_name]
    for name in names:
        obj = getattr(module, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            yield f"{module_name}.{name}", obj


def _is_pydantic(cls) -> bool:
    return hasattr(cls, "model_fields") and isinstance(getattr(cls, "model_fields"), dict)


def _documented_fields(cls) -> set[str]:
    """Fields a record type documents: under Parameters or Attributes, or by a pydantic description."""
    doc = ClassDoc(cls, config={"show_class_members": False})
    names = set()
    for section in ("Parameters", "Attributes", "Other Parameters"):
        for item in doc[section]:
            names.update(part.strip().lstrip("*") for part in item.name.split(","))
    if _is_pydantic(cls):
        names.update(n for n, f in cls.model_fields.items() if f.description)
    return names


def problems(path: str, obj) -> list[str]:
    """The checked numpydoc errors of one public name, as ``CODE message`` lines."""
    errors = [(code, message) for code, message in validate(path)["errors"] if code in CODES]
    if inspect.isfunction(obj) and list(inspect.signature(obj).parameters)[:1] == ["cls"]:
        # numpydoc drops a first parameter named cls (it takes the function for a classmethod)
        errors = [(c, m) for c, m in errors if (c, m) != ("PR02", "Unknown parameters {'cls'}")]
    if inspect.isclass(obj):
        errors = [(c, m) for c, m in errors if c != "RT01"]
        init = getattr(obj, "__init__", None)
        if not str(getattr(init, "__module__", "") or "").startswith(PACKAGES):
            errors = [(c, m) for c, m in errors if c not in ("PR01", "PR02")]
        if dataclasses.is_dataclass(obj) or _is_pydantic(obj):
            fields = (list(obj.model_fields) if _is_pydantic(obj) else [f.name for f in dataclasses.fields(obj)
                                                                         if f.init])
            documented = _documented_fields(obj)
            errors = [(c, m) for c, m in errors if c not in ("PR01", "PR02")]
            errors += [("PR01", f"field {f!r} not documented") for f in fields if f not in documented]
    return [f"{code} {message}" for code, message in errors]


def survey() -> dict[str, list[str]]:
    """Every covered public name and its problems (a re-exported object once, where first listed)."""
    found, seen = {}, set()
    for module_name in modules():
        for path, obj in public_names(module_name):
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            found[path] = problems(path, obj)
    return found


def test_the_check_fails_on_a_synthetic_function(tmp_path, monkeypatch):
    """The check is trusted because it reports each code on a function built to have it."""
    (tmp_path / "synthetic_docs.py").write_text(
        'def undocumented(x):\n    return x\n\n\n'
        'def partial(x, y):\n    """Sum.\n\n    Parameters\n    ----------\n    x : float\n        One [m].\n'
        '    z : float\n        Not a parameter [m].\n    """\n    return x + y\n\n\n'
        'def complete(x):\n    """Twice ``x``.\n\n    Parameters\n    ----------\n    x : float\n'
        '        A length [m].\n\n    Returns\n    -------\n    float\n        Twice it [m].\n    """\n'
        '    return 2 * x\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("synthetic_docs")
    assert [p.split()[0] for p in problems("synthetic_docs.undocumented", module.undocumented)] == ["GL08"]
    codes = {p.split()[0] for p in problems("synthetic_docs.partial", module.partial)}
    assert codes == {"PR01", "PR02", "RT01"}
    assert problems("synthetic_docs.complete", module.complete) == []


def test_the_check_reads_record_fields_from_attributes(tmp_path, monkeypatch):
    (tmp_path / "synthetic_records.py").write_text(
        'from dataclasses import dataclass\n\n\n@dataclass\nclass Point:\n    """A point.\n\n'
        '    Attributes\n    ----------\n    x : float\n        Abscissa [m].\n    """\n\n    x: float\n    y: float\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("synthetic_records")
    assert problems("synthetic_records.Point", module.Point) == ["PR01 field 'y' not documented"]


def test_public_api_docstrings_are_complete():
    failing = {path: errs for path, errs in survey().items() if errs}
    report = "\n".join(f"{path}: {'; '.join(errs)}" for path, errs in sorted(failing.items()))
    assert not failing, f"{len(failing)} public names with incomplete docstrings:\n{report}"
