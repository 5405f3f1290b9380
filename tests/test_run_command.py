"""``knowno run`` end to end on a scene given on the command line: the embedded LLM, the
kitchen station's physics, the simulated person judging against --accept, both reports."""
from __future__ import annotations

from knowno_drake.cli import main


def test_run_acts_on_a_clear_instruction_and_writes_both_reports(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--station", "kitchen", "--objects", "Coke,apple,energy bar",
                 "--instruction", "Put the Coke in the recycling bin.", "--accept",
                 "put the Coke in the recycling bin", "--interactive", "simulated", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "run: acted alone, plan success yes, task success yes" in said
    for name in ("report.md", "report.html"):
        text = (out / name).read_text()
        assert "Put the Coke in the recycling bin." in text and "episode-1-run.html" in text
    assert (out / "episode-1-run.html").stat().st_size > 100_000  # the self-contained recording
