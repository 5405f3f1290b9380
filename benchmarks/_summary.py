"""The benchmarks' one way to report: print the summary lines, and keep them in a file
under the command that made them (written atomically: complete or absent)."""
from __future__ import annotations

from pathlib import Path

from calibration.atomic import atomic_write


def write_summary(out: Path, command: str, lines: list[str]) -> None:
    print("\n".join(lines), flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(out) as f:
        f.write(f"# {command}\n" + "\n".join(lines) + "\n")
