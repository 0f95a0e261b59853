"""A bounded DDS teardown: a process whose work is done exits with its own status even when Fast DDS's
participant deletion spins.

What was seen here (fresh-clone test runs, and 2 of 19 short Sec. 7.1 runs in a loop at load 8-13): a
graph node whose work was done (its stats written, its last messages acknowledged) never exited, burning
a whole core (36 s of CPU in 47 s) until the supervisor killed it 30 s after the end of the run
("did not exit within 30 s of the end of the run", exit 4). ``py-spy`` and ``gdb`` of the stuck node
(a torque controller): its main thread in ``rclpy Node.destroy_node`` → ``rcl_node_fini`` →
``rmw_fastrtps_shared_cpp::destroy_participant`` → ``DomainParticipant::set_listener``, polling the clock,
with the GIL held; two Fast DDS threads (a remote participant's dispose, and a lease expiry: the other
processes of the graph leaving at the same moment) blocked on the participant's listener mutex in
``MyRTPSParticipantListener::onParticipantDiscovery`` / ``onReaderDiscovery``. That is eProsima/Fast-DDS
issue #6513 (Fast DDS 2.14, the Jazzy wheels' ``libfastrtps.so.2.14``): ``set_listener(nullptr)``, called
with its infinite default timeout while deleting the participant, waits for in-flight listener callbacks
on a condition variable whose deadline overflows, so it polls, re-taking the mutex the callback needs to
finish: the deletion lasts as long as the callback starves (tens of seconds).

Nothing in the process can act on it from Python: the stuck call holds the GIL, so no Python thread,
timer or signal handler runs. :func:`bounded_teardown` therefore arms a POSIX timer
(``timer_create(CLOCK_MONOTONIC)``, ``SIGEV_THREAD``) through ctypes whose expiry runs libc's ``puts`` (one
line naming the process and why, C ``stdout`` unbuffered) and, ``0.1 s`` later, ``_exit(status)``, each in a
thread of its own that needs no Python. The status is the one the process would have returned: its work
was complete before the teardown began (the recorder closes its bag, a node writes its stats and waits for
its acknowledgements, before). What is skipped is Fast DDS's own cleanup of that one process: the other
participants drop it at their lease duration instead of at once, and its shared-memory segment stays in
``/dev/shm`` (as after a SIGKILL). A teardown that finishes in time deletes both timers.

Linux with glibc only (``timer_create`` in libc, glibc >= 2.34, or librt); elsewhere, or if ctypes cannot
arm the timers, the teardown runs unbounded, as rclpy's does, and :func:`bounded_teardown` says so once.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import sys
from contextlib import contextmanager
from typing import Iterator, Optional

TEARDOWN_LIMIT_S = 2.0     # normal teardown takes 0.05-0.3 s here; cutting a slow one short only skips DDS cleanup
_SIGEV_THREAD = 2
_CLOCK_MONOTONIC = 1
_IONBF = 2


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [("it_interval", _Timespec), ("it_value", _Timespec)]


class _SigevThread(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("attribute", ctypes.c_void_p)]


class _SigevUn(ctypes.Union):
    _fields_ = [("pad", ctypes.c_int * 12), ("thread", _SigevThread)]


class _Sigevent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes): ``sigev_value`` (a ``union sigval``: int or pointer) first."""
    _fields_ = [("value", ctypes.c_void_p), ("signo", ctypes.c_int), ("notify", ctypes.c_int), ("un", _SigevUn)]


def _libc() -> Optional[ctypes.CDLL]:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if not hasattr(libc, "timer_create"):          # glibc < 2.34: the timers are in librt
            rt = ctypes.CDLL(ctypes.util.find_library("rt") or "librt.so.1", use_errno=True)
            libc.timer_create, libc.timer_settime, libc.timer_delete = rt.timer_create, rt.timer_settime, rt.timer_delete
        return libc
    except (OSError, AttributeError):
        return None


class _Timer:
    """One armed POSIX timer whose expiry calls ``function(arg)`` (a libc function) in a new thread."""

    def __init__(self, libc: ctypes.CDLL, function: ctypes._CFuncPtr, arg: int, after_s: float) -> None:
        self.libc = libc
        self.id = ctypes.c_void_p()
        ev = _Sigevent()
        ev.value = arg
        ev.notify = _SIGEV_THREAD
        ev.un.thread.function = ctypes.cast(function, ctypes.c_void_p).value
        if libc.timer_create(_CLOCK_MONOTONIC, ctypes.byref(ev), ctypes.byref(self.id)) != 0:
            raise OSError(ctypes.get_errno(), "timer_create")
        when = _Itimerspec()
        when.it_value.tv_sec, when.it_value.tv_nsec = int(after_s), int(round((after_s % 1.0) * 1e9))
        if libc.timer_settime(self.id, 0, ctypes.byref(when), None) != 0:
            libc.timer_delete(self.id)
            raise OSError(ctypes.get_errno(), "timer_settime")

    def delete(self) -> None:
        self.libc.timer_delete(self.id)


_KEEP: list = []     # the message buffers must outlive a timer that fires after the context's exit


@contextmanager
def bounded_teardown(status: int, who: str, limit_s: float = TEARDOWN_LIMIT_S) -> Iterator[None]:
    """Run the block (rclpy teardown: ``destroy_node``, ``rclpy.shutdown``); if it has not finished within
    ``limit_s`` [s], print one line naming ``who`` and end the process with ``status`` (module doc)."""
    libc = _libc()
    timers: list[_Timer] = []
    if libc is not None:
        line = (f"{who}: DDS teardown did not finish within {limit_s:g} s (Fast DDS participant deletion spinning, "
                f"eProsima/Fast-DDS#6513); exiting {int(status)} without it (the work was done)").encode()
        buf = ctypes.create_string_buffer(line)
        _KEEP.append(buf)
        try:
            libc.setvbuf(ctypes.c_void_p.in_dll(libc, "stdout"), None, _IONBF, 0)
            timers.append(_Timer(libc, libc.puts, ctypes.addressof(buf), limit_s))
            timers.append(_Timer(libc, libc._exit, int(status) & 0xFF, limit_s + 0.1))
        except (OSError, ValueError, AttributeError) as exc:
            for t in timers:
                t.delete()
            timers = []
            print(f"{who}: cannot bound the DDS teardown ({exc}); it runs unbounded", file=sys.stderr)
    try:
        yield
    finally:
        for t in timers:
            t.delete()


__all__ = ["bounded_teardown", "TEARDOWN_LIMIT_S"]
