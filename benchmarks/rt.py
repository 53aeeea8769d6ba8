"""The settings of a real-time control loop, for the timing children of the benchmarks.

A planner on a robot runs in a thread of real-time priority pinned to a core, with its memory
locked: no other process of the machine preempts it, and no page of it is paged out or
faulted in lazily. ``--realtime`` of ``bench_mpc.py`` and ``bench_mpc_random.py`` has each
timing child do the same before it builds its planner (:func:`enter`), so that their step
times measure the planner and not the other processes of this shared machine:

* ``SCHED_FIFO`` at priority :data:`PRIORITY` (``os.sched_setscheduler``): the thread runs
  until it blocks; Linux's real-time throttling (``/proc/sys/kernel/sched_rt_runtime_us``,
  950 ms per s by default) still leaves the other tasks of its core 5 % of it;
* pinned to the machine's last core (``os.sched_setaffinity``);
* ``mlockall(MCL_CURRENT | MCL_FUTURE)`` (libc through ctypes) after raising
  ``RLIMIT_MEMLOCK``.

A real-time loop sleeps for the rest of its control period; the benchmarks run the steps back
to back, and the kernel's throttling would then stop the thread for the last 50 ms of every
second, inside a step or its idle work. So a timing child of ``--realtime`` sleeps after each
step and its idle work for :data:`REST_FRACTION` of their wall time (``bench_mpc_random.
timed_step``): the thread never uses 95 % of a second, and the runs take 10 % longer.

What it cannot remove: the interrupts served on that core and the time the hypervisor of a
virtual machine gives the core to another guest (``cpu_canary.py``). Each setting that the
system refuses (no privilege, no libc) is left out and named in the returned record, which the
benchmarks write into their JSON: a run is never labelled real-time when it was not.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import resource
import time

#: ``SCHED_FIFO`` priority of the timing children (1-99; 50, the default of ros2_control's
#: control thread, below the kernel's own real-time threads such as the watchdogs at 99).
PRIORITY = 50
#: Set in the environment of the timing children by ``--realtime`` (the parent's flag).
ENV = "CENTAURO_BENCH_REALTIME"
_MCL_CURRENT, _MCL_FUTURE = 1, 2
#: Sleep after each timed step and its idle work, as a fraction of their wall time (> 5 %:
#: under the real-time throttling's share, see the module docstring).
REST_FRACTION = 0.1


def rest(t0: float) -> None:
    """Sleep :data:`REST_FRACTION` of the wall time since ``t0`` (``time.perf_counter``): the
    rest of a control period, shortened, after a timed step and its idle work."""
    time.sleep(REST_FRACTION * (time.perf_counter() - t0))


#: Set in the environment of the timing children by ``--paced [LEAD]`` of
#: ``bench_mpc_random.py``: the lead (s) of the second prefetch call, "0" for none.
PACED_ENV = "CENTAURO_BENCH_PACED"


def paced() -> float | None:
    """In a timing child of ``--paced``: the lead (s) of the second prefetch call before the
    next period (0: none); None: the steps run back to back."""
    got = os.environ.get(PACED_ENV)
    return None if not got else float(got)


def sleep_until(t: float) -> None:
    """Sleep until ``time.perf_counter()`` reaches ``t`` (no sleep if it has)."""
    time.sleep(max(0.0, t - time.perf_counter()))


def wanted() -> bool:
    """True in a child whose parent was given ``--realtime``."""
    return os.environ.get(ENV) == "1"


def enter() -> dict:
    """Make this process a real-time loop as far as the system allows; returns what was
    applied: ``policy`` ("SCHED_FIFO" or the error), ``priority``, ``cpu`` (the core pinned
    to, or the error), ``mlockall`` (True or the error)."""
    out: dict = {}
    try:
        cpu = max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        out["cpu"] = cpu
    except OSError as exc:
        out["cpu"] = f"not pinned: {exc}"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
        out["policy"], out["priority"] = "SCHED_FIFO", PRIORITY
    except (OSError, AttributeError) as exc:
        out["policy"] = f"not real-time: {exc}"
    out["mlockall"] = _lock_memory()
    return out


def _lock_memory() -> bool | str:
    """``mlockall`` of the current and future pages (True), or why not."""
    try:
        inf = resource.RLIM_INFINITY
        resource.setrlimit(resource.RLIMIT_MEMLOCK, (inf, inf))
    except (OSError, ValueError) as exc:
        return f"RLIMIT_MEMLOCK not raised: {exc}"
    name = ctypes.util.find_library("c")
    if name is None:
        return "no libc found"
    libc = ctypes.CDLL(name, use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        return f"mlockall failed: {os.strerror(ctypes.get_errno())}"
    return True
