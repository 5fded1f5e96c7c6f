"""One way to create a HiGHS solver: quiet, so that `--json` output stays clean.

The `highspy.Highs()` constructor prints a banner on the C-level stdout (not through Python's
`sys.stdout`), so file descriptor 1 is pointed at /dev/null while it runs.
"""
from __future__ import annotations

import os
import sys


def new_highs():
    """A `highspy.Highs` instance with output off (BackendNotAvailable if highspy is missing)."""
    try:
        import highspy
    except ImportError as exc:  # pragma: no cover - highspy is a core dependency
        from robocell.errors import BackendNotAvailable
        raise BackendNotAvailable("HiGHS is not installed: pip install highspy") from exc
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        h = highspy.Highs()
    else:
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 1)
                h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
    h.setOptionValue("output_flag", False)
    return h
