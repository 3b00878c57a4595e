"""A small per-process store of compiled optimisation problems, lent out one user at a time.

An LMI problem of :mod:`lpv.synthesis.lmi_problem` is compiled once per structure (its
dimensions, plants per group, constraint families) and solved again with new data. The compiled
problem holds the data of its last solve, so two solves must not use it at the same time: the
store lends each entry to one user at a time (:meth:`ProblemStore.borrowed`), and a user who finds
the entry lent out (another thread, or a solve nested in a solve) gets a private entry built
afresh, used once and not kept. An entry is built the same way whether it is kept or private,
so what a solve returns does not depend on which one it got.

The store keeps at most ``capacity`` entries (more only while they are lent out) and evicts the
least recently used idle one. A forked child
process starts with the parent's idle entries (inherited, not copied), drops those a parent's
thread had lent out at the fork (they may be half written) and gets a fresh lock.
"""

from __future__ import annotations

import os
import threading
import weakref
from collections import OrderedDict
from contextlib import contextmanager

from safeio.errors import ConfigError

__all__ = ["ProblemStore"]

_STORES: weakref.WeakSet = weakref.WeakSet()


class ProblemStore:
    """Entries built by a caller's function, one per key, lent to one user at a time.

    Parameters
    ----------
    capacity : int
        Most entries kept [-] (at least 1); the least recently used is evicted first.

    Attributes
    ----------
    hits, misses : int
        Loans of a kept entry, and entries built (kept or private) [-].
    """

    def __init__(self, capacity: int):
        if not isinstance(capacity, int) or isinstance(capacity, bool) or capacity < 1:
            raise ConfigError("capacity", "must be an integer >= 1", capacity)
        self.capacity = capacity
        self.hits = 0
        self.misses = 0
        self._entries: OrderedDict = OrderedDict()
        self._lent: set = set()
        self._guard = threading.Lock()
        _STORES.add(self)

    def __len__(self) -> int:
        """Number of entries kept [-]."""
        return len(self._entries)

    def __contains__(self, key) -> bool:
        """Is an entry of ``key`` kept?"""
        with self._guard:
            return key in self._entries

    def keys(self) -> list:
        """The keys of the kept entries, least recently used first."""
        with self._guard:
            return list(self._entries)

    def clear(self) -> None:
        """Forget every kept entry (those lent out are returned to nobody)."""
        with self._guard:
            self._entries.clear()
            self._lent.clear()

    @contextmanager
    def borrowed(self, key, build):
        """The entry of ``key``, for this user alone until the ``with`` block ends.

        Parameters
        ----------
        key : hashable
            What fixes the entry's structure.
        build : callable
            ``build() -> entry``, called when no idle entry of ``key`` is kept.

        Yields
        ------
        object
            The kept entry, a new one that is then kept, or (when the kept entry of ``key`` is
            lent out) a private one.
        """
        with self._guard:
            entry = self._entries.get(key)
            if entry is not None and key not in self._lent:
                self._lent.add(key)
                self._entries.move_to_end(key)
                self.hits += 1
                kept = True
            else:
                entry, kept = None, False
        if entry is None:
            entry = build()
            with self._guard:
                self.misses += 1
                if key not in self._entries:
                    self._entries[key] = entry
                    self._lent.add(key)
                    kept = True
                    self._evict()
        try:
            yield entry
        finally:
            if kept:
                with self._guard:
                    self._lent.discard(key)

    def _evict(self) -> None:
        idle = [key for key in self._entries if key not in self._lent]
        for key in idle[: max(0, len(self._entries) - self.capacity)]:
            del self._entries[key]

    def _after_fork_in_child(self) -> None:
        self._guard = threading.Lock()
        for key in self._lent:
            self._entries.pop(key, None)
        self._lent = set()


def _renew_after_fork() -> None:
    for store in list(_STORES):
        store._after_fork_in_child()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_renew_after_fork)
