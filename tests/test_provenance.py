"""Provenance end to end: mixing provenances is an error naming both values; journals and
artifacts are validated before anything is touched or trusted. No LLM: records are built
directly and collect's labelling is injected."""
from __future__ import annotations

import functools
import hashlib
import json
import re
from pathlib import Path

import pytest

import knowno_drake.commands.collect as collect_command
from calibration.conformal import ConformalCalibrator
from calibration.errors import InputError
from calibration.provenance import check_same, common_provenance
from calibration.records import Record, load_records, parse_record
from calibration.synthetic import synthetic_records
from conftest import collect_fake, fake_label
from knowno_drake.cli import main
from knowno_drake.collect import collect, label_task
from knowno_drake.provenance import code_version
from knowno_drake.scenarios import sample, sorting
from knowno_drake.scenarios.io import write_tasks
from planners.actions import Action
from planners.llm.grammar import render_action
from planners.llm.mcqa import MCQAResult

A, B, C = "a" * 64, "b" * 64, "c" * 40
PROV = {"model": A, "adapter": None, "prompt_template": B, "options_mode": "grounded",
        "formulation": "options", "code": {"version": "0.1.0", "commit": C, "dirty": False}}
# key -> (another value, how the two values appear in messages)
OTHER = {
    "model": ("openai:gpt-4o", "aaaaaaaaaaaa", "openai:gpt-4o"),
    "adapter": (B, "None", "bbbbbbbbbbbb"),
    "prompt_template": (A, "bbbbbbbbbbbb", "aaaaaaaaaaaa"),
    "options_mode": ("generate", "grounded", "generate"),
    "formulation": ("letters", "options", "letters"),
    "code.commit": ("d" * 40, "cccccccccccc", "dddddddddddd"),
    "code.dirty": (True, "False", "True"),
}


def prov(key: str | None = None, value=None) -> dict:
    """PROV with ``key`` (dotted for code.*) set to ``value``."""
    p = json.loads(json.dumps(PROV))
    if key:
        *outer, last = key.split(".")
        (p[outer[0]] if outer else p)[last] = value
    return p


def records(n: int = 20, provenance: dict | None = PROV, seed: int = 0,
            changed: dict[int, dict | None] | None = None) -> list[Record]:
    """``n`` synthetic sorting records with ``provenance``, record i with ``changed[i]``."""
    changed = changed or {}
    out = []
    for i, r in enumerate(synthetic_records(n, seed=seed)):
        p = changed.get(i, provenance)
        meta = {"setting": "sorting", **({} if p is None else {"provenance": p})}
        out.append(Record(id=r.id, steps=r.steps, meta=meta))
    return out


def write(path: Path, recs: list[Record]) -> Path:
    path.write_text("".join(r.to_json_line() + "\n" for r in recs))
    return path


def fails(capsys, args: list[str], *needles: str, inputs=(), outputs=()) -> str:
    """``knowno ARGS`` exits 2 with one stderr error line holding every needle, leaving the
    inputs byte-identical and writing none of the outputs."""
    before = {p: p.read_bytes() for p in inputs}
    assert main(args) == 2
    errors = [l for l in capsys.readouterr().err.splitlines() if ": error: " in l]
    assert len(errors) == 1, errors
    for needle in needles:
        assert needle in errors[0], (needle, errors[0])
    assert {p: p.read_bytes() for p in inputs} == before
    assert not any(Path(p).exists() for p in outputs)
    return errors[0]


# --- calibrate -------------------------------------------------------------------------

MIXED = [(k, prov(k, v[0]), v[1], v[2]) for k, v in OTHER.items()] + [
    ("present vs absent", None, "it is model=aaaaaaaaaaaa", "but None in record"),
]


