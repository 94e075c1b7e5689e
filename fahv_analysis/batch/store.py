"""One append-only store of finished tasks, shared by every study.

A store is one JSON-lines file. Each line is one finished task::

    {"key": "<sha256>", "code": "<code fingerprint>", "value": {...}}

written as the task finishes, flushed and fsynced (:meth:`RowStore.append`), so finished
work survives a kill. The key is :func:`task_key`: a SHA-256 of the task's inputs (plain
data: the parameter and gain values, the grid point, the options...) **and** the code
fingerprint (:func:`fahv_analysis.provenance.code_fingerprint`). A rerun with the same
inputs and the same code finds the row and does not compute it again (resume); a change
to the code changes every key, so rows made by other code are never resumed (they stay in
the file, unread). A line cut short by a kill (the last line without its newline) or a
line that is not a JSON object is ignored: its task is computed again.

Values are stored as JSON with non-finite floats kept (``NaN``, ``Infinity``: Python's
JSON reads them back as floats) and returned *as read back*, also when just computed
(:func:`plain`), so that a fresh, a resumed, a serial and a parallel run give the same
values and the same files.

:func:`run_tasks` is the batch loop every study uses: keys, resume from the store, the
missing tasks mapped over an executor (:mod:`fahv_analysis.batch.executors`), rows
appended as they finish, values returned in task order.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

import fahv_analysis.provenance as _provenance
from fahv_analysis.batch.executors import Executor, OnFailure, SerialExecutor, track
from fahv_analysis.io import ensure_dir


def _default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    raise TypeError(f"not storable as JSON: {type(obj).__name__}")


def dumps(value: Any, *, sort_keys: bool = False) -> str:
    """``value`` as one line of JSON (numpy values as Python values, non-finite floats
    kept as ``NaN``/``Infinity``; the order of keys kept unless ``sort_keys``).

    Parameters
    ----------
    value : Any
        A JSON-able value (numpy scalars and arrays allowed).
    sort_keys : bool
        Sort the keys of every mapping.
    """
    return json.dumps(value, sort_keys=sort_keys, default=_default, allow_nan=True)


def plain(value: Any) -> Any:
    """``value`` as the store reads it back (tuples become lists, numpy values Python
    values); applied to every value :func:`run_tasks` returns."""
    return json.loads(dumps(value))


def task_key(inputs: Any) -> str:
    """The store key of a task: SHA-256 of its inputs and the code fingerprint.

    Parameters
    ----------
    inputs : JSON-able
        Everything the task's result depends on besides the code (plain data).

    Returns
    -------
    str
        64 hex digits.
    """
    blob = dumps({"inputs": inputs, "code": _provenance.code_fingerprint()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _lock(fh) -> None:
    """An exclusive lock on the open file ``fh`` until it is closed (POSIX ``flock``;
    nothing where ``fcntl`` does not exist)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: appends of one process at a time
        return
    fcntl.flock(fh.fileno(), fcntl.LOCK_EX)


