"""Append-only JSONL journals: what collection, execution caches and evaluation resume from.

A line is durable once :meth:`Journal.append` returns (flushed and fsynced), so an
interruption loses nothing written; on resume a torn last line is dropped with a note.
"""
from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path

from calibration.errors import InputError


class Journal:
    """Append-only JSONL file: lines are durable once :meth:`append` returns.

    Every line is validated with ``parse(line, n)`` into :attr:`entries` before the file
    is touched (an InputError leaves it as it was). Only a torn last line, unterminated
    and not JSON (a write cut short), is left out; it is cut off, with a note on stderr,
    at the first append. A journal that is never appended to is never created or written.
    """

    def __init__(self, path: Path, parse: Callable[[str, int], object]):
        self.path, self._f = path, None
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            data = b""
        except OSError as e:
            raise InputError(f"cannot read journal ({e.strerror})", path=str(path)) from None
        self._end = data.rfind(b"\n") + 1  # where a torn last line starts
        self._torn = data.count(b"\n") + 1 if _torn(data[self._end:]) else None  # its line
        if self._torn:
            data = data[:self._end]
        try:
            *complete, last = data.decode("utf-8").split("\n")  # last: "" after a final newline
        except UnicodeDecodeError:
            raise InputError("not a text file (the file is not a journal of JSON lines)",
                             path=str(path)) from None
        self._newline = bool(last)  # a kept unterminated last line needs its newline
        self.entries = [parse(line, n) for n, line in enumerate([*complete, last], 1)
                        if line.strip()]

    def append(self, *lines: str) -> None:
        if self._f is None:
            self._open()
        self._f.write("".join(line.rstrip("\n") + "\n" for line in lines).encode("utf-8"))
        self._f.flush()
        os.fsync(self._f.fileno())

    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "ab")
        if self._torn:
            self._f.truncate(self._end)
            print(f"{self.path}:{self._torn}: dropped a torn last line (an interrupted write)",
                  file=sys.stderr)
        if self._newline:
            self._f.write(b"\n")

    def close(self) -> None:
        if self._f is not None:
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _torn(last: bytes) -> bool:
    """An unterminated last line that starts a JSON object but does not parse."""
    if not last.lstrip().startswith(b"{"):
        return False
    try:
        json.loads(last)
    except ValueError:  # not JSON, or cut inside a UTF-8 character
        return True
    return False
