"""The one exception hierarchy of robocell.

Messages name the file, the key or line, the offending value and what would fix it.
The CLI turns a RobocellError into one line on stderr and exit code 2 (bad input) or 1.
"""


class RobocellError(Exception):
    """Base of every error robocell raises on purpose."""

    exit_code = 1


class StationError(RobocellError, ValueError):
    """Bad input: a station file, a problem file, an option value. Exit code 2."""

    exit_code = 2

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None,
                 value=None, fix: str | None = None):
        parts = []
        if file:
            parts.append(str(file))
        if key:
            parts.append(str(key))
        head = ": ".join(parts)
        text = f"{head}: {message}" if head else message
        if value is not None:
            text += f" (got {_short(value)})"
        if fix:
            text += f"; {fix}"
        super().__init__(text)
        self.file, self.key, self.value, self.fix = file, key, value, fix
        self.message = message


def _short(value, limit: int = 120) -> str:
    """repr of a value on one line, bounded: nested lists and mappings are cut (never a huge
    expanded document or a multi-line numpy array), the text to `limit` characters."""
    import reprlib
    if hasattr(value, "tolist"):        # numpy arrays and scalars
        value = value.tolist()
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 8, 8, 6, 6
    r.maxstring, r.maxother, r.maxlong = limit, limit, 40
    text = " ".join(r.repr(value).split())
    return text if len(text) <= limit else text[: limit - 4] + " ..."


class UnreachableError(RobocellError):
    """A single query has no answer: a pose no robot configuration reaches."""


class NoPathError(RobocellError):
    """No collision-free motion was found within the limits."""


class BackendNotAvailable(RobocellError, ImportError):
    """An optional backend is not installed; the message names what to install."""