class RowStore:
    """The append-only JSON-lines file of finished tasks (module docstring).

    Parameters
    ----------
    path : str or Path
        The file (created with its directory on the first append).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def entries(self) -> list[dict[str, Any]]:
        """Every complete line as ``{"key", "code", "value"}``, in file order."""
        out: list[dict[str, Any]] = []
        if not self.path.is_file():
            return out
        with self.path.open(encoding="utf-8") as fh:
            for line in fh:
                if not line.endswith("\n"):
                    break  # cut short by a kill: its task is computed again
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(row, dict) and isinstance(row.get("key"), str) and "value" in row:
                    out.append(row)
        return out

    def rows(self) -> dict[str, Any]:
        """``{key: value}`` of every complete line (a later line of a key wins)."""
        return {row["key"]: row["value"] for row in self.entries()}

    def append(self, key: str, value: Any) -> None:
        """Append one finished task and force it to disk (``fsync``).

        Parameters
        ----------
        key : str
            The task's key (:func:`task_key` of its inputs).
        value : Any
            Its JSON-able result.
        """
        ensure_dir(self.path.parent)
        line = dumps({"key": key, "code": _provenance.code_fingerprint(), "value": value})
        with self.path.open("a", encoding="utf-8") as fh:
            # processes that append to one store (report stages run side by side) take
            # turns: a row is never interleaved with another
            _lock(fh)
            if self.path.stat().st_size:
                with self.path.open("rb") as tail:
                    tail.seek(-1, os.SEEK_END)
                    if tail.read(1) != b"\n":  # a line cut short: ended, so it stays apart
                        line = "\n" + line
            fh.write(line + "\n")
            fh.flush()
            os.fsync(fh.fileno())


@dataclass
class BatchResult:
    """What :func:`run_tasks` did.

    Attributes
    ----------
    values : list
        One value per task, in task order (as read back from the store, :func:`plain`).
    keys : list of str
        The tasks' store keys.
    computed : list of int
        Indices of the tasks computed by this call.
    reused : list of int
        Indices of the tasks found in the store.
    wall_time_s : float
        Wall-clock time of this call [s].
    executor : str
        Description of the executor.
    """

    values: list[Any]
    keys: list[str]
    computed: list[int] = field(default_factory=list)
    reused: list[int] = field(default_factory=list)
    wall_time_s: float = 0.0
    executor: str = ""


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    inputs: Iterable[Any],
    *,
    store: RowStore | str | Path | None = None,
    executor: Executor | None = None,
    on_failure: OnFailure | None = None,
    progress: str | None = None,
    on_result: Callable[[int, Any], None] | None = None,
    on_reused: Callable[[int, Any], None] | None = None,
    resume: bool = True,
    reuse: Callable[[int, Any], bool] | None = None,
) -> BatchResult:
    """Compute ``fn(task)`` for every task not already in the store, storing each as it
    finishes.

    Parameters
    ----------
    fn : callable
        A picklable (module-level) function of one task.
    tasks : sequence
        The tasks (picklable), sent to the executor.
    inputs : iterable
        The inputs of each task (plain data) that, with the code fingerprint, make its
        key (:func:`task_key`); the same length as ``tasks``.
    store : RowStore or path, optional
        Where finished tasks are appended (``None``: nothing stored, nothing resumed).
    executor : Executor, optional
        Where tasks run (default: this process).
    on_failure : callable, optional
        ``on_failure(task, message)``: the value of a task whose execution failed (a dead
        worker); default: raise :class:`~fahv_analysis.batch.executors.TaskFailed`.
    progress : str, optional
        Label of a progress bar on stderr (``None``: no bar).
    on_result : callable, optional
        ``on_result(index, value)`` after each task is stored (an exception here stops
        the batch; finished tasks are kept).
    on_reused : callable, optional
        ``on_reused(index, value)`` for each task found in the store, before any is
        computed.
    resume : bool
        Reuse rows of the store (``False``: compute every task again, appending).
    reuse : callable, optional
        ``reuse(index, value) -> bool``: whether the stored value of task ``index`` may be
        reused (e.g. its files still exist); default every stored value.

    Returns
    -------
    BatchResult
    """
    t0 = time.perf_counter()
    keys = [task_key(x) for x in inputs]
    if len(keys) != len(tasks):
        raise ValueError(f"{len(tasks)} tasks but {len(keys)} inputs")
    if store is not None and not isinstance(store, RowStore):
        store = RowStore(store)
    executor = SerialExecutor() if executor is None else executor
    found = store.rows() if (store is not None and resume) else {}
    values: list[Any] = [None] * len(tasks)
    done = [False] * len(tasks)
    reused: list[int] = []
    for i, key in enumerate(keys):
        if key in found and (reuse is None or reuse(i, found[key])):
            values[i] = found[key]
            done[i] = True
            reused.append(i)
    if on_reused is not None:
        for i in reused:
            on_reused(i, values[i])
    todo = [i for i in range(len(tasks)) if not done[i]]
    computed: list[int] = []
    pending = [(i, tasks[i]) for i in todo]
    failed = None
    if on_failure is not None:

        def failed(pair: tuple[int, Any], message: str) -> Any:
            return on_failure(pair[1], message)

    with track(progress, len(tasks), initial=len(reused)) as bar:
        for (i, _), value in executor.map_unordered(partial(_apply, fn), pending, failed):
            value = plain(value)
            if store is not None:
                store.append(keys[i], value)
            values[i] = value
            computed.append(i)
            bar.update(1)
            if on_result is not None:
                on_result(i, value)
    return BatchResult(
        values, keys, computed, reused, time.perf_counter() - t0, executor.describe()
    )


def _apply(fn: Callable[[Any], Any], pair: tuple[int, Any]) -> Any:
    """``fn`` of the task of an ``(index, task)`` pair (run where the executor runs it)."""
    return fn(pair[1])
