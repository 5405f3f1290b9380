"""The headline commands end to end, each as small as it honestly can be: ``knowno --help``
and every command's help (the commands enumerated from the CLI itself), ``knowno demo
--episodes 1``, ``knowno finetune`` on a zero-minute budget into a temporary directory,
``knowno run --interactive console`` answered through a pseudo-terminal, and the "complete
or absent" promise of ``atomic_write`` when a write fails or is killed half way."""
from __future__ import annotations

import hashlib
import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, knowno, run_main
from knowno_drake.cli import build_parser

COMMANDS = build_parser().commands  # name -> its parser


def test_help_lists_every_command_and_each_command_its_options(capsys):
    res = knowno("--help")
    assert res.returncode == 0 and res.stderr == ""
    listed = set(re.findall(r"^    (\w+)", res.stdout, re.M))
    assert listed == set(COMMANDS), (listed, set(COMMANDS))
    for name, parser in COMMANDS.items():
        assert run_main([name, "--help"]) == 0
        text = capsys.readouterr().out
        assert text.startswith(f"usage: knowno {name}"), text[:80]
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in text, (name, flag)


def test_demo_with_one_episode_per_setting_reports_what_happened(tmp_path, capsys):
    from knowno_drake.demo import demo_scenarios

    out = tmp_path / "demo"
    assert run_main(["demo", "--episodes", "1", "--out", out]) == 0
    said = capsys.readouterr().out
    report, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    scenarios = [s for s, _ in demo_scenarios(1)]
    assert {s.setting for s in scenarios} == {"tabletop", "bimanual", "kitchen"}
    for i, s in enumerate(scenarios, 1):
        line = re.search(rf"^{re.escape(s.id)}: (asked|acted alone), plan success (yes|no), "
                         rf"task success (yes|no) -> (\S+)$", said, re.M)
        assert line, said
        asked, plan, task, recording = line.groups()
        assert Path(recording).stat().st_size > 100_000  # a self-contained Meshcat recording
        assert Path(recording).name in page
        # the report says the same: its summary row, the instruction, the episode's end
        assert f"| {i} | {s.id} | {'yes' if asked == 'asked' else 'no'} | {plan} | {task} |" in report
        assert f"**Instruction:** {s.instruction}" in report
        assert (f"Plan success: {plan}. Task success (final physical state): {task}." in report)
    assert report.count("Asked: \"") == said.count(": asked,")


def test_finetune_on_a_zero_minute_budget_checkpoints_and_exports_a_loadable_adapter(
        tmp_path, capsys, gguf_read_once):
    """The whole command on the smallest budget: the model loads, the budget stops training
    before its first step (at a checkpoint, to resume from), and the adapter is exported
    with its card. Training steps themselves are test_finetune.py's."""
    from planners.llm.backends import SHIPPED_ADAPTER, EmbeddedBackend, model_sha256

    shipped = SHIPPED_ADAPTER.read_bytes()
    run_dir = tmp_path / "ft"
    assert run_main(["finetune", "--out", run_dir, "--n-per-setting", "1", "--epochs", "1",
                     "--threads", "1", "--budget-minutes", "0"]) == 0
    assert "trained 0 of 2 steps on 4 decisions" in capsys.readouterr().out
    assert (run_dir / "checkpoint.pt").is_file()
    card = json.loads((run_dir / "adapter.json").read_text())
    adapter = run_dir / card["adapter"]
    assert card["adapter_sha256"] == hashlib.sha256(adapter.read_bytes()).hexdigest()
    assert card["base_model_sha256"] == model_sha256() and card["steps_done"] == 0
    assert card["config"]["n_per_setting"] == 1 and card["created_by"]["commit"]
    tuned = EmbeddedBackend(adapter_path=adapter)  # llama.cpp loads it as a LoRA adapter
    assert tuned.describe()["adapter_sha256"] == card["adapter_sha256"]
    tuned.close()
    assert SHIPPED_ADAPTER.read_bytes() == shipped  # no --install: the shipped one is untouched


def _read_until(fd: int, pattern: str, seen: list[str], timeout_s: float = 600) -> str:
    """Terminal output up to ``pattern`` (``seen`` collects all of it)."""
    deadline = time.monotonic() + timeout_s  # a hang guard, not a measurement
    while not re.search(pattern, "".join(seen)):
        assert time.monotonic() < deadline, "".join(seen)[-2000:]
        ready, _, _ = select.select([fd], [], [], 1.0)
        if ready:
            try:
                seen.append(os.read(fd, 65536).decode(errors="replace"))
            except OSError:  # the process closed the terminal
                break
    return "".join(seen)


