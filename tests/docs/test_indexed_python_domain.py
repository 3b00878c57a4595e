"""The indexed Python domain finds what Sphinx's own Python domain finds, in the same order.

``docs/_ext/indexed_python_domain.py`` reads the fuzzy search of cross-references from an index
of the objects' last names. Here both domains search the objects of the session's quick build
(``docs_html``) for every last name that several objects share, a tenth of the others, builtin
types, dotted and called names, for several roles, and must give the same matches. The
comparison is first shown to tell a search that misses a candidate.
"""

from __future__ import annotations

import pickle

from sphinx.domains.python import PythonDomain

from tests.docs.site import extension

_EXTENSION = extension("indexed_python_domain")
IndexedPythonDomain = _EXTENSION.IndexedPythonDomain

ROLES = ("class", "meth", None)


def searches(domain, env, names) -> list:
    """Every fuzzy search of ``names`` by ``domain`` (the mode the index serves), for each role,
    from no module and from a class of the API."""
    return [
        domain.find_obj(env, modname, classname, name, role, 1)
        for name in names
        for role in ROLES
        for modname, classname in ((None, None), ("nonlinear.scenario", "Scenario"))
    ]


def test_the_indexed_domain_finds_every_match_the_plain_domain_finds(docs_html):
    with open(docs_html.parent / "doctrees" / "environment.pickle", "rb") as f:
        env = pickle.load(f)
    plain, indexed = PythonDomain(env), IndexedPythonDomain(env)
    by_last: dict[str, int] = {}
    for name in plain.objects:
        by_last[name.rpartition(".")[2]] = by_last.get(name.rpartition(".")[2], 0) + 1
    assert len(by_last) > 500
    # every name documented more than once, every tenth other name, builtins, dotted, called
    names = [n for k, n in enumerate(sorted(by_last)) if by_last[n] > 1 or k % 10 == 0]
    names += ["float", "ndarray", "replace()", "scenario.Scenario", "Scenario.replace", ""]
    expected = searches(plain, env, names)
    assert sum(len(m) > 1 for m in expected) > 10  # names with several matches are searched
    assert searches(indexed, env, names) == expected
    # a search that misses one candidate gives other matches: the comparison sees it
    first = next(name for name in plain.objects if name.endswith(".Scenario"))
    indexed.last_names()["Scenario"].remove(first)
    assert searches(indexed, env, ["Scenario"]) != searches(plain, env, ["Scenario"])


def test_the_index_follows_the_objects(docs_html):
    with open(docs_html.parent / "doctrees" / "environment.pickle", "rb") as f:
        env = pickle.load(f)
    plain, indexed = PythonDomain(env), IndexedPythonDomain(env)  # one set of objects
    name = "nonlinear.scenario.Scenario"
    assert (name, plain.objects[name]) in indexed.find_obj(env, None, None, "Scenario", "class", 1)
    indexed.clear_doc(plain.objects[name].docname)
    found = indexed.find_obj(env, None, None, "Scenario", "class", 1)
    assert name not in dict(found)
    assert found == plain.find_obj(env, None, None, "Scenario", "class", 1)
