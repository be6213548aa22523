"""Ctrl-C and SIGTERM/SIGHUP held back while code that must not be interrupted runs.

Python raises ``KeyboardInterrupt`` (or what a handler raises) between any two bytecodes.
Inside some libraries that is worse than late: HDF5 swallows it in a destructor and the
export "succeeds" (:mod:`gpm_fields.io.guard`); an extension module interrupted while it
initialises (VTK's, which import their dependencies from C) turns it into an
``ImportError`` or crashes the interpreter. :func:`deferred_signals` records such signals
while a block runs and runs the first one's own handler once the block is left, from plain
Python code, where its exception propagates as usual.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

#: The signals whose Python handlers are deferred.
DEFERRED_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


@contextlib.contextmanager
def deferred_signals(pending: list[tuple[int, object]] | None = None) -> Iterator[list[tuple[int, object]]]:
    """Hold SIGINT (and SIGTERM, SIGHUP where Python handles them) while the block runs,
    recording them in ``pending`` (a new list if None; yielded, so the block can look);
    on leaving, restore the handlers and run the first recorded signal's own handler (for
    SIGINT: ``KeyboardInterrupt``).

    Signals whose disposition is the OS default or ignore are left alone (the default
    action of SIGTERM ends the process without running Python code, so there is nothing to
    lose). Outside the main thread, where Python cannot set handlers, the block runs
    undeferred.
    """
    pending = [] if pending is None else pending
    originals: dict[int, Callable] = {}
    if threading.current_thread() is threading.main_thread():
        for number in DEFERRED_SIGNALS:
            handler = signal.getsignal(number)
            if callable(handler):
                originals[number] = handler
                signal.signal(number, lambda signum, frame: pending.append((signum, frame)))
    try:
        yield pending
    finally:
        for number, handler in originals.items():
            signal.signal(number, handler)
        if pending:
            signum, frame = pending[0]
            pending.clear()
            originals[signum](signum, frame)
