"""A minimal progress bar on stderr for long simulations (no dependency)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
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
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.delay = delay
        self.width = width
        self.start = time.perf_counter()
        self.drawn = False

    def __call__(self, t: float, duration: float) -> None:
        if not self.enabled or time.perf_counter() - self.start < self.delay:
            return
        frac = min(1.0, t / duration) if duration > 0 else 1.0
        draw(self, frac, f"t = {t:.1f}/{duration:g} s")

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()


def draw(bar, frac: float, suffix: str) -> None:
    """Redraw ``bar`` (with ``stream``, ``label``, ``width``) at ``frac`` with ``suffix``; marks it drawn."""
    n = int(round(frac * bar.width))
    bar.stream.write(f"\r{bar.label} [{'#' * n}{'.' * (bar.width - n)}] {100 * frac:3.0f}% {suffix}")
    bar.stream.flush()
    bar.drawn = True
