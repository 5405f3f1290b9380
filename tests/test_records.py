"""Record loading: every bad input is one message naming file, line and field."""
import json

import pytest

from calibration.errors import InputError
from calibration.records import dataset_sha256, load_records

GOOD = {"id": "t-1", "steps": [{"scores": {"A": 0.6, "B": 0.3, "C": 0.1}, "true": ["A"]}]}


def write(tmp_path, *lines):
    p = tmp_path / "recs.jsonl"
    p.write_text("\n".join(l if isinstance(l, str) else json.dumps(l) for l in lines) + "\n")
    return p


def with_step(**changes):
    rec = json.loads(json.dumps(GOOD))
    rec["steps"][0].update(changes)
    return rec


@pytest.mark.parametrize("line, message", [
    ("{not json", r"recs.jsonl:2: invalid JSON"),
    ({"steps": GOOD["steps"]}, r"recs.jsonl:2, field 'id': missing required field"),
    ({"id": "x", "steps": []}, r"field 'steps': 'steps' is empty"),
    (with_step(scores={"A": float("nan"), "B": 1.0}), r"field 'steps.0.scores'.*not a finite"),
    (with_step(scores={"A": -0.1, "B": 1.1}), r"field 'steps.0.scores'.*negative"),
    (with_step(scores={"A": 0.5, "B": 0.4}), r"sum to 0.9, not 1"),
    (with_step(true=[]), r"field 'steps.0'.*'true' is empty"),
    (with_step(true=["Z"]), r"'true' names unknown label.*Z"),
    (with_step(not_listed="Q"), r"'not_listed' names unknown"),
    ({**GOOD, "id": "t-1"}, r"recs.jsonl:2, field 'id': duplicate id 't-1' \(first on line 1\)"),
    (with_step(extra=1), r"field 'steps.0.extra'"),
    ("[1, 2]", r"expected a JSON object"),
])
def test_bad_line_is_named(tmp_path, line, message):
    with pytest.raises(InputError, match=message):
        load_records(write(tmp_path, GOOD, line))


def test_empty_and_missing_files(tmp_path):
    empty = tmp_path / "empty.jsonl"
    empty.write_text("\n\n")
    with pytest.raises(InputError, match="empty.jsonl: no records"):
        load_records(empty)
    with pytest.raises(InputError, match="cannot read"):
        load_records(tmp_path / "nope.jsonl")


def test_labels_are_arbitrary_strings_and_any_count(tmp_path):
    rec = {"id": "k", "steps": [{"scores": {"left arm": 0.7, "right arm": 0.3}, "true": ["right arm"]}]}
    (loaded,) = load_records(write(tmp_path, rec))
    assert loaded.nonconformity() == pytest.approx(0.7)


def test_unlabeled_records_load_only_for_prediction(tmp_path):
    p = write(tmp_path, {"id": "u", "steps": [{"scores": {"A": 1.0}}]})
    with pytest.raises(InputError, match="field 'steps.0.true': missing"):
        load_records(p)
    assert not load_records(p, labeled=False)[0].labeled


def test_hash_ignores_formatting(tmp_path):
    a = write(tmp_path, GOOD)
    b = tmp_path / "b.jsonl"
    b.write_text(json.dumps(GOOD, indent=None, separators=(", ", ": ")) + "\n\n")
    assert dataset_sha256(load_records(a)) == dataset_sha256(load_records(b))
