"""The one exception type for bad user input, shared by every layer, and the helpers that
keep every error message one line and free of credentials.

The CLI turns an InputError into one line on stderr and exit status 2; anything else is a bug.
"""
from __future__ import annotations

import re
from contextlib import contextmanager


def locate(message: str, *, path=None, line: int | None = None, field: str | None = None) -> str:
    """``"path:line, field 'x': message"`` (the parts that are known)."""
    where = ":".join(str(p) for p in (path, line) if p is not None)
    parts = [p for p in (where, f"field '{field}'" if field else None) if p]
    return f"{', '.join(parts)}: {message}" if parts else message


class InputError(ValueError):
    """Bad input from a user: a file, a field or a flag. The message names which."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 field: str | None = None):
        super().__init__(locate(message, path=path, line=line, field=field))
        self.message, self.path, self.line, self.field = message, path, line, field


def describe_validation(e) -> tuple[str | None, str]:
    """``(field, message)`` of a pydantic ValidationError's first error, in this project's
    wording: the dotted field (None for the whole value; a union's member names left out),
    "missing required field", and
    an InputError raised by a validator as its own message."""
    err = e.errors()[0]
    field = ".".join(str(p) for p in err["loc"] if "[" not in str(p)) or None  # not union members
    cause = err.get("ctx", {}).get("error")
    if isinstance(cause, InputError):
        return field, cause.message
    if err["type"] == "missing":
        return field, "missing required field"
    return field, err["msg"].removeprefix("Value error, ")


@contextmanager
def located(path):
    """Give the InputErrors raised inside that name no file the file ``path``: the errors of
    work on one input (too few records, a missing field) then say which input."""
    try:
        yield
    except InputError as e:
        if e.path is not None or path is None:
            raise
        raise InputError(e.message, path=str(path), line=e.line, field=e.field) from None


# --- messages: one line, no credentials -------------------------------------------------

_SECRETS: set[str] = set()
_USERINFO = re.compile(r"(?i)\b([a-z][a-z0-9+.-]*://)[^/\s@]*@")  # scheme://user:password@
_QUERY_SECRET = re.compile(r"(?i)([?&](?:api[_-]?key|key|token|access_token|password)=)[^&#\s]*")
_BEARER = re.compile(r"(?i)\b(bearer\s+)\S+")
MIN_SECRET_LENGTH = 4  # shorter values would redact ordinary words


def register_secret(value: str | None) -> None:
    """Remember a credential (an API key, a URL's password) so that :func:`redact` hides it
    wherever it appears in a message."""
    if value and len(value) >= MIN_SECRET_LENGTH:
        _SECRETS.add(value)


def redact(text: str) -> str:
    """``text`` with credentials replaced by ``***``: registered secrets, the user:password
    of URLs, key/token query parameters and bearer tokens."""
    for secret in sorted(_SECRETS, key=len, reverse=True):
        text = text.replace(secret, "***")
    text = _USERINFO.sub(r"\1***@", text)
    text = _QUERY_SECRET.sub(r"\1***", text)
    return _BEARER.sub(r"\1***", text)


def one_line(text: str) -> str:
    """``text`` on one line: line breaks and other control characters become spaces."""
    return " ".join("".join(c if c.isprintable() else " " for c in str(text)).split())