def test_run_asks_at_the_terminal_and_reads_the_answer(tmp_path):
    """``knowno run --interactive console`` in a pseudo-terminal: the robot asks, a name not
    in the scene is refused and the question stays open, the label of the right option is
    taken, and the block ends in the bowl."""
    out = tmp_path / "run"
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "knowno_drake.cli", "run", "--station", "tabletop", "--objects",
         "blue block,green bowl,yellow block", "--instruction", "Put the blue block in the green bowl.",
         "--accept", "put the blue block in the green bowl", "--interactive", "console", "--out", str(out)],
        stdin=slave, stdout=slave, stderr=slave, cwd=ROOT, close_fds=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    os.close(slave)
    seen: list[str] = []
    try:
        text = _read_until(master, r"Your answer \(a label", seen)
        labels = dict(re.findall(r"^  ([A-E])\) (.+?)\r?$", text, re.M))
        right = next(k for k, o in labels.items() if o == "put the blue block in the green bowl")
        os.write(master, b"put the unicorn in the green bowl\n")
        _read_until(master, r"not an action in this scene[\s\S]*Your answer", seen)
        os.write(master, f"{right}\n".encode())
        text = _read_until(master, r"report: ", seen)
        assert proc.wait(timeout=600) == 0, text[-2000:]
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    assert "run: asked, plan success yes, task success yes" in text, text[-2000:]
    assert "Put the blue block in the green bowl." in (out / "report.md").read_text()
    assert f"Human answer: {right}: put the blue block in the green bowl" in (out / "report.md").read_text()


# --- atomic_write: complete or absent ------------------------------------------------------

WRITER = """
import os, resource, signal, sys, time
sys.path.insert(0, {root!r})
from calibration.atomic import atomic_write

path, how = sys.argv[1], sys.argv[2]
if how == "full":  # the disk fills half way: writes beyond 4 KiB fail (EFBIG)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
with atomic_write(path) as f:
    f.write("new\\n" * 500)
    f.flush()
    print("half written", flush=True)
    if how == "killed":
        time.sleep(3600)
    f.write("new\\n" * 100_000)
"""


@pytest.mark.parametrize("how", ["full", "killed"])
@pytest.mark.parametrize("existing", [True, False])
def test_atomic_write_failing_half_way_leaves_the_old_file_or_none(tmp_path, how, existing):
    target = tmp_path / "out.jsonl"
    if existing:
        target.write_text("old\n")
    script = tmp_path / "writer.py"
    script.write_text(WRITER.format(root=str(ROOT)))
    proc = subprocess.Popen([sys.executable, str(script), str(target), how],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "half written\n"
    if how == "killed":
        proc.send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (-signal.SIGKILL if how == "killed" else 1), err
    assert (target.read_text() if target.exists() else None) == ("old\n" if existing else None)
    others = {p.name for p in tmp_path.iterdir()} - {"out.jsonl", "writer.py"}
    if how == "full":  # a failure it sees: the temporary file is gone too
        assert "File too large" in err and others == set(), (err, others)
    else:  # a kill leaves only a hidden temporary file beside it, never a partial target
        assert all(n.startswith(".out.jsonl.") and n.endswith(".tmp") for n in others), others


@pytest.mark.parametrize("old, new", [
    (["collect", "--setting", "kitchen", "--scenarios", "{EX}"], "--tasks"),
    (["collect", "--setting", "kitchen", "--n", "1", "--save-scenarios", "{EX}"], "--save-tasks"),
    (["run", "--station", "kitchen", "--scenario", "{EX}"], "--tasks"),
    (["sim", "--station", "tabletop", "--scenario", "{EX}"], "--station-config"),
])
def test_the_former_flag_spellings_still_read_and_warn(old, new, tmp_path, capsys):
    """Each renamed option's old spelling reads the same value and says what to use now;
    the command then stops at the same check it would under the new spelling (an output
    that would overwrite the given file)."""
    from knowno_drake.cli import main

    given = tmp_path / "given.jsonl"
    given.write_text("")
    argv = [a.replace("{EX}", str(given)) for a in old]
    out = {"sim": ["--html", str(given)]}.get(argv[0], ["--out", str(given)])
    assert main(argv + out) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"knowno {argv[0]}: warning: {old[-2]} is deprecated; use {new}"
    assert len(err) == 2 and err[1].startswith(f"knowno {argv[0]}: error: "), err
