"""Progress on stderr for anything that takes more than a few seconds.

Three modes, chosen when a stage starts:
- a terminal on stderr (or ROBOCELL_PROGRESS=1): every stage start and end, and counts;
- stderr not a terminal (piped, a log file, the library inside another program): plain lines
  for the stages that last: a stage's start line once it has run for `PLAIN_AFTER` seconds, its
  end line, and counts at most every `PLAIN_EVERY` seconds (a quick stage, or an input error
  found at once, prints nothing, so error messages stay one line);
- ROBOCELL_PROGRESS=0, or inside `quiet()` (`robocell optimize --quiet`): nothing.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from contextlib import contextmanager

PLAIN_AFTER = 1.0     # s before a stage's start line when stderr is not a terminal
PLAIN_EVERY = 10.0    # s between count lines when stderr is not a terminal

_quiet = [0]


@contextmanager
def quiet(on: bool = True):
    """No progress lines while the block runs (when `on`)."""
    _quiet[0] += bool(on)
    try:
        yield
    finally:
        _quiet[0] -= bool(on)


def _mode() -> str:
    env = os.environ.get("ROBOCELL_PROGRESS")
    if env == "0" or _quiet[0]:
        return "off"
    if env == "1":
        return "full"
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):
        tty = False
    return "full" if tty else "plain"


def _say(text: str) -> None:
    try:
        print(f"[robocell] {text}", file=sys.stderr, flush=True)
    except (OSError, ValueError):      # stderr closed or a broken pipe: progress is optional
        pass


@contextmanager
def stage(name: str, total: int | None = None):
    """Context manager yielding an `advance(n=1)` callable; prints the stage and its duration."""
    start = time.perf_counter()
    done = [0]
    last = [start]
    mode = _mode()
    announced = [False]
    lock = threading.Lock()
    timer = None

    def announce():
        with lock:
            if not announced[0]:
                announced[0] = True
                _say(f"{name} ...")

    if mode == "full":
        announce()
    elif mode == "plain":
        timer = threading.Timer(PLAIN_AFTER, announce)
        timer.daemon = True
        timer.start()
    every = 1.0 if mode == "full" else PLAIN_EVERY

    def advance(n: int = 1):
        done[0] += n
        now = time.perf_counter()
        if mode != "off" and total and now - last[0] > every:
            last[0] = now
            announce()
            _say(f"  {name}: {done[0]}/{total}")

    try:
        yield advance
    finally:
        if timer is not None:
            timer.cancel()
    if mode == "full" or (mode == "plain" and announced[0]):
        _say(f"{name} done in {time.perf_counter() - start:.1f} s")
