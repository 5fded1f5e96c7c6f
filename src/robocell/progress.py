"""Progress on stderr for anything that takes more than a few seconds (quiet when not a terminal
unless ROBOCELL_PROGRESS=1)."""
from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager


def _enabled() -> bool:
    if os.environ.get("ROBOCELL_PROGRESS") == "0":
        return False
    return sys.stderr.isatty() or os.environ.get("ROBOCELL_PROGRESS") == "1"


@contextmanager
def stage(name: str, total: int | None = None):
    """Context manager yielding an `advance(n=1)` callable; prints the stage and its duration."""
    start = time.perf_counter()
    done = [0]
    last = [0.0]
    show = _enabled()
    if show:
        print(f"[robocell] {name} ...", file=sys.stderr, flush=True)

    def advance(n: int = 1):
        done[0] += n
        now = time.perf_counter()
        if show and total and now - last[0] > 1.0:
            last[0] = now
            print(f"[robocell]   {name}: {done[0]}/{total}", file=sys.stderr, flush=True)

    yield advance
    if show:
        print(f"[robocell] {name} done in {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
