"""Plug-in controllers behind a guard: a deadline on every call, every exception theirs.

A plug-in controller (``controller.kind = "package.module:factory"``) is code
the testbed did not write. Whatever it does, the run goes on and its results
are written: :class:`GuardedControl` wraps each plug-in controller (never the
built-in law) and is what the control paths call.

- **Deadlines.** Each ``step`` runs in the controller's own worker thread (a
  daemon, one per agent, started at the first step) and must return within
  ``controller.step_timeout_s``; the import of the module, each factory call
  and ``closed_loop`` within ``controller.design_timeout_s``
  (:func:`call_with_deadline`, a daemon thread per call). A step that misses
  its deadline is a :class:`~controllers.interface.ControllerTimeoutError`;
  while it is still running, every later tick is a
  :class:`~controllers.interface.ControllerHungError` at once (no second
  wait), and the vehicle's failsafe applies. A step that returns late frees
  the worker: the next tick calls the controller again, its late result is
  dropped. A thread cannot be killed: a hung call stays in its abandoned
  daemon thread until the process ends (a busy loop in it competes for the
  GIL, a sleep or a blocking call does not).
- **Every exception the plug-in's.** Anything raised in the worker, a
  ``SystemExit``, ``KeyboardInterrupt`` or any ``BaseException`` included,
  is caught there and comes back as a :class:`~controllers.interface.
  ControllerFaultError` (a :class:`~controllers.interface.ControllerEscapeError`
  for a BaseException that is not an Exception) with its message and
  traceback formatted in the worker: nothing of the plug-in runs in the
  caller's thread. The user's own Ctrl-C arrives in the main thread, which
  waits on a lock that a signal interrupts: it stays a KeyboardInterrupt
  (exit 130), told apart by the thread it was raised in.
- **Inputs of its own.** Each step gets a new Tick whose ``neighbours`` is a
  new dict of new samples, each vector a read-only copy: what one plug-in
  writes cannot reach another agent or the path's store. Its output is
  rebuilt of plain floats and a read-only copy in the worker
  (:func:`~controllers.interface.plain_output`): nothing it returns can
  change after it was checked.

Why threads, not a process per plug-in: the step stays an ordinary call on
the same objects (no pickling of the controller, its design context or its
ticks; a plug-in may keep any state), and a handover costs a few
microseconds (docs/controllers.md gives the figure measured with
benchmarks/bench_mavlink.py), where a pipe round trip to a process costs
tens. What a thread cannot contain (``os._exit``, a crash of the
interpreter, a signal sent to the process) is out of reach of both but a
process.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
import weakref
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from controllers.interface import (
    ClosedLoop,
    ControllerEscapeError,
    ControllerFaultError,
    ControllerHungError,
    ControllerTimeoutError,
    ControlLimits,
    ControlOutput,
    NeighbourSample,
    References,
    Tick,
    plain_output,
)
from controllers.law import Command

__all__ = ["GuardedControl", "call_with_deadline", "fault_of"]

_T = TypeVar("_T")

#: How often an idle worker looks whether its controller is gone [s].
_IDLE_POLL_S = 0.5


def _safe_text(exc: BaseException) -> str:
    """``str(exc)`` on one line, at most 300 characters, whatever its ``__str__`` does."""
    try:
        text = str(exc)
    except BaseException:  # a plug-in's __str__ may raise anything: named by its type
        text = f"<{type(exc).__name__} whose str() raised>"
    return " ".join(text.split())[:300]


def _safe_traceback(exc: BaseException) -> str | None:
    try:
        return "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).rstrip()
    except BaseException:
        return None


def fault_of(exc: BaseException, prefix: str = "step raised ") -> ControllerFaultError:
    """The controller fault ``exc`` (raised by a plug-in) is, as ``prefix`` + ``Type: text``;
    message and traceback formatted here, in the thread it was raised in.

    The interface's own refusals (a plain ControllerFaultError of
    :func:`~controllers.interface.plain_output`) keep their message.
    """
    tb = _safe_traceback(exc)
    if type(exc) is ControllerFaultError:
        return ControllerFaultError(_safe_text(exc), tb)
    said = _safe_text(exc)
    text = f"{prefix}{type(exc).__name__}" + (f": {said}" if said else "")
    if isinstance(exc, Exception):
        return ControllerFaultError(text, tb)
    return ControllerEscapeError(f"{text} (a BaseException of the plug-in: counted as its "
                                 "fault, not as the user's signal)", tb)


def call_with_deadline(fn: Callable[[], _T], timeout_s: float, what: str,
                       passthrough: tuple[type[Exception], ...] = ()) -> _T:
    """``fn()`` in a daemon thread of its own; its result within ``timeout_s`` [s].

    ``passthrough``: exceptions of the testbed's own (a one-line error whose
    message is plain text) raised in the caller's thread as they are.

    Raises
    ------
    ControllerTimeoutError
        ``fn`` did not return in time (it goes on in its abandoned thread).
    ControllerFaultError
        ``fn`` raised: :func:`fault_of` of what it raised (a ControllerEscapeError
        for a BaseException).
    """
    box: list[tuple[bool, Any]] = []

    def run() -> None:
        try:
            box.append((True, fn()))
        except BaseException as exc:  # the plug-in's, whatever it is (module docstring)
            plain = isinstance(exc, passthrough) and all(isinstance(a, str) for a in exc.args)
            box.append((False, exc if plain else fault_of(exc, f"{what} raised ")))

    thread = threading.Thread(target=run, name=f"xrae plug-in {what}", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if not box:
        raise ControllerTimeoutError(f"{what} did not return within {timeout_s:g} s "
                                     "(controller.design_timeout_s)")
    ok, value = box[0]
    if ok:
        return value
    raise value


class _Worker:
    """The daemon thread that runs one controller's steps, one call at a time."""

    def __init__(self, owner: object, name: str) -> None:
        self._go = threading.Lock()
        self._done = threading.Lock()
        self._go.acquire()
        self._done.acquire()
        self._job: tuple[Callable[..., Any], tuple[Any, ...]] | None = None
        self._result: tuple[bool, Any] = (False, None)
        self._busy_t_s: float | None = None  # tick time of a call still running
        self._busy_since = 0.0
        owner_ref = weakref.ref(owner)
        threading.Thread(target=self._serve, args=(owner_ref,), name=name,
                         daemon=True).start()

    def _serve(self, owner_ref: weakref.ref[object]) -> None:
        while True:
            if not self._go.acquire(timeout=_IDLE_POLL_S):
                if owner_ref() is None:  # the controller is gone: so is its thread
                    return
                continue
            job = self._job
            self._job = None
            if job is not None:
                fn, args = job
                del job
                self._result = _run_step(fn, args)
                del fn, args
            self._done.release()

    def call(self, fn: Callable[..., Any], args: tuple[Any, ...], t_s: float,
             timeout_s: float) -> Any:
        """``fn(*args)`` in the worker, its result within ``timeout_s`` [s] (module docstring)."""
        if self._busy_t_s is not None:
            if not self._done.acquire(blocking=False):
                raise ControllerHungError(
                    f"not called: its step of t = {self._busy_t_s:.3f} s is still running "
                    f"({time.monotonic() - self._busy_since:.3g} s of wall time; "
                    f"controller.step_timeout_s = {timeout_s:g} s)")
            self._busy_t_s = None  # the late step returned: its result is dropped
        self._job = (fn, args)
        self._busy_t_s, self._busy_since = t_s, time.monotonic()
        self._go.release()
        if not self._done.acquire(timeout=timeout_s):
            raise ControllerTimeoutError(f"step did not return within controller."
                                         f"step_timeout_s = {timeout_s:g} s")
        self._busy_t_s = None
        ok, value = self._result
        self._result = (False, None)
        if ok:
            return value
        raise value


