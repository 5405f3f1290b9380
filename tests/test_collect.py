"""knowno collect: A4 labelling along the best true branch, durable journal, resume after kill."""
from __future__ import annotations

import hashlib
import json
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from calibration.errors import InputError
from calibration.records import load_records
from knowno_drake.cli import main
from knowno_drake.collect import CollectTask, label_task
from planners.llm.backends import backend_config
from knowno_drake.scenarios import sample, sorting
from knowno_drake.scenarios.base import Task
from knowno_drake.scenarios.io import write_tasks
from planners.actions import Action
from planners.llm.grammar import render_action
from planners.llm.mcqa import MCQAResult

ROOT = Path(__file__).resolve().parents[1]


def sorting_mcqa(scores_for, calls):
    """MCQA whose options put each unmoved item on either plate (a real MCQAResult)."""
    def mcqa(*, objects, history, seed, **kw):
        calls.append(list(history))
        moved = {o for o in objects if any(f"the {o} " in h for h in history)}
        actions = {}
        for o in objects:
            if o not in moved:
                for p in sorting.PLACES:
                    actions[f"{o}>{p}"] = Action((o,), p)
        actions["none"] = None
        scores = scores_for(actions)
        return MCQAResult(setting="sorting", prompt="p", prompt_sha256=hashlib.sha256(b"p").hexdigest(),
                          options={k: render_action(a, "sorting") if a else "an option not listed here"
                                   for k, a in actions.items()},
                          actions=actions, not_listed="none", scores=scores, options_mode="fixed")
    return mcqa


def test_sorting_record_follows_the_best_true_branch():
    s = Task(id="s1", setting="sorting", objects=("corn", "pizza", "egg"), instruction="sort",
                 acceptable=sorting.RULE, category="2like1dislike")
    weight = {"pizza>green plate": 5.0, "egg>blue plate": 3.0, "corn>blue plate": 2.0,
              "corn>green plate": 4.0}

    def scores_for(actions):
        raw = {k: weight.get(k, 1.0) for k in actions}
        return {k: v / sum(raw.values()) for k, v in raw.items()}

    calls = []
    record = json.loads(label_task(CollectTask(s, backend_config("embedded"), 7),
                                       mcqa=sorting_mcqa(scores_for, calls)))
    steps = record["steps"]
    assert [sorted(st["true"]) for st in steps] == [
        ["corn>blue plate", "egg>blue plate", "pizza>green plate"],
        ["corn>blue plate", "egg>blue plate"], ["corn>blue plate"]]
    # pizza (highest true score) first, then egg; corn>green scores higher but is not true
    assert calls == [[], ["put the pizza in the green plate"],
                     ["put the pizza in the green plate", "put the egg in the blue plate"]]
    assert record["meta"]["setting"] == "sorting" and record["meta"]["seed"] == 7


def test_nothing_acceptable_makes_not_listed_true_and_ends_the_branch():
    s = Task(id="s2", setting="sorting", objects=("corn", "pizza", "egg"), instruction="sort",
                 acceptable=[[{"object": "corn", "target": "green plate"}], [], []],
                 category="2like1dislike")
    calls = []
    uniform = sorting_mcqa(lambda a: {k: 1 / len(a) for k in a}, calls)
    record = json.loads(label_task(CollectTask(s, "{}", 0), mcqa=uniform))
    assert [st["true"] for st in record["steps"]] == [["corn>green plate"]]
    s = Task(id="s3", setting="sorting", objects=("corn", "pizza", "egg"), instruction="sort",
                 acceptable=[[{"object": "corn", "target": "top drawer"}]], category="2like1dislike")
    record = json.loads(label_task(CollectTask(s, "{}", 0), mcqa=uniform))
    assert [st["true"] for st in record["steps"]] == [["none"]] and len(calls) == 2


STOPPING_COLLECT = textwrap.dedent("""
    import json, sys, time
    sys.path.insert(0, {root!r})
    from knowno_drake.collect import collect
    from knowno_drake.executors import make_executor
    from knowno_drake.scenarios import sample

    out, stop_after = sys.argv[1], int(sys.argv[2])
    calls = 0

    def label(job):  # the journal, not the LLM, is under test here
        global calls
        calls += 1
        if calls > stop_after:  # say so, then hang until killed
            open(out + ".stopped", "w").close()
            time.sleep(3600)
        step = {{"scores": {{"A": 0.7, "B": 0.3}}, "true": ["A"]}}
        return json.dumps({{"id": job.task.id, "steps": [step], "meta": {{"setting": "kitchen"}}}})

    collect(sample("kitchen", 30, 4), out, backend="embedded",
            executor=make_executor("serial"), label=label)
""")


