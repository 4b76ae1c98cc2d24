"""The progress bars of heli2dof on stderr (no dependency): a simulation's (:class:`ProgressBar`) and a
count of runs (:class:`CountProgress`, the sweep's), both drawn by :func:`draw`, only on a terminal."""

from __future__ import annotations

import sys
import time


def on_terminal(stream) -> bool:
    """Is ``stream`` a terminal? Bars and notes are drawn only there (pipes, logs and tests stay clean)."""
    return bool(getattr(stream, "isatty", lambda: False)())


class _Bar:
    """What both bars share: the stream (drawn on only if it is a terminal), the label, the closing newline."""

    def __init__(self, label: str, stream=None, width: int = 30):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = on_terminal(self.stream)
        self.width = width
        self.start = time.perf_counter()
        self.drawn = False

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()


class ProgressBar(_Bar):
    """``bar(t, duration)``: draws once the run has taken ``delay`` s, only on a terminal.

    Parameters
    ----------
    label : str
        Shown before the bar.
    stream : file, optional
        Defaults to ``sys.stderr``; nothing is drawn unless it is a terminal.
    delay : float
        Seconds of wall time before the bar appears (short runs stay silent).
    """

    def __init__(self, label: str, stream=None, delay: float = 1.0, width: int = 30):
        super().__init__(label, stream, width)
        self.delay = delay

    def __call__(self, t: float, duration: float) -> None:
        if not self.enabled or time.perf_counter() - self.start < self.delay:
            return
        frac = min(1.0, t / duration) if duration > 0 else 1.0
        draw(self, frac, f"t = {t:.1f}/{duration:g} s")


class CountProgress(_Bar):
    """``bar(done)``: ``done / total`` runs with rate and ETA, redrawn at most every 0.2 s, only on a terminal.

    Parameters
    ----------
    total : int
        Number of runs.
    label : str
        Shown before the bar.
    stream : file, optional
        Defaults to ``sys.stderr``; nothing is drawn unless it is a terminal.
    """

    def __init__(self, total: int, label: str = "sweep", stream=None, width: int = 30):
        super().__init__(label, stream, width)
        self.total = total
        self.last = 0.0

    def __call__(self, done: int, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.2):
            return
        self.last = now
        el = now - self.start
        frac = done / self.total if self.total else 1.0
        eta = f"ETA {el / done * (self.total - done):.0f} s" if done else "ETA -"
        draw(self, frac, f"{done}/{self.total} runs, {el:.0f} s, {eta}   ")


def draw(bar, frac: float, suffix: str) -> None:
    """Redraw ``bar`` (with ``stream``, ``label``, ``width``) at ``frac`` with ``suffix``; marks it drawn."""
    n = int(round(frac * bar.width))
    bar.stream.write(f"\r{bar.label} [{'#' * n}{'.' * (bar.width - n)}] {100 * frac:3.0f}% {suffix}")
    bar.stream.flush()
    bar.drawn = True