def _run_step(fn: Callable[..., Any], args: tuple[Any, ...]) -> tuple[bool, Any]:
    try:
        return True, fn(*args)
    except BaseException as exc:  # the plug-in's, whatever it is (module docstring)
        return False, fault_of(exc)


def _step_plugin(plugin: Any, tick: Tick, shared_size: int) -> ControlOutput:
    """The plug-in's step on its own tick, its output rebuilt of plain values (worker side)."""
    out = plain_output(plugin.step(tick), shared_size)
    detail = out.detail
    if detail is not None:
        detail = _plain_command(detail) if type(detail) is Command else None
    return ControlOutput(out.command, out.shared, detail)


def _plain_command(c: Command) -> Command:
    """A built-in law's :class:`~controllers.law.Command` a plug-in returned, of plain values
    (the record reads it)."""
    def ids(v: Any) -> tuple[int, ...]:
        return tuple(int(i) for i in v)

    return Command(float(c.elevator_rad), float(c.throttle), float(c.aileron_rad),
                   float(c.rudder_rad), float(c.elevator_unsaturated_rad),
                   float(c.throttle_unsaturated), bool(c.elevator_saturated),
                   bool(c.throttle_saturated), bool(c.aileron_saturated),
                   bool(c.rudder_saturated), ids(c.neighbours_used), ids(c.neighbours_held),
                   ids(c.neighbours_dropped))


