"""Runs in lockstep: the batches of a campaign's runs that wait at the same time, evaluated as one.

A batched backend (``backend="mjx"``) is worth a GPU only with thousands of worlds per block; one
run's batch is 30. The campaign already drives ``parallel_runs`` runs in threads that share one
executor, and each run submits its batch as one row-wise call ``fn(oracle, params, seeds)`` (one
record per row, in order) and waits for it. :class:`GatheringExecutor` holds those calls until
every run taking part has one queued, or ``linger`` seconds have passed since the first, then
makes one call per oracle -- the rows of every run concatenated -- and hands each run its own rows
back. The linger is a safety timeout, not a schedule (default :data:`LINGER`, 30 s): a run that
has just ended or failed leaves at once (:meth:`GatheringExecutor.taking_part`), and one that is
telling its optimizer or writing its checkpoint submits its next batch within a second or so, so
waiting for it costs little. A short linger would instead send the runs that came first as a stray
small block: on MJX a new block size is a new compilation, and a small block wastes the device.

Records do not change on the CPU oracle: a candidate's record depends on its parameters and seed
only, whatever the block. On MJX a record depends in its round-off on the block it was stepped in
(its size and the row's place: XLA vectorises rows unevenly), so a gathered MJX campaign is
reproducible only statistically; the calls of a block are put in the order of their seeds, so the
same calls make the same block whatever order the threads queued them in. A call of another shape
(an oracle's ``prepare``) runs at once in the caller's thread.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class _Call:
    fn: Callable[..., Any]
    oracle: Any
    params: np.ndarray
    seeds: list
    future: Future


def _gatherable(args: tuple, kwargs: dict) -> bool:
    return not kwargs and len(args) == 3 and isinstance(args[1], np.ndarray) and isinstance(args[2], list)


def _seed_order(call: _Call) -> tuple:
    """Where a call goes in its block: by its first seed (entropy, spawn key), not by arrival."""
    s = call.seeds[0] if call.seeds else None
    return (str(getattr(s, "entropy", "")), tuple(getattr(s, "spawn_key", ())))


def _oracle_key(fn: Callable[..., Any], oracle: Any) -> tuple:
    """Calls share a block when they call the same function on equal oracles (same class, same options)."""
    return (fn, type(oracle), repr(getattr(oracle, "options", id(oracle))))


LINGER = 30.0  # s: the longest a queued call waits for the other runs' (the module docstring)


class GatheringExecutor(Executor):
    """Gathers the row-wise calls of the runs taking part (:meth:`taking_part`) into one call per
    oracle (see the module docstring). The gathered call runs in the executor's own thread."""

    def __init__(self, linger: float = LINGER):
        if not linger >= 0:
            raise ValueError(f"linger must be >= 0 s, got {linger}")
        self.linger = linger
        self._cond = threading.Condition()
        self._queue: list[_Call] = []
        self._members = 0
        self._closed = False
        self.blocks: list[int] = []  # rows of every gathered call, in order (what a test or a timing reads)
        self._thread = threading.Thread(target=self._serve, name="devlearn-gather", daemon=True)
        self._thread.start()

    @contextmanager
    def taking_part(self) -> Iterator[None]:
        """A run's thread, while it runs: the executor waits for its call before it gathers."""
        with self._cond:
            self._members += 1
        try:
            yield
        finally:
            with self._cond:
                self._members -= 1
                self._cond.notify_all()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        if not _gatherable(args, kwargs):
            try:
                future.set_result(fn(*args, **kwargs))
            except BaseException as exc:  # noqa: BLE001 - handed to the caller through its future
                future.set_exception(exc)
            return future
        with self._cond:
            if self._closed:
                raise RuntimeError("cannot submit to a GatheringExecutor after shutdown")
            self._queue.append(_Call(fn, args[0], args[1], list(args[2]), future))
            self._cond.notify_all()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._cond:
            self._closed = True
            if cancel_futures:
                for call in self._queue:
                    call.future.cancel()
                self._queue.clear()
            self._cond.notify_all()
        if wait:
            self._thread.join()

    def _take(self) -> list[_Call] | None:
        """The calls of the next block: when every member has one queued, or the linger is over."""
        with self._cond:
            while not self._queue and not self._closed:
                self._cond.wait()
            if not self._queue:
                return None
            first = time.monotonic()
            while not self._closed and len(self._queue) < self._members:
                left = self.linger - (time.monotonic() - first)
                if left <= 0:
                    break
                self._cond.wait(left)
            calls, self._queue = self._queue, []
            return calls

    def _serve(self) -> None:
        while (calls := self._take()) is not None:
            groups: dict[tuple, list[_Call]] = {}
            for call in calls:
                groups.setdefault(_oracle_key(call.fn, call.oracle), []).append(call)
            for group in groups.values():
                self._evaluate(sorted(group, key=_seed_order))

    def _evaluate(self, group: list[_Call]) -> None:
        live = [c for c in group if c.future.set_running_or_notify_cancel()]
        if not live:
            return
        sizes = [len(c.params) for c in live]
        try:
            records = live[0].fn(live[0].oracle, np.concatenate([c.params for c in live]),
                                 [s for c in live for s in c.seeds])
            if len(records) != sum(sizes):
                raise RuntimeError(f"a gathered call returned {len(records)} records for {sum(sizes)} rows")
        except BaseException as exc:  # noqa: BLE001 - every run of the block sees the failure
            for c in live:
                c.future.set_exception(exc)
            return
        self.blocks.append(sum(sizes))
        at = 0
        for c, n in zip(live, sizes):
            c.future.set_result(list(records[at:at + n]))
            at += n
