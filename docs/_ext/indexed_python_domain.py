"""The Python domain with its fuzzy search read from an index of the objects' last names.

A type in a field list (``x : float``, and every type the signatures put in the descriptions)
becomes a cross-reference that Sphinx resolves in its fuzzy mode when no exact name matches: it
scans every documented object for a name ending in ``.float``, once per reference, so the cost
grows with the references times the objects. Here the scan reads only the objects whose last
dotted name is the reference's own (every name that ends in ``.float`` has ``float`` last), in
the domain's order: the same matches, in the same order. The index is rebuilt after any object
is added or removed.
"""

from __future__ import annotations

from sphinx.domains.python import PythonDomain


class _Narrowed:
    """The domain's objects, iterated over the candidates of one fuzzy search only."""

    __slots__ = ("candidates", "whole")

    def __init__(self, whole: dict, candidates: list[str]) -> None:
        self.whole, self.candidates = whole, candidates

    def __contains__(self, name: str) -> bool:
        return name in self.whole

    def __getitem__(self, name: str):
        return self.whole[name]

    def __iter__(self):
        return iter(self.candidates)


class IndexedPythonDomain(PythonDomain):
    """:class:`~sphinx.domains.python.PythonDomain`, its fuzzy search indexed by last names."""

    _index: dict[str, list[str]] | None = None
    _narrowed: _Narrowed | None = None

    @property
    def objects(self):
        """The documented objects by full name (within a fuzzy search: its candidates first)."""
        if self._narrowed is not None:
            return self._narrowed
        return self.data.setdefault("objects", {})

    def last_names(self) -> dict[str, list[str]]:
        """``{last dotted name: [full names, in the domain's order]}`` of every object."""
        if self._index is None:
            index: dict[str, list[str]] = {}
            for name in self.objects:
                index.setdefault(name.rpartition(".")[2], []).append(name)
            self._index = index
        return self._index

    def note_object(self, *args, **kwargs) -> None:
        """Record an object (see the base class) and drop the index."""
        self._index = None
        super().note_object(*args, **kwargs)

    def clear_doc(self, docname: str) -> None:
        """Forget a document's objects (see the base class) and drop the index."""
        self._index = None
        super().clear_doc(docname)

    def merge_domaindata(self, docnames, otherdata) -> None:
        """Take a parallel reader's objects (see the base class) and drop the index."""
        self._index = None
        super().merge_domaindata(docnames, otherdata)

    def find_obj(self, env, modname, classname, name, type, searchmode=0):
        """The matches of ``name`` (see the base class); the fuzzy mode reads the index."""
        if searchmode != 1 or self._narrowed is not None:
            return super().find_obj(env, modname, classname, name, type, searchmode)
        last = name.removesuffix("()").rpartition(".")[2]
        self._narrowed = _Narrowed(self.objects, self.last_names().get(last, []))
        try:
            return super().find_obj(env, modname, classname, name, type, searchmode)
        finally:
            self._narrowed = None


def setup(app):
    """Register the domain in place of Sphinx's own (a Sphinx extension entry point)."""
    app.add_domain(IndexedPythonDomain, override=True)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
