"""Files at the boundary: inputs read as UTF-8 text or an InputError naming them, output
paths checked before any work, and atomic writes (an output is complete or absent).

:func:`check_output` is the one check every command that writes makes first: the output
is not one of the command's inputs, it is a file where a file is expected (a directory
where a directory is), and its location can be written. Each failure is an InputError
naming the path.
"""
from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable, Mapping
from contextlib import contextmanager
from pathlib import Path

from calibration.errors import InputError

INPUT_MAX_BYTES = 512 * 2**20  # no input this package reads is near this; /dev/zero is


def read_text(path: str | os.PathLike, what: str = "file") -> str:
    """The UTF-8 text of ``path``; an InputError naming it (and the line of an invalid byte)."""
    try:
        with open(path, "rb") as f:
            data = f.read(INPUT_MAX_BYTES + 1)
    except OSError as e:
        raise InputError(f"cannot read {what} ({e.strerror})", path=str(path)) from None
    if len(data) > INPUT_MAX_BYTES:
        raise InputError(f"{what} is larger than {INPUT_MAX_BYTES // 2**20} MiB (the limit)",
                         path=str(path))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{what} is not UTF-8 text (byte 0x{data[e.start]:02x} at offset "
                         f"{e.start})", path=str(path), line=data.count(b"\n", 0, e.start) + 1
                         ) from None


@contextmanager
def reading(path: str | os.PathLike | None, what: str = "file"):
    """For readers outside this package's control: the decoding failures they raise while
    reading ``path`` (invalid UTF-8, nesting deeper than the parser's recursion) become an
    InputError naming it."""
    try:
        yield
    except UnicodeDecodeError as e:
        raise InputError(f"{what} is not UTF-8 text (invalid byte at offset {e.start})",
                         path=None if path is None else str(path)) from None
    except RecursionError:
        raise InputError(f"{what} is nested too deeply to read",
                         path=None if path is None else str(path)) from None


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (or cannot be looked at)
        return os.path.abspath(a) == os.path.abspath(b)


def _existing_ancestor(path: Path) -> Path:
    path = Path(os.path.abspath(path))
    while not os.path.lexists(path):
        path = path.parent
    return path


def check_output(path: str | os.PathLike, *, option: str = "--out",
                 inputs: Mapping[str, str | os.PathLike | None] | None = None,
                 directory: bool = False, writes: Iterable[str] = (),
                 append: bool = False) -> Path:
    """``path`` as a Path, once it is safe to write; an InputError naming it otherwise.

    ``inputs`` maps what each input is (e.g. ``"records"``) to its path (None: not given).
    A file output may not be one of them, nor a directory or a special file. A
    ``directory`` output may not be an existing file, and none of the files it ``writes``
    (names inside it) may be an input. The nearest existing ancestor must be a directory
    this process can create files in (probed with a temporary file, removed at once); an
    ``append`` output that exists must be writable itself.
    """
    text = os.fspath(path)
    if not text:
        raise InputError("the output path is empty", field=option.lstrip("-"))
    p = Path(text)
    given = {what: Path(os.fspath(q)) for what, q in (inputs or {}).items() if q is not None}
    if directory:
        if os.path.lexists(p) and not p.is_dir():
            raise InputError(f"{option} must be a directory, but this is a file", path=text)
        targets = [p / name for name in writes]
    else:
        if p.is_dir():
            raise InputError(f"{option} must be a file, but this is a directory", path=text)
        if p.exists() and not stat.S_ISREG(p.stat().st_mode):
            raise InputError(f"{option} must be a regular file, but this is a special file",
                             path=text)
        targets = [p]
    for target in targets:
        for what, q in given.items():
            if _same(target, q):
                where = "" if target == p else f" ({target.name} inside it)"
                raise InputError(f"{option} would overwrite the {what} input {q}{where}; "
                                 "choose another output", path=text)
    ancestor = _existing_ancestor(p if directory else p.parent)
    if not ancestor.is_dir():
        raise InputError(f"cannot create {option}: {ancestor} is a file, not a directory",
                         path=text)
    try:
        fd, probe = tempfile.mkstemp(dir=ancestor, prefix=".knowno-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise InputError(f"cannot write {option} in {ancestor} ({e.strerror})", path=text) from None
    if append and p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"cannot write {option} (permission denied)", path=text)
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _cannot_write(path: Path, e: OSError) -> InputError:
    return InputError(f"cannot write ({e.strerror})", path=str(path))


@contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w"):
    """Open a temporary file beside ``path``; rename it over ``path`` only on success.

    A location that cannot be written is an InputError naming ``path``."""
    path = Path(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "Is a directory")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise _cannot_write(path, e) from None
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; give it a normal file's mode
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            try:
                f.flush()
                os.fsync(f.fileno())
            except OSError as e:
                raise _cannot_write(path, e) from None
        try:
            os.replace(tmp, path)
        except OSError as e:
            raise _cannot_write(path, e) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
