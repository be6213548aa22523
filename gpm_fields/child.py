"""Work in forked child processes (gmsh, frame workers, effects beside the run), with the
result or the exception back through a pipe.

Three things run in children: gmsh (so Ctrl-C and other signals stay with Python: gmsh's
C code cannot delay or swallow them), the render effect's frame workers (one OpenGL
renderer each, on the machine's cores) and effects that write only their own files
(``plots``), which run beside the rest of a run.

A forked child starts at once with everything its parent has imported (a spawned one
spends ~1 s of CPU re-importing numpy, VTK and matplotlib), and shares the parent's memory
copy-on-write. :func:`become_child` makes it safe to leave behind: it dies with its parent
(Linux ``PR_SET_PDEATHSIG``), ignores Ctrl-C (the parent handles it and kills its
children), takes SIGTERM/SIGHUP with their default action (the parent's handlers raise
only once Python runs again, and unwinding a child helps nobody) unless the command was
started with them ignored (``nohup``: then they stay ignored), and leaves with
``os._exit``: multiprocessing's exit path flushes ``sys.stdout``/``sys.stderr``, whose
locks another thread of the parent may have held at the fork.
"""

from __future__ import annotations

import contextlib
import gc
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from .errors import GpmError
from .signals import in_child


class ChildDied(GpmError):
    """A child process ended without sending its result (killed, or crashed in C code)."""

    def __init__(self, name: str, exitcode: int | None):
        super().__init__(f"{name} ended without a result (exit code {exitcode})")
        self.name, self.exitcode = name, exitcode


def can_fork() -> bool:
    """True where a forked child is safe and allowed: Linux (macOS's system libraries are
    not fork-safe; Windows has no fork), outside a daemonic process (a
    ``multiprocessing.Pool`` worker may not start children)."""
    return (
        sys.platform.startswith("linux")
        and "fork" in multiprocessing.get_all_start_methods()
        and not multiprocessing.current_process().daemon
    )


@contextlib.contextmanager
def collector_paused(freeze: bool = False) -> Iterator[None]:
    """Python's cyclic garbage collector off for the block (as it was, after it), for the big
    imports a parent does once before it forks (VTK, matplotlib; pyvista too when measured): they make ~190 000
    long-lived objects and no garbage, yet set off ~390 collections, three of them full, which
    were ~0.27 s of the default run's ~2.2 s of CPU importing them (load 6–10).

    ``freeze``: then move every object into the collector's permanent generation
    (:func:`gc.freeze`, made for a parent about to fork), so that no later collection scans
    them again, here or in a forked child: else the first full one after the block took
    ~0.13 s. Only for a process that ends after its run (the command line): cyclic garbage
    that exists at that moment is never freed."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if freeze:
            gc.freeze()
        if enabled:
            gc.enable()


def become_child() -> None:
    """In a child just forked: die with the parent, Ctrl-C ignored, SIGTERM/SIGHUP default
    (or ignored, when the command was started with them ignored: ``nohup``)."""
    _die_with_parent()
    in_child()


def _die_with_parent() -> None:
    """Ask Linux to kill this process when its parent dies (prctl PR_SET_PDEATHSIG), so a
    parent killed outright (SIGKILL, or SIGTERM without a handler) leaves no child behind."""
    parent = os.getppid()
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request
        os._exit(1)


class Child:
    """``target(send, *args)`` run in a forked child (:func:`can_fork` must be true).

    ``send(payload)`` in the child hands ``payload`` to ``on_message`` in the parent (as the
    parent calls :meth:`done` or :meth:`result`); what ``target`` returns is the
    :meth:`result`, and what it raises is raised there. Use it as a context manager: leaving
    the block (an error, Ctrl-C) kills a child still running and reaps it.

    >>> with Child(lambda send, x: x * 2, 21) as child:  # doctest: +SKIP
    ...     child.result()
    42
    """

    def __init__(
        self,
        target: Callable[..., Any],
        *args: Any,
        name: str = "gpm-fields child",
        on_message: Callable[[Any], None] | None = None,
    ):
        context = multiprocessing.get_context("fork")
        self.name = name
        self._on_message = on_message or (lambda payload: None)
        self._outcome: tuple[str, Any] | None = None
        self._receiver, sender = context.Pipe(duplex=False)
        self._process = context.Process(target=_child_main, args=(sender, name, target, args), daemon=True, name=name)
        self._process.start()
        sender.close()

    def done(self, timeout: float | None = 0.0) -> bool:
        """Handle the messages that have come; True once the result (or an error) has come.
        Waits up to ``timeout`` s for it (None: until it comes)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._outcome is None:
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            if not self._receiver.poll(remaining):
                return False
            try:
                kind, payload = self._receiver.recv()
            except EOFError:
                self._process.join()
                self._outcome = ("died", self._process.exitcode)
                break
            except Exception as exc:  # noqa: BLE001 - e.g. an exception that does not unpickle here
                self._outcome = ("error", GpmError(f"{self.name}: unreadable message ({type(exc).__name__}: {exc})"))
                break
            if kind == "message":
                self._on_message(payload)
            else:
                self._outcome = (kind, payload)
        return True

    def result(self) -> Any:
        """What ``target`` returned (waiting for it); raises what it raised, or
        :class:`ChildDied` when the child ended without a word."""
        self.done(timeout=None)
        kind, payload = self._outcome
        if kind == "result":
            return payload
        if kind == "error":
            raise payload
        raise ChildDied(self.name, payload)

    def kill(self) -> None:
        """End the child now (if it still runs) and reap it."""
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._receiver.close()

    def __enter__(self) -> Child:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.kill()


def wait_any(children: list[Child], timeout: float | None = None) -> list[Child]:
    """Handle what any of ``children`` sends, waiting up to ``timeout`` s (None: for ever)
    for the first word from one of them; returns those whose result (or error) has come."""
    waiting = {child._receiver: child for child in children if child._outcome is None}
    for receiver in multiprocessing.connection.wait(list(waiting), timeout):
        waiting[receiver].done(timeout=0.0)
    return [child for child in children if child._outcome is not None]


def _child_main(sender: Any, name: str, target: Callable[..., Any], args: tuple) -> None:
    become_child()
    try:
        value = target(lambda payload: sender.send(("message", payload)), *args)
        sender.send(("result", value))
    except BaseException as error:  # noqa: BLE001 - everything goes back to the parent
        try:
            sender.send(("error", error))
        except Exception:  # an exception that does not pickle
            sender.send(("error", GpmError(f"{name} failed: {type(error).__name__}: {error}")))
    finally:
        sender.close()
        os._exit(0)
