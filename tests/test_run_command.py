"""``knowno run`` end to end on a scene given on the command line: the embedded LLM, the
tabletop station's physics, the simulated person judging against --accept, both reports."""
from __future__ import annotations

from knowno_drake.cli import main


def test_run_asks_then_puts_the_block_in_the_bowl_and_writes_both_reports(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--station", "tabletop", "--objects", "blue block,green bowl,yellow block",
                 "--instruction", "Put the blue block in the green bowl.", "--accept",
                 "put the blue block in the green bowl", "--interactive", "simulated", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "run: asked, plan success yes, task success yes" in said
    for name in ("report.md", "report.html"):
        text = (out / name).read_text()
        assert "Put the blue block in the green bowl." in text and "episode-1-run.html" in text
    assert (out / "episode-1-run.html").stat().st_size > 100_000  # the self-contained recording
