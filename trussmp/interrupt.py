"""Ctrl-C always ends a command: SIGINT raises ``KeyboardInterrupt`` and arms a safety stop.

A ``KeyboardInterrupt`` raised while the interpreter runs a finaliser or a callback from compiled
code is printed as "Exception ignored" and lost, so the command would go on (seen once in a
loaded test run: one SIGINT, a colony run that did not stop within 60 s). The first SIGINT therefore
also starts a timer: if the process is still alive :data:`GRACE_S` seconds later, it writes the
usual one line and exits 130 at once. An exception after a SIGINT that is what the interrupt became (an
ImportError, or one with a KeyboardInterrupt among its causes) is reported as the interruption
(:func:`interrupted`). The normal path (the exception unwinds, temporary outputs are
removed, ``main`` returns 130) takes well under that. No heavy imports here: ``__main__`` installs it
before the command line module is imported.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any

#: seconds a lost interrupt may take before the process exits anyway (a safety stop, not a budget)
GRACE_S = 10.0
_armed = False


def _force_exit() -> None:
    try:
        sys.stderr.write("trussmp: interrupted\n")
        sys.stderr.flush()
    finally:
        os._exit(130)


def _on_sigint(signum: int, frame: Any) -> None:
    global _armed
    if not _armed:
        _armed = True
        timer = threading.Timer(GRACE_S, _force_exit)
        timer.daemon = True
        timer.start()
    raise KeyboardInterrupt


def interrupted(exc: BaseException) -> bool:
    """``exc`` is what a SIGINT became: one came, and ``exc`` is an ImportError (a compiled import turns the
    KeyboardInterrupt it was in into one) or has a KeyboardInterrupt in its chain of causes."""
    if not _armed:
        return False
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, (KeyboardInterrupt, ImportError)):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def install() -> Any:
    """Take over SIGINT if Python's default handler has it (an ignored SIGINT stays ignored); returns the
    handler to put back with :func:`restore`, or None when nothing was changed."""
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return None
    signal.signal(signal.SIGINT, _on_sigint)
    return signal.default_int_handler


def restore(previous: Any) -> None:
    global _armed
    if previous is not None:
        signal.signal(signal.SIGINT, previous)
        _armed = False