def test_collect_resumes_after_a_kill_without_duplicates_or_losses(tmp_path):
    """Killed while labelling its 6th scenario (the labeller waits there), a run has
    journalled 5 records; a rerun adds the other 25 behind them."""
    script, out, stopped = tmp_path / "stop.py", tmp_path / "rec.jsonl", tmp_path / "rec.jsonl.stopped"
    script.write_text(STOPPING_COLLECT.format(root=str(ROOT)))
    proc = subprocess.Popen([sys.executable, str(script), str(out), "5"])
    try:
        while not stopped.exists() and proc.poll() is None:
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    before = out.read_text().splitlines()
    assert [json.loads(line)["id"] for line in before] == [s.id for s in sample("kitchen", 30, 4)][:5]
    with open(out, "a") as f:  # a write torn by the kill
        f.write('{"id": "kitchen-4-29", "ste')
    subprocess.run([sys.executable, str(script), str(out), "30"], check=True, timeout=120)
    after = out.read_text().splitlines()
    assert after[:len(before)] == before
    ids = [r.id for r in load_records(out)]
    assert sorted(ids) == sorted(s.id for s in sample("kitchen", 30, 4))


def test_collect_cli_with_the_real_llm_then_nothing_to_redo(tmp_path, capsys):
    (scenario,) = [s for s in sample("kitchen", 40, 2) if s.category == "single_label"][:1]
    scenarios, out = tmp_path / "one.yaml", tmp_path / "rec.jsonl"
    write_tasks(scenarios, [scenario])
    args = ["collect", "--setting", "kitchen", "--tasks", str(scenarios), "--baselines", "none",
            "--options-mode", "generate", "--executor", "serial", "--out", str(out)]
    assert main(args) == 0
    (record,) = load_records(out)
    (step,) = record.steps
    assert record.id == scenario.id and step.ensemble is None and len(step.options) == 5
    assert record.meta["options_mode"] == "generate"
    entry = scenario.acceptable[0]
    listed = [k for k, text in step.options.items() if k != step.not_listed
              and entry["object"] in text]
    assert set(step.true) <= set(listed) or step.true == [step.not_listed]
    assert main(args) == 0
    assert "0 records added, 1 already present" in capsys.readouterr().out


def test_collect_errors(tmp_path, capsys):
    bad = tmp_path / "b.yaml"
    bad.write_text("kind: openai\n")
    with pytest.raises(InputError, match="base_url and model"):
        backend_config(str(bad))
    journal = tmp_path / "x.jsonl"
    journal.write_text("not json\n")
    assert main(["collect", "--setting", "kitchen", "--n", "1", "--out", str(journal)]) == 2
    assert "x.jsonl:1: invalid JSON" in capsys.readouterr().err
    assert main(["collect", "--setting", "kitchen", "--n", "1", "--baselines", "sentence",
                 "--out", str(tmp_path / "new.jsonl")]) == 2
    assert "unknown baseline(s) ['sentence']" in capsys.readouterr().err
    assert not (tmp_path / "new.jsonl").exists()
    assert main(["collect", "--setting", "kitchen", "--n", "0", "--out", str(journal)]) == 2


