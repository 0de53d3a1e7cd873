"""Ctrl-C and SIGTERM stop the long-running commands cleanly (a summary, exit code 130).

A shell without job control starts background jobs with SIGINT ignored; ``stop_on_signals``
restores the default Ctrl-C behaviour and makes SIGTERM behave the same, for the duration of the
command (main thread only; elsewhere it does nothing).
"""

from __future__ import annotations

import contextlib
import signal
import threading


def _raise(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def stop_on_signals():
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}
    for sig, handler in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, _raise)):
        try:
            old[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):  # pragma: no cover
            pass
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
