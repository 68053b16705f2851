"""Progress of long commands: one line per stage with the time elapsed since the command began."""
from __future__ import annotations

import time


class Progress:
    """``progress("building the harness")`` prints ``[  3.2 s] building the harness``."""

    def __init__(self, enabled: bool = True):
        self.start = time.monotonic()
        self.enabled = enabled

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def __call__(self, message: str) -> None:
        if self.enabled:
            print(f"[{self.elapsed():6.1f} s] {message}", flush=True)


QUIET = Progress(enabled=False)
