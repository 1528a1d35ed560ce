"""A loaded policy's code run with a wall-clock deadline (issue 22): a policy that never
answers must not stall the physics loop that steps the other plants.

`DeadlineRunner` is one flying policy instance's worker: each call (``what``: "build", the
factory making the instance, or "act", one control tick's action) is handed to its own daemon
thread and waited for at most that kind's deadline. A late call raises `PolicyTimeout` in the
caller (the pilot faults that plant to a hold, as for a policy that raises, sim/envs/pilot.py)
and the worker is abandoned: a Python thread cannot be killed, so

- a pure-Python loop (``while True: pass``) is stopped by an asynchronous `PolicyTimeout`
  raised in its thread (`PyThreadState_SetAsyncExc`, taken at its next bytecode), which gives
  the GIL back: until then it holds the GIL in 5 ms slices (`sys.getswitchinterval`) and the
  loop runs at roughly half speed for the deadline's length;
- a thread blocked in C (a sleep, a lock, I/O) holds no GIL and costs nothing but itself; it
  takes the exception when it returns, and ends;
- a policy that catches the exception and goes on spinning keeps its slice of the GIL: the
  loop runs on, slower, until the process restarts.

At most one call per runner is outstanding (its pilot stops calling after the fault), and a
process holds at most `MAX_ABANDONED` abandoned workers still alive: beyond that no policy is
loaded or flown (`at_limit`; the reason says to restart the physics process). An idle worker
ends after `IDLE_S` and the next call starts another, so pilots dropped by a reset or compare
off leave no thread behind.
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Callable
from typing import Any

ACT_DEADLINE_S = 0.5
"""Wall seconds one control tick's policy call may take (a network's inference is ~0.1 ms;
the margin is for a loaded machine's scheduling, and it is how long the loop can stall once)."""
BUILD_DEADLINE_S = 5.0
"""Wall seconds for importing a module policy and building or first asking an instance (a
module that imports torch takes seconds)."""
MAX_ABANDONED = 4
"""Abandoned policy threads a process tolerates alive before it refuses to load or fly one."""
IDLE_S = 1.0
"""An idle worker ends after this many seconds without a call."""

_abandoned: list[threading.Thread] = []
_abandoned_lock = threading.Lock()


class PolicyTimeout(RuntimeError):
    """A policy's call did not return within its deadline."""


def abandoned() -> int:
    """Abandoned policy threads still alive in this process."""
    with _abandoned_lock:
        _abandoned[:] = [t for t in _abandoned if t.is_alive()]
        return len(_abandoned)


def at_limit() -> str | None:
    """Why no policy may be loaded or flown now (`MAX_ABANDONED` reached), or None."""
    n = abandoned()
    if n < MAX_ABANDONED:
        return None
    return (
        f"policy: {n} earlier policy calls never returned (their threads are stuck); restart "
        "the physics process to fly a policy again"
    )


def _interrupt(thread: threading.Thread) -> None:
    """Raise `PolicyTimeout` in `thread` at its next bytecode (a C call it is in finishes
    first)."""
    if thread.ident is not None:
        ctypes.pythonapi.PyThreadState_SetAsyncExc(
            ctypes.c_ulong(thread.ident), ctypes.py_object(PolicyTimeout)
        )


class DeadlineRunner:
    """Calls ``fn(arg)`` on a worker thread, each within its kind's deadline (module doc)."""

    def __init__(self, act_s: float | None = None, build_s: float | None = None) -> None:
        """Deadlines in wall seconds; None: the module's (`ACT_DEADLINE_S`, `BUILD_DEADLINE_S`,
        read now)."""
        self.deadlines = {
            "act": ACT_DEADLINE_S if act_s is None else act_s,
            "build": BUILD_DEADLINE_S if build_s is None else build_s,
        }
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._job: tuple[Callable[[Any], Any], Any, list, threading.Event] | None = None
        self._thread: threading.Thread | None = None  # the worker, while it runs
        self.stuck: threading.Thread | None = None  # the worker abandoned in a call

    def __call__(self, fn: Callable[[Any], Any], arg: Any, what: str = "act") -> Any:
        """``fn(arg)``'s value; what it raised (a BaseException that is no Exception as a
        RuntimeError, so a policy's SystemExit never ends the loop); `PolicyTimeout` if late."""
        if self.stuck is not None:
            raise PolicyTimeout("an earlier call of this policy has not returned")
        deadline = self.deadlines[what]
        box: list = []
        done = threading.Event()
        with self._lock:
            self._job = (fn, arg, box, done)
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name="policy-call", daemon=True)
                self._thread.start()
            else:
                self._wake.notify()
        if not done.wait(deadline):
            with self._lock:
                thread, self._thread, self._job = self._thread, None, None
            self.stuck = thread
            if thread is not None:
                with _abandoned_lock:
                    _abandoned.append(thread)
                _interrupt(thread)
            raise PolicyTimeout(f"the policy did not answer within {deadline:g} s ({what})")
        ok, value = box[0]
        if ok:
            return value
        if isinstance(value, Exception):
            raise value
        raise RuntimeError(f"{type(value).__name__}: {value}")

    def _work(self) -> None:
        me = threading.current_thread()
        try:
            while True:
                with self._lock:
                    if self._job is None and self._thread is me:
                        self._wake.wait(IDLE_S)
                    if self._job is None or self._thread is not me:
                        if self._thread is me:
                            self._thread = None  # idle: the next call starts a worker
                        return
                    fn, arg, box, done = self._job
                    self._job = None
                try:
                    box.append((True, fn(arg)))
                except BaseException as exc:  # the caller re-raises it (or ignores: abandoned)
                    box.append((False, exc))
                done.set()
                if self.stuck is me:
                    return
        except BaseException:  # the abandoned worker's PolicyTimeout landed outside the call
            return
