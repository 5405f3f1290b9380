"""examples/knowno_episode.py, the whole loop as a Diagram script, runs as a user would run
it: the embedded LLM, conformal prediction, the simulated person, the station's physics."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_example_episode_asks_and_moves_the_block():
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    run = subprocess.run([sys.executable, "examples/knowno_episode.py"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    out = run.stdout
    assert "asked" in out and "outcome done" in out  # the set had two options: it asked
    assert "episode end: all steps done" in out
    assert "task success (the final physical state): True" in out
