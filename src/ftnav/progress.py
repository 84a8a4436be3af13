"""Progress for long commands, on a terminal and off it.

On a terminal a :class:`Progress` is a tqdm bar. When standard error is not a terminal (a log
file, CI, a pipe), a bar's carriage returns are noise, so it prints plain lines instead: one when
it starts, one every ``every_fraction`` of the total or ``every_s`` seconds (whichever comes
first) with the count, the rate and an ETA, and one when it ends. :func:`stage` prints one line
for a step of a command that has no count (``"running the five paper scenarios"``).

Everything goes to standard error, so a command's standard output (tables, JSON) stays clean.

>>> import io
>>> buf = io.StringIO()
>>> with Progress(4, "runs", unit="run", stream=buf, force_lines=True) as p:
...     for _ in range(4):
...         p.update()
>>> print(buf.getvalue().splitlines()[0])
ftnav: runs: 0/4 run
>>> buf.getvalue().splitlines()[-1].startswith("ftnav: runs: 4/4 run done in ")
True
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["Progress", "stage", "format_duration"]


def format_duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min``.

    >>> format_duration(4.2), format_duration(185), format_duration(3725)
    ('4.2 s', '3 min 05 s', '1 h 02 min')
    """
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    m, s = divmod(int(round(seconds)), 60)
    if m < 60:
        return f"{m} min {s:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def stage(message: str, stream: TextIO | None = None) -> None:
    """One line ``ftnav: MESSAGE`` on standard error (a step of a long command)."""
    s = sys.stderr if stream is None else stream
    print(f"ftnav: {message}", file=s, flush=True)


class Progress:
    """A counted task's progress: a tqdm bar on a terminal, plain lines elsewhere.

    Parameters
    ----------
    total : int
        Number of units of work.
    desc : str
        What is counted, e.g. ``"batch"`` or the scenario's name.
    unit : str
        The unit's name (``"run"``, ``"step"``, ``"frame"``).
    initial : int
        Units already done (a resumed batch).
    stream : text stream, optional
        Where to write (default: standard error).
    every_fraction, every_s : float
        Off a terminal, a line at least every this fraction of ``total`` and every this many
        seconds, whichever comes first.
    force_lines : bool
        Plain lines even on a terminal (tests).
    leave : bool
        Keep the tqdm bar on screen when it closes.
    """

    def __init__(self, total: int, desc: str, *, unit: str = "it", initial: int = 0,
                 stream: TextIO | None = None, every_fraction: float = 0.1, every_s: float = 30.0,
                 force_lines: bool = False, leave: bool = True) -> None:
        self.total = max(int(total), 0)
        self.desc = desc
        self.unit = unit
        self.n = int(initial)
        self._stream = sys.stderr if stream is None else stream
        self._every_n = max(1, int(self.total * every_fraction))
        self._every_s = float(every_s)
        self._t0 = time.monotonic()
        self._n0 = self.n
        self._last_t = self._t0
        self._last_n = self.n
        self._closed = False
        self._bar: Any = None
        if not force_lines and _isatty(self._stream):
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, initial=self.n, desc=desc, unit=unit, leave=leave,
                             file=self._stream)
        else:
            self._line()

    def _line(self, suffix: str = "") -> None:
        print(f"ftnav: {self.desc}: {self.n}/{self.total} {self.unit}{suffix}", file=self._stream, flush=True)

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done."""
        self.n += int(n)
        if self._bar is not None:
            self._bar.update(n)
            return
        now = time.monotonic()
        if self.n >= self.total or self.n - self._last_n >= self._every_n or now - self._last_t >= self._every_s:
            if self.n < self.total:
                done = self.n - self._n0
                rate = done / max(now - self._t0, 1e-9)
                eta = (self.total - self.n) / rate if rate > 0 else float("inf")
                eta_s = format_duration(eta) if eta != float("inf") else "?"
                self._line(f" ({100.0 * self.n / max(self.total, 1):.0f} %, "
                           f"{format_duration(now - self._t0)} so far, ETA {eta_s})")
            self._last_t, self._last_n = now, self.n

    def close(self) -> None:
        """End the bar, or print the closing line with the elapsed time."""
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        else:
            self._line(f" done in {format_duration(time.monotonic() - self._t0)}")

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
