"""Telling a Ctrl-C or SIGTERM delivered to heli2dof from an exception a user's code raises.

A user's controller module or object may raise anything, ``KeyboardInterrupt``,
``SystemExit`` and ``GeneratorExit`` included; only a signal the operating system delivered
to this process may end a heli2dof command (exit 130 or 143). The handlers installed by
:func:`handling_signals` record the signal before they raise, so :func:`from_user` can tell
the two apart: a ``KeyboardInterrupt`` raised while no signal was recorded came from the
user's code and is treated as that code's failure.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import threading

#: The number of the signal delivered to this process since :func:`handling_signals` started, or None.
_delivered: int | None = None
_depth = 0


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (the folders are left as described), exit status 143."""


def _handler(signum, frame):
    global _delivered
    _delivered = signum
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


@contextlib.contextmanager
def handling_signals():
    """Install the recording SIGINT and SIGTERM handlers for the duration (main thread only;
    nested uses keep the outer handlers)."""
    global _delivered, _depth
    if threading.current_thread() is not threading.main_thread() or _depth:
        _depth += 1
        try:
            yield
        finally:
            _depth -= 1
        return
    _delivered = None
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    sys.unraisablehook = functools.partial(_unraisable, hook)
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        sys.unraisablehook = hook
        for s, h in previous.items():
            signal.signal(s, h)


def _unraisable(hook, unraisable) -> None:
    """``sys.unraisablehook`` while the handlers are installed: the handler's own exception, swallowed
    in a C callback (ctypes prints it as "Exception ignored ..." with a traceback), is dropped
    silently, since :func:`raise_if_delivered` raises it again; anything else goes to ``hook``."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and _delivered is not None:
        return
    hook(unraisable)


def delivered() -> int | None:
    """The signal delivered since the handlers were installed, or None."""
    return _delivered


def raise_if_delivered() -> None:
    """Raise the delivered signal's exception again (``KeyboardInterrupt``, :class:`Terminated`) while
    the handlers are installed; nothing otherwise.

    For the loops' checkpoints between compiled calls: a signal that arrives while a C library calls
    back into Python (llvmlite's object cache does, through ctypes, when numba loads a kernel) has its
    exception swallowed there, and the run would go on to its end as if it had not been sent."""
    if _depth and _delivered is not None:
        raise Terminated() if _delivered == signal.SIGTERM else KeyboardInterrupt()


def from_user(exc: BaseException) -> bool:
    """Is ``exc``, raised inside a user's code, that code's failure (True) rather than a real
    Ctrl-C or SIGTERM delivered to heli2dof (False, to be re-raised)?"""
    return not (isinstance(exc, KeyboardInterrupt) and _delivered is not None)


def last_frame(exc: BaseException) -> str:
    """``file:line in function`` of the innermost frame of ``exc``'s traceback ('' without one)."""
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    f = frames[-1]
    return f"{f.filename}:{f.lineno} in {f.name}"


def format_user_error(exc: BaseException) -> tuple[str, str]:
    """``(one line: type, message and last frame, the full traceback text)`` of a user's exception."""
    import traceback

    from .errors import exception_text

    where = last_frame(exc)
    text = exception_text(exc)
    return text + (f" ({where})" if where else ""), "".join(traceback.format_exception(exc))
