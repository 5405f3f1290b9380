"""How long a new user waits: a fresh clone's ``make demo``, the llama.cpp build included.

Clones the repository's HEAD into a temporary directory and runs ``make demo`` there with an
empty pip cache (so llama-cpp-python is built from source, as on a new machine; the package
index is the machine's), timing the install (``make .venv/.installed-demo``) and the demo
apart. Prints ``setup_time: install_s=... demo_s=... total_s=...``; wall-clock seconds, so
run it on an idle machine.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _summary import write_summary  # benchmarks/_summary.py, beside this script

ROOT = Path(__file__).resolve().parent.parent


def timed(cmd: list[str], cwd: Path, env: dict, log) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT)
    if done.returncode:
        log.flush()
        tail = Path(log.name).read_text(errors="replace").splitlines()[-20:]
        sys.exit("\n".join(tail + [f"setup_time: {' '.join(cmd)} failed (exit {done.returncode})"]))
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs/results/bench-setup-time.txt", help="summary file")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="knowno-setup-") as tmp:
        clone, log_path = Path(tmp) / "clone", Path(tmp) / "make.log"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        env = {**os.environ, "PIP_CACHE_DIR": str(Path(tmp) / "pip-cache")}
        env.pop("VIRTUAL_ENV", None)
        with open(log_path, "w") as log:
            install = timed(["make", ".venv/.installed-demo"], clone, env, log)
            demo = timed(["make", "demo"], clone, env, log)
    write_summary(args.out, "benchmarks/setup_time.py",
                  [f"setup_time: install_s={install:.0f} demo_s={demo:.0f} total_s={install + demo:.0f}"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