def _own_tick(tick: Tick) -> Tick:
    """A Tick of the agent's own: a new dict of new samples, each vector a read-only copy."""
    mine: dict[int, NeighbourSample] = {}
    for j, s in tick.neighbours.items():
        v = np.array(s.vector, dtype=float)
        v.flags.writeable = False
        mine[j] = NeighbourSample(s.stamp_s, v)
    return Tick(tick.t_s, tick.own, mine, tick.references, tick.slot)


class GuardedControl:
    """A plug-in controller behind the guard (module docstring); an AgentControl itself.

    Built by :func:`xrae_jsbsim.sim.laws.plugin_laws` from what the factory
    returned, after :func:`~controllers.interface.check_controller`: its
    attributes are plain copies taken then, never read from the plug-in again.

    Parameters
    ----------
    plugin
        The plug-in's controller object.
    name
        ``controller.kind``, for messages.
    step_timeout_s, design_timeout_s
        Deadlines of a step and of ``closed_loop`` [s].
    """

    def __init__(self, plugin: Any, name: str, step_timeout_s: float,
                 design_timeout_s: float) -> None:
        self.plugin = plugin
        self.name = name
        self.agent_id = int(plugin.agent_id)
        self.neighbours = tuple(int(i) for i in plugin.neighbours)
        self.shared_size = int(plugin.shared_size)
        self.tracked = frozenset(str(t) for t in plugin.tracked)
        limits = getattr(plugin, "limits", None)
        #: The plug-in's own ``limits`` when it is a ControlLimits, else None.
        self.limits = limits if type(limits) is ControlLimits else None
        #: The plug-in's own initial ``references`` (height [m], airspeed [m/s]) or None.
        self.references = _references(getattr(plugin, "references", None))
        self.step_timeout_s = float(step_timeout_s)
        self.design_timeout_s = float(design_timeout_s)
        self._has_closed_loop = callable(getattr(plugin, "closed_loop", None))
        self._closed_loop_hung = False
        self._worker: _Worker | None = None

    def step(self, tick: Tick) -> ControlOutput:
        """The plug-in's step on a tick of its own, in its worker, within the deadline.

        Raises
        ------
        ControllerFaultError
            Whatever the plug-in raised or returned wrong; a ControllerTimeoutError
            or ControllerHungError (module docstring).
        """
        worker = self._worker
        if worker is None:
            worker = self._worker = _Worker(self, f"xrae plug-in agent {self.agent_id}")
        out: ControlOutput = worker.call(_step_plugin, (self.plugin, _own_tick(tick),
                                                        self.shared_size),
                                         tick.t_s, self.step_timeout_s)
        return out

    def closed_loop(self, lost_links: tuple[tuple[int, int], ...]) -> ClosedLoop | None:
        """The plug-in's ``closed_loop`` if it has one (within the design deadline), else None.

        Raises
        ------
        ControllerFaultError
            It raised, missed the deadline or returned something other than a
            ClosedLoop or None.
        """
        if not self._has_closed_loop:
            return None
        if self._closed_loop_hung:  # a closed_loop that never returned: one wait, not one a call
            raise ControllerHungError("closed_loop did not return within controller."
                                      f"design_timeout_s = {self.design_timeout_s:g} s before")
        links = tuple((int(a), int(b)) for a, b in lost_links)
        try:
            out = call_with_deadline(
                lambda: _plain_closed_loop(self.plugin.closed_loop(links)),
                self.design_timeout_s, "closed_loop")
        except ControllerTimeoutError:
            self._closed_loop_hung = True
            raise
        return out


def _plain_closed_loop(out: object) -> ClosedLoop | None:
    """A ClosedLoop of plain values (a copy of A) or None, else ControllerFaultError."""
    if out is None:
        return None
    if not isinstance(out, ClosedLoop):
        raise ControllerFaultError(f"closed_loop returned {type(out).__name__}, not a "
                                   "ClosedLoop or None")
    return ClosedLoop(np.array(out.A, dtype=float), None if out.dt_s is None
                      else float(out.dt_s))


def _references(value: object) -> References | None:
    """``value`` as References when it is two finite numbers, else None."""
    if not isinstance(value, tuple) or len(value) != 2:
        return None
    try:
        h, v = float(value[0]), float(value[1])
    except (TypeError, ValueError):
        return None
    return References(h, v) if math.isfinite(h) and math.isfinite(v) else None
