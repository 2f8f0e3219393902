"""SIGINT and SIGTERM as KeyboardInterrupt, so that long work stops cleanly however it is stopped."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["stop_signals_interrupt"]


@contextlib.contextmanager
def stop_signals_interrupt() -> Iterator[None]:
    """Inside the block, SIGINT and SIGTERM raise KeyboardInterrupt (as Ctrl-C does), also for background jobs.

    A shell starts background jobs with SIGINT ignored, and Python then never raises
    KeyboardInterrupt; schedulers stop jobs with SIGTERM. So training saves its final model, and
    ``run``/``evaluate`` write the episodes that finished, whichever signal stops them. Only in the main
    thread (signal handlers need it); elsewhere the block runs unchanged. The previous handlers are
    restored on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
