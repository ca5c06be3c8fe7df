"""Progress of a batch of tasks: a bar on a terminal, one line per finished task otherwise."""

from __future__ import annotations

import sys
import time
from typing import Callable, TextIO


def format_duration(seconds: float) -> str:
    """``H:MM:SS`` (``--:--:--`` when unknown)."""
    if seconds is None or not seconds >= 0 or seconds == float("inf"):
        return "--:--:--"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class Progress:
    """Report finished tasks with elapsed time and an estimate of the time left.

    The estimate is the mean time per finished task so far times the tasks left (tasks run in
    parallel finish at the pool's rate, which is what this measures).

    Parameters
    ----------
    total : int
        Number of tasks.
    label : str
        Prefix of every line.
    stream : file, optional
        Where to write (default ``sys.stderr``).
    tty : bool, optional
        Force bar (``True``) or line (``False``) mode; default: ``stream.isatty()``.
    enabled : bool
        ``False`` writes nothing.
    clock : callable
        Time source in seconds (tests pass a fake one).
    """

    def __init__(
        self,
        total: int,
        label: str = "",
        *,
        stream: TextIO | None = None,
        tty: bool | None = None,
        enabled: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ):
        if total < 0:
            raise ValueError(f"total: must be >= 0, got {total}")
        self.total = int(total)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.enabled = enabled
        self.clock = clock
        self.done = 0
        self.start = clock()

    @property
    def elapsed(self) -> float:
        return self.clock() - self.start

    @property
    def eta(self) -> float:
        """Estimated seconds left (``inf`` before the first task finishes)."""
        if self.done == 0:
            return float("inf")
        return self.elapsed / self.done * (self.total - self.done)

    def line(self, desc: str = "") -> str:
        """The status text after the latest update."""
        head = f"{self.label} " if self.label else ""
        tail = f" {desc}" if desc else ""
        times = f"elapsed {format_duration(self.elapsed)}, ETA {format_duration(self.eta)}"
        if self.tty:
            width = 24
            filled = int(width * self.done / self.total) if self.total else width
            bar = "#" * filled + "-" * (width - filled)
            return f"{head}[{bar}] {self.done}/{self.total} {times}{tail}"
        return f"{head}[{self.done}/{self.total}]{tail} ({times})"

    def advance(self, desc: str = "", n: int = 1) -> None:
        """Count ``n`` finished tasks and report them."""
        self.done += n
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r\x1b[2K" + self.line(desc))
            if self.done >= self.total:
                self.stream.write("\n")
        else:
            self.stream.write(self.line(desc) + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        """Write a free-form line without breaking the bar."""
        if not self.enabled:
            return
        prefix = "\r\x1b[2K" if self.tty else ""
        self.stream.write(f"{prefix}{text}\n")
        self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled and self.tty and 0 < self.done < self.total:
            self.stream.write("\n")
            self.stream.flush()
