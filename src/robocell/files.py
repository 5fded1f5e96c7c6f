"""Reading input files with the project's error convention (file, problem, fix; CLI exit 2)."""
from __future__ import annotations

from pathlib import Path

from robocell.errors import StationError


def read_input(path: str | Path, *, errors: str = "strict") -> str:
    """The text of an input file; StationError naming the file when it cannot be read."""
    path = Path(path)
    try:
        return path.read_text(errors=errors)
    except IsADirectoryError:
        raise StationError("is a folder, not a file", file=str(path), fix="give the file") from None
    except OSError as exc:
        raise StationError(f"cannot read file ({exc.strerror})", file=str(path),
                           fix="check the path") from None
    except UnicodeDecodeError as exc:
        raise StationError(f"not UTF-8 text (byte {exc.start})", file=str(path),
                           fix="save the file as UTF-8 text") from None
