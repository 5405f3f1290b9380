"""``knowno run`` end to end on a scene given on the command line: the embedded LLM, the
station's physics, the simulated person judging against --accept, both reports.

The kitchen case carries a can to a bin: it fails when the suction seal is too soft for
the plant's time step (it did at 0.005 s)."""
from __future__ import annotations

import html

import pytest

from knowno_drake.cli import main

CASES = [  # the tabletop scene, where the robot asks, is answered at a terminal in test_headline.py
    ("kitchen", "Coke,apple,energy bar", "Put the Coke in the recycling bin.",
     "put the Coke in the recycling bin", "acted alone", "options"),
    # issue 22's request the default planner misreads, on the scene planner and its records
    ("kitchen", "Coke,apple,rice chips", "I'm thirsty, could you hand me something to drink?",
     "pick up the Coke", "acted alone", "scene"),
]


@pytest.mark.parametrize("station,objects,instruction,accept,how,formulation", CASES,
                         ids=[f"{c[0]}-{c[5]}" for c in CASES])
def test_run_succeeds_and_writes_both_reports(tmp_path, capsys, station, objects, instruction,
                                              accept, how, formulation):
    out = tmp_path / "run"
    assert main(["run", "--station", station, "--objects", objects, "--instruction", instruction,
                 "--accept", accept, "--interactive", "simulated", "--out", str(out),
                 "--formulation", formulation]) == 0
    said = capsys.readouterr().out
    assert f"run: {how}, plan success yes, task success yes" in said
    for name, said_as in (("report.md", instruction), ("report.html", html.escape(instruction))):
        text = (out / name).read_text()
        assert said_as in text and "episode-1-run.html" in text
    assert (out / "episode-1-run.html").stat().st_size > 100_000  # the self-contained recording
