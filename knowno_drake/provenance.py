"""The code version that records, artifacts and adapters carry in their provenance."""
from __future__ import annotations

import functools
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
# Data and results change while records are collected; they are not code.
_NOT_CODE = (":!data", ":!docs/results", ":!out")


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(_ROOT), *args], capture_output=True, text=True,
                              timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@functools.lru_cache(maxsize=None)
def code_version() -> dict:
    """``{"version", "commit", "dirty"}``: the package version, the git commit (None outside
    a checkout) and whether tracked code differs from it (data files do not count)."""
    try:
        pkg = version("knowno-drake")
    except PackageNotFoundError:
        pkg = None
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no", "--", ".", *_NOT_CODE)
    return {"version": pkg, "commit": commit, "dirty": bool(status) if commit else None}