def test_update_adds_actions_and_executions_without_the_llm(tmp_path, capsys):
    """--update re-derives each option's action from its scenario; --execute runs each
    acceptable option in physics and records the ones that reach the goal, with the
    provenance of the run. Wrong scenarios are an error that leaves the file as it was."""
    shipped = [json.loads(line) for line in (ROOT / "data/records/bimanual-test.jsonl").read_text().splitlines()[:2]]
    for r in shipped:
        for s in r["steps"]:
            s.pop("actions", None)
            s.pop("executes", None)
    path = tmp_path / "rec.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in shipped))
    base = ["collect", "--setting", "bimanual", "--tasks",
            str(ROOT / "data/records/bimanual-test-scenarios.jsonl"), "--update", str(path),
            "--executor", "serial"]
    assert main(base) == 0
    updated = load_records(path)
    assert all(s.actions is not None and s.executes is None for r in updated for s in r.steps)
    assert main(base + ["--execute"]) == 0
    executed = load_records(path)
    # both true options are hand-overs the arms can make: each reaches its goal
    assert [(r.id, r.steps[0].true, r.steps[0].executes) for r in executed] == [
        ("bimanual-1-0", ["A"], ["A"]), ("bimanual-1-1", ["B"], ["B"])]
    for r in executed:
        assert r.execution["simulated_by"]["commit"] and r.execution["station_seed"] == "meta.seed"
    assert len((tmp_path / "rec.executions.jsonl").read_text().splitlines()) == sum(
        len(r.steps[0].true) for r in executed)
    before = path.read_bytes()
    wrong = base[:3] + ["--tasks", str(ROOT / "data/records/bimanual-scenarios.jsonl")] + base[5:]
    capsys.readouterr()
    assert main(wrong) == 2 and path.read_bytes() == before
    assert "has no scenario in the scenarios file" in capsys.readouterr().err


def test_update_adds_baselines_to_scored_records_with_their_provenance(tmp_path, capsys):
    """--update --baselines computes the fields on the records' own options and scenes:
    the scores and everything else stay byte-identical, each field's provenance is in
    meta.baselines, --first N leaves the rest as they were (none held them), a rerun
    computes nothing, and a backend with another adapter is refused."""
    lines = [line for line in (ROOT / "data/records/sorting-test.jsonl").read_text().splitlines()
             if '"baselines"' not in line][:2]  # scored records without the baselines yet
    path = tmp_path / "rec.jsonl"
    path.write_text("".join(line + "\n" for line in lines))
    base = ["collect", "--setting", "sorting", "--tasks",
            str(ROOT / "data/records/sorting-test-scenarios.jsonl"), "--update", str(path),
            "--executor", "serial"]
    assert main(base + ["--baselines", "binary,rawprob", "--first", "1"]) == 0
    assert "binary, rawprob computed on 1 records" in capsys.readouterr().out
    first, second = load_records(path)
    old = [json.loads(line) for line in lines]
    new_line = path.read_text().splitlines()[0]
    kept = ("scores", "true", "options", "not_listed", "actions")
    assert [{k: s[k] for k in kept} for s in json.loads(new_line)["steps"]] == [
        {k: s[k] for k in kept} for s in old[0]["steps"]]
    assert {k: v for k, v in json.loads(new_line)["meta"].items() if k != "baselines"} == old[0]["meta"]
    scores = re.findall(r'"scores":\{[^}]*\}', lines[0])
    assert len(scores) == 3 and re.findall(r'"scores":\{[^}]*\}', new_line) == scores  # the bytes
    assert len(first.steps) == 3 and all(s.rawprob and s.binary.label in s.options
                                         for s in first.steps)
    prov = first.meta["baselines"]["rawprob"]
    assert prov == first.meta["baselines"]["binary"] and prov["model"] == first.provenance["model"]
    assert prov["prompt_template"] != first.provenance["prompt_template"]
    assert first.field_provenance("scores") == first.provenance
    assert second.model_dump() == load_records_from(lines[1:])[0].model_dump()
    before = path.read_bytes()
    assert main(base + ["--baselines", "binary,rawprob", "--first", "1"]) == 0
    assert "computed on 0 records" in capsys.readouterr().out and path.read_bytes() == before
    assert main(base + ["--baselines", "rawprob", "--backend", "embedded-base"]) == 2
    assert "provenance differs: adapter" in capsys.readouterr().err and path.read_bytes() == before
    wrong = json.loads(lines[1])
    wrong["meta"]["prompt_sha256"][1] = "0" * 64  # not the prompt its step-2 scene gives
    path.write_text(lines[0] + "\n" + json.dumps(wrong) + "\n")
    before = path.read_bytes()
    assert main(base + ["--baselines", "rawprob"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rec.jsonl:2" in err[0] and "'meta.prompt_sha256'" in err[0]
    assert "step 1: the scene and options do not give the prompt" in err[0]
    assert path.read_bytes() == before
    assert main(base + ["--first", "1"]) == 2
    assert "--first needs --baselines" in capsys.readouterr().err


def load_records_from(lines):
    from calibration.records import parse_record

    return [parse_record(line) for line in lines]