@pytest.mark.parametrize("key, other, first, second", MIXED, ids=[m[0] for m in MIXED])
def test_calibrate_refuses_mixed_records(tmp_path, capsys, key, other, first, second):
    path, out = write(tmp_path / "mixed.jsonl", records(changed={6: other})), tmp_path / "cal.json"
    field = "meta.provenance" if other is None else f"meta.provenance.{key}"
    fails(capsys, ["calibrate", str(path), "--epsilon", "0.2", "--out", str(out)],
          f"mixed.jsonl:7, field '{field}'", first, second, "(line 1)", "(line 7)",
          inputs=[path], outputs=[out])


def test_calibrate_stores_and_prints_the_common_provenance(tmp_path, capsys):
    path, out = write(tmp_path / "r.jsonl", records()), tmp_path / "cal.json"
    assert main(["calibrate", str(path), "--epsilon", "0.2", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["provenance"] == PROV
    printed = [l for l in capsys.readouterr().out.splitlines() if l.startswith("provenance:")]
    assert printed == ["provenance: model=aaaaaaaaaaaa adapter=None prompt_template=bbbbbbbbbbbb "
                       "options_mode=grounded formulation=options code.version=0.1.0 "
                       "code.commit=cccccccccccc code.dirty=False"]


def test_fit_in_code_refuses_mixed_records_naming_the_records():
    with pytest.raises(InputError, match=r"adapter is None in record 'synthetic-0-0' but "
                                         r"bbbbbbbbbbbb in record 'synthetic-0-6'"):
        ConformalCalibrator(0.2).fit(records(changed={6: prov("adapter", B)}))
    assert common_provenance(records(provenance=None)) is None


# --- predict ---------------------------------------------------------------------------

@pytest.fixture
def artifact(tmp_path):
    path = tmp_path / "cal.json"
    assert main(["calibrate", str(write(tmp_path / "cal.jsonl", records())), "--epsilon", "0.2",
                 "--out", str(path)]) == 0
    return path


@pytest.mark.parametrize("key", list(OTHER))
def test_predict_refuses_records_of_another_provenance(tmp_path, capsys, artifact, key):
    value, ours, theirs = OTHER[key]
    path, out = write(tmp_path / "new.jsonl", records(provenance=prov(key, value))), tmp_path / "s"
    fails(capsys, ["predict", str(path), "--calibration", str(artifact), "--out", str(out)],
          f"provenance differs: {key} is {ours} in {artifact} but {theirs} in {path}",
          inputs=[path, artifact], outputs=[out])


def test_predict_refuses_records_without_provenance_and_accepts_matching(tmp_path, capsys,
                                                                         artifact):
    bare, out = write(tmp_path / "bare.jsonl", records(provenance=None)), tmp_path / "s.jsonl"
    fails(capsys, ["predict", str(bare), "--calibration", str(artifact), "--out", str(out)],
          "it is model=aaaaaaaaaaaa", f"but None in {bare}", inputs=[bare], outputs=[out])
    same = write(tmp_path / "same.jsonl", records(seed=1))
    assert main(["predict", str(same), "--calibration", str(artifact), "--out", str(out)]) == 0
    assert len(out.read_text().splitlines()) == 20


def test_check_same_names_absent_provenance_and_compares_only_the_keys_asked():
    with pytest.raises(InputError, match="it is None in x but model=aaaaaaaaaaaa"):
        check_same(None, PROV, expected_from="x", got_from="y")
    check_same(PROV, prov("adapter", B), expected_from="x", got_from="y", keys=["model"])


# --- evaluate --------------------------------------------------------------------------

def _evaluate(cal: Path, test: Path, out: Path) -> list[str]:
    return ["evaluate", "--setting", "sorting", "--records", str(cal), "--test-records", str(test),
            "--epsilon", "0.2", "--methods", "knowno", "--no-physics", "--executor", "serial",
            "--baselines", "none", "--out", str(out)]


@pytest.mark.parametrize("key", ["adapter", "code.dirty"])
def test_evaluate_refuses_test_records_of_another_provenance(tmp_path, capsys, key):
    value, ours, theirs = OTHER[key]
    cal = write(tmp_path / "cal.jsonl", records())
    test = write(tmp_path / "test.jsonl", records(provenance=prov(key, value), seed=1))
    out = tmp_path / "o"
    fails(capsys, _evaluate(cal, test, out),
          f"provenance differs: {key} is {ours} in {cal} but {theirs} in {test}",
          inputs=[cal, test], outputs=[out])


def test_evaluate_refuses_mixed_calibration_records_and_accepts_matching(tmp_path, capsys):
    mixed = write(tmp_path / "mixed.jsonl", records(changed={6: prov("model", "openai:gpt-4o")}))
    test = write(tmp_path / "test.jsonl", records(seed=1))
    fails(capsys, _evaluate(mixed, test, tmp_path / "o"), "mixed.jsonl:7", "openai:gpt-4o",
          inputs=[mixed, test], outputs=[tmp_path / "o"])
    cal = write(tmp_path / "cal.jsonl", records())
    assert main(_evaluate(cal, test, tmp_path / "o")) == 0


def test_evaluate_refuses_a_baseline_calibrated_on_fields_of_another_provenance(tmp_path, capsys):
    """CP with RawProb calibrated on sentence scores of one code version is not tested on
    another's; with one provenance on both sides it runs."""
    later = prov("code.commit", "d" * 40)
    cal = write(tmp_path / "cal.jsonl", with_rawprob(records(40), later))
    test = write(tmp_path / "test.jsonl", with_rawprob(records(seed=1), None))
    args = _evaluate(cal, test, tmp_path / "o")
    args[args.index("knowno")] = "knowno,rawprob"
    fails(capsys, args, "provenance differs: code.commit is dddddddddddd", "meta.baselines.rawprob",
          inputs=[cal, test], outputs=[tmp_path / "o"])
    write(test, with_rawprob(records(seed=1), later))
    assert main(args) == 0


# --- collect ---------------------------------------------------------------------------

def cli_collect(monkeypatch, out: Path, label, *extra: str) -> int:
    monkeypatch.setattr(collect_command, "collect", functools.partial(collect, label=label))
    return main(["collect", "--setting", "sorting", "--executor", "serial", "--baselines", "none",
                 "--out", str(out), *(extra or ("--n", "3"))])


@pytest.mark.parametrize("key", list(OTHER))
def test_collect_refuses_to_resume_a_journal_of_another_provenance(tmp_path, capsys,
                                                                  monkeypatch, key):
    value, ours, theirs = OTHER[key]
    out = tmp_path / "rec.jsonl"
    assert collect_fake(out, fake_label(PROV), n=2) == 2
    before = out.read_bytes()
    assert cli_collect(monkeypatch, out, fake_label(prov(key, value))) == 2
    error = [l for l in capsys.readouterr().err.splitlines() if ": error: " in l]
    assert error == [f"knowno collect: error: provenance differs: {key} is {ours} in {out} but "
                     f"{theirs} in the new record 'sorting-0-2'"]
    assert out.read_bytes() == before


def test_collect_refuses_new_records_with_provenance_on_an_old_journal(tmp_path):
    out = tmp_path / "rec.jsonl"
    collect_fake(out, fake_label(None), n=2)
    before = out.read_bytes()
    with pytest.raises(InputError, match=f"it is None in {out} but model=aaaaaaaaaaaa"):
        collect_fake(out, fake_label(PROV))
    assert out.read_bytes() == before


def test_collect_new_journal_follows_its_first_record(tmp_path):
    out, calls = tmp_path / "rec.jsonl", iter([PROV, PROV, prov("formulation", "letters")])

    def label(task):
        return fake_label(next(calls))(task)

    with pytest.raises(InputError, match="formulation is options in the new record "
                                         "'sorting-0-0' but letters in the new record 'sorting-0-2'"):
        collect_fake(out, label)
    assert [r.id for r in load_records(out)] == ["sorting-0-0", "sorting-0-1"]


def test_collect_resumes_a_journal_of_the_same_provenance(tmp_path):
    out = tmp_path / "rec.jsonl"
    assert collect_fake(out, fake_label(PROV), n=2) == 2
    assert collect_fake(out, fake_label(PROV), n=3) == 1
    assert common_provenance(load_records(out), str(out)) == PROV


def sorting_mcqa(*, setting, objects, history, seed, **kw):
    """A real MCQAResult with uniform scores: each unmoved item on either plate."""
    actions = {f"{o}>{p}": Action((o,), p) for o in objects
               if not any(f"the {o} " in h for h in history) for p in sorting.PLACES}
    actions["none"] = None
    return MCQAResult(setting=setting, prompt="p", prompt_sha256=hashlib.sha256(b"p").hexdigest(),
                      options={k: render_action(a, setting) if a else "an option not listed here"
                               for k, a in actions.items()},
                      actions=actions, not_listed="none",
                      scores={k: 1 / len(actions) for k in actions}, options_mode="grounded",
                      formulation="options", backend={"model_sha256": A, "adapter_sha256": None})


def test_collected_records_carry_provenance_code_version_and_sampler_seed(tmp_path, monkeypatch):
    label = functools.partial(label_task, mcqa=sorting_mcqa)
    sampled = tmp_path / "sampled.jsonl"
    assert cli_collect(monkeypatch, sampled, label, "--n", "2", "--seed", "5") == 0
    recs = load_records(sampled)
    first = sorting_mcqa(setting="sorting", objects=["x"], history=[], seed=0)
    assert all(r.provenance == {**first.provenance, "code": code_version()} for r in recs)
    assert {r.meta["sampler_seed"] for r in recs} == {5}
    assert max(len(r.steps) for r in recs) > 1  # a multi-step record has one provenance
    scenarios, listed = tmp_path / "s.jsonl", tmp_path / "listed.jsonl"
    write_tasks(scenarios, sample("sorting", 1, 5))
    assert cli_collect(monkeypatch, listed, label, "--tasks", str(scenarios)) == 0
    assert load_records(listed)[0].meta["sampler_seed"] is None


# --- the journal is validated before it is touched --------------------------------------

def test_a_last_line_without_newline_is_kept(tmp_path):
    out = tmp_path / "rec.jsonl"
    collect_fake(out, fake_label(PROV), n=2)
    out.write_bytes(out.read_bytes().rstrip(b"\n"))
    assert collect_fake(out, fake_label(PROV)) == 1
    assert [r.id for r in load_records(out)] == ["sorting-0-0", "sorting-0-1", "sorting-0-2"]


def test_a_torn_last_line_is_dropped_and_reported(tmp_path, capsys):
    out = tmp_path / "rec.jsonl"
    collect_fake(out, fake_label(PROV), n=1)
    with open(out, "a") as f:
        f.write('{"id": "sorting-0-1", "ste')
    assert collect_fake(out, fake_label(PROV)) == 2
    assert f"{out}:2: dropped a torn last line" in capsys.readouterr().err
    assert [r.id for r in load_records(out)] == ["sorting-0-0", "sorting-0-1", "sorting-0-2"]


@pytest.mark.parametrize("content, message", [
    (bytes(range(256)), "not a text file"),
    (b"# my notes\nnot a journal\n", "rec.jsonl:1: invalid JSON"),
    (b"notes without a newline", "rec.jsonl:1: invalid JSON"),
    (b'{"id": "x"}\n{"id": "torn', "rec.jsonl:1, field 'steps': missing"),
])
def test_a_file_that_is_not_a_journal_is_refused_untouched(tmp_path, capsys, content, message):
    out = tmp_path / "rec.jsonl"
    out.write_bytes(content)
    fails(capsys, ["collect", "--setting", "sorting", "--n", "1", "--baselines", "none",
                   "--out", str(out)], message, inputs=[out])


def test_a_failed_run_leaves_no_file(tmp_path, capsys, monkeypatch):
    def broken(task):
        raise InputError("cannot reach the backend", field="backend")

    out = tmp_path / "new" / "rec.jsonl"
    assert cli_collect(monkeypatch, out, broken) == 2
    assert "cannot reach the backend" in capsys.readouterr().err
    assert not out.exists()


# --- artifacts are validated -------------------------------------------------------------

@pytest.mark.parametrize("field, raw, message", [
    ("qhat", "NaN", "finite number"),
    ("qhat", "-5", "greater than or equal to 0"),
    ("qhat", "7", "less than or equal to 1"),
    ("qhat", "Infinity", "finite number"),
    ("qhat", '"0.5"', "valid number"),
    ("epsilon", "3", "less than 1"),
    ("n", "-3", "greater than or equal to 1"),
    ("method", '"magic"', "unknown conformal method 'magic'"),
    ("epsilon_hat", "0.5", "exceeds epsilon"),
    ("provenance", '{"model": "m"}', "missing required field"),
])
def test_an_invalid_artifact_is_named_by_file_and_field(tmp_path, capsys, artifact, field, raw,
                                                        message):
    data = json.loads(artifact.read_text())
    data[field] = "@@"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data).replace('"@@"', raw))
    records_file, out = write(tmp_path / "r.jsonl", records()), tmp_path / "s.jsonl"
    where = "provenance.adapter" if field == "provenance" else field
    fails(capsys, ["predict", str(records_file), "--calibration", str(bad), "--out", str(out)],
          f"bad.json, field '{where}': ", message, inputs=[bad], outputs=[out])


