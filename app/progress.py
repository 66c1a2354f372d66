"""A one-line progress counter on stderr, shown only when stderr is a terminal."""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


class Progress:
    """``label  k/total  elapsed`` rewritten in place; silent in pipes and files.

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
        Text in front of the counter.
    stream : file, optional
        Where to write; stderr by default. Nothing is written unless it is a terminal.
    """

    def __init__(self, total: int, label: str, stream: TextIO | None = None) -> None:
        self.total = total
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self._t0 = time.perf_counter()
        self._last = 0.0
        self._lock = threading.Lock()  # sweep workers report from several threads

    def step(self, n: int = 1) -> None:
        with self._lock:
            self.done += n
            now = time.perf_counter()
            # Redrawing on every step of a 1000-run sweep would cost more than it shows.
            if self.enabled and (now - self._last > 0.1 or self.done >= self.total):
                self._last = now
                self.stream.write(f"\r{self.label} {self.done}/{self.total}  {now - self._t0:5.1f} s")
                self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
