"""Independent studies run together: named stages, their dependencies, one shared process pool.

A :class:`Schedule` holds stages, each a function of the results of the stages it comes after.
:meth:`Schedule.run` starts every stage whose dependencies have finished, each in a thread of
this process; the threads only orchestrate, because their studies' parallel maps go to the
shared pool (:class:`analysis.backends.SharedPool`), which dispatches them by each stage's
priority. Without a pool the stages run one after the other, in the order they were added, in
this thread. Each stage's result is the same either way: a study's runs depend only on their
own arguments (:func:`analysis.backends.parallel_map`).
"""

from __future__ import annotations

import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass, field

from analysis.backends import stage


@dataclass
class StageTiming:
    """When one stage ran and what it cost.

    Attributes
    ----------
    start_s, end_s : float
        Start and end, from the schedule's start [s] (wall).
    thread_cpu_s : float
        CPU time of the stage's own thread in this process [s].
    pool_cpu_s : float
        CPU time of its tasks in the shared pool's processes [s] (user + system).
    """

    start_s: float = 0.0
    end_s: float = 0.0
    thread_cpu_s: float = 0.0
    pool_cpu_s: float = 0.0

    def as_dict(self) -> dict:
        """The timing, JSON-ready: ``start_s``, ``end_s``, ``wall_s``, ``cpu_s`` [s].

        Returns
        -------
        dict
        """
        return {
            "start_s": round(self.start_s, 3),
            "end_s": round(self.end_s, 3),
            "wall_s": round(self.end_s - self.start_s, 3),
            "cpu_s": round(self.thread_cpu_s + self.pool_cpu_s, 3),
        }


@dataclass
class _Stage:
    name: str
    function: object
    after: tuple
    priority: int
    timing: StageTiming = field(default_factory=StageTiming)


class Schedule:
    """Stages of a program of studies and their dependencies (module docstring).

    Parameters
    ----------
    pool : analysis.backends.SharedPool or None
        The pool the stages' studies submit to (None: run the stages serially).
    on_done : callable, optional
        Called with a stage's name and its :meth:`StageTiming.as_dict` when it finishes (in the
        thread that runs :meth:`run`).
    """

    def __init__(self, pool=None, on_done=None):
        self._pool = pool
        self._on_done = on_done
        self._stages: dict[str, _Stage] = {}

    def add(self, name: str, function, *, after=(), priority: int = 1) -> None:
        """Add stage ``name``: ``function(done)``, ``done`` the results of the stages ``after``.

        Parameters
        ----------
        name : str
            Unique name; the key of its result and timing.
        function : callable
            Called with ``{stage name: result}`` of the stages in ``after``.
        after : sequence of str
            Stages added before this one whose results it needs.
        priority : int
            Dispatch priority of its tasks in the shared pool: 0 first (the critical path),
            higher later (long studies that fill idle cores).
        """
        if name in self._stages:
            raise ValueError(f"stage {name!r} is already scheduled")
        missing = [a for a in after if a not in self._stages]
        if missing:
            raise ValueError(f"stage {name!r} comes after unknown stages {missing}")
        self._stages[name] = _Stage(name, function, tuple(after), int(priority))

    def timings(self) -> dict:
        """Each stage's :meth:`StageTiming.as_dict`, in the order the stages were added.

        Returns
        -------
        dict
        """
        return {name: s.timing.as_dict() for name, s in self._stages.items()}

    def run(self) -> dict:
        """Run every stage; return ``{name: result}``.

        The first error a stage raises is raised here, after the stages already running have
        ended (the pool is stopped, :meth:`~analysis.backends.SharedPool.stop`, so that they
        end at their next task); stages not yet started do not start. An interruption of this
        thread stops the pool in the same way.

        Returns
        -------
        dict
            Each stage's result.
        """
        self._start = time.perf_counter()
        results: dict = {}
        if self._pool is None:
            for s in self._stages.values():
                results[s.name] = self._call(s, results)
                self._finished(s.name)
            return results
        pending = dict(self._stages)
        running = {}
        error = None
        with ThreadPoolExecutor(
            max_workers=max(1, len(pending)), thread_name_prefix="stage"
        ) as threads:
            try:
                while pending or running:
                    if error is None:
                        for s in [
                            s for s in pending.values() if all(a in results for a in s.after)
                        ]:
                            del pending[s.name]
                            running[threads.submit(self._call, s, results)] = s.name
                    if not running:
                        break
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    for future in done:
                        name = running.pop(future)
                        try:
                            results[name] = future.result()
                        except BaseException as exc:  # noqa: BLE001  (raised below, once the rest end)
                            if error is None:
                                error = exc
                                self._pool.stop()
                        else:
                            self._finished(name)
            except BaseException:
                # interrupted here (Ctrl-C): the running stages end at their next task
                self._pool.stop()
                raise
        if error is not None:
            raise error
        return results

    def _call(self, s: _Stage, results: dict):
        s.timing.start_s = time.perf_counter() - self._start
        cpu = time.thread_time()
        try:
            with stage(s.name, s.priority):
                return s.function({a: results[a] for a in s.after})
        finally:
            s.timing.thread_cpu_s = time.thread_time() - cpu
            s.timing.end_s = time.perf_counter() - self._start
            if self._pool is not None:
                s.timing.pool_cpu_s = self._pool.cpu_s.get(s.name, 0.0)

    def _finished(self, name: str) -> None:
        if self._on_done is not None:
            self._on_done(name, self._stages[name].timing.as_dict())