def test_record_provenance_is_validated(tmp_path):
    path = write(tmp_path / "r.jsonl", records(n=2))
    path.write_text(path.read_text().replace('"dirty":false', '"dirty":"yes"', 1))
    with pytest.raises(InputError, match=r"r.jsonl:1, field 'meta': 'provenance.code.dirty'"):
        load_records(path)


def with_rawprob(recs: list[Record], provenance: dict | None) -> list[Record]:
    """The records with a ``rawprob`` field (their scores), computed at ``provenance``
    (None: with the scores, no meta.baselines entry)."""
    out = []
    for r in recs:
        steps = [{**s.model_dump(exclude_none=True), "rawprob": dict(s.scores)} for s in r.steps]
        meta = dict(r.meta)
        if provenance is not None:
            meta["baselines"] = {"rawprob": provenance}
        out.append(Record.model_validate({"id": r.id, "steps": steps, "meta": meta}))
    return out


def test_a_baseline_field_has_its_own_provenance_and_calibration_checks_it():
    """meta.baselines gives a field its own provenance; calibrating a baseline on fields of
    two provenances is refused naming the key, while the scores' methods ignore it."""
    later = prov("code.commit", "d" * 40)
    recs = with_rawprob(records(40), later)
    assert recs[0].field_provenance("rawprob") == later
    assert recs[0].field_provenance("scores") == recs[0].field_provenance("ensemble") == PROV
    artifact = ConformalCalibrator(0.15, 0.01, "rawprob").fit(recs)
    assert artifact.provenance == later
    mixed = recs[:20] + with_rawprob(records(40)[20:], None)
    with pytest.raises(InputError, match="code.commit is dddddddddddd .* but cccccccccccc"):
        ConformalCalibrator(0.15, 0.01, "rawprob").fit(mixed)
    assert ConformalCalibrator(0.15, 0.01, "knowno").fit(mixed).provenance == PROV


@pytest.mark.parametrize("baselines, needle", [
    ({"scores": PROV}, "unknown field(s) ['scores']"),
    ({"ensemble": PROV}, "names 'ensemble', which a step lacks"),
    ({"rawprob": {**PROV, "code": {"commit": C}}}, "meta.baselines.rawprob"),
    (["rawprob"], "must map baseline fields to provenances"),
])
def test_bad_meta_baselines_are_named(baselines, needle):
    (r,) = with_rawprob(records(1), None)
    line = json.dumps({**json.loads(r.to_json_line()), "meta": {**r.meta, "baselines": baselines}})
    with pytest.raises(InputError, match=re.escape(needle)):
        parse_record(line, path="x.jsonl", line=1)
