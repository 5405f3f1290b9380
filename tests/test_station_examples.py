"""The tabletop example runs as a user runs it: its YAML, Meshcat, a recording, perception."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_tabletop_example_runs(tmp_path):
    html = tmp_path / "tabletop.html"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    run = subprocess.run([sys.executable, "examples/tabletop.py", "--duration", "1", "--html",
                          str(html)], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert "realtime_factor=" in run.stdout and "perception error" in run.stdout
    assert "<html" in html.read_text()[:1000].lower()
