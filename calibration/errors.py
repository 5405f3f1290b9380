"""The one exception type for bad user input, shared by every layer.

The CLI turns it into one line on stderr and exit status 2; anything else is a bug.
"""


class InputError(ValueError):
    """Bad input from a user: a file, a field or a flag. The message names which."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 field: str | None = None):
        where = ":".join(str(p) for p in (path, line) if p is not None)
        parts = [p for p in (where, f"field '{field}'" if field else None) if p]
        super().__init__(f"{', '.join(parts)}: {message}" if parts else message)
        self.path, self.line, self.field = path, line, field
