"""`knowno calibrate / predict / sweep` end to end, and their handling of bad input."""
import json

import pytest
from scipy.stats import beta

from calibration.synthetic import synthetic_records
from conftest import EXAMPLE, knowno
from knowno_drake.cli import main


def test_calibrate_predict_roundtrip(tmp_path, capsys):
    cal = tmp_path / "cal.json"
    assert main(["calibrate", str(EXAMPLE), "--epsilon", "0.15", "--delta", "0.01", "--out", str(cal)]) == 0
    art = json.loads(cal.read_text())
    assert set(art) == {"qhat", "epsilon", "delta", "epsilon_hat", "n", "method", "score_field", "truth",
                        "coverage_guarantee", "dataset_sha256", "created_by", "provenance",
                        "act_risk", "act_threshold", "by", "groups"}
    assert art["act_risk"] is None and art["act_threshold"] is None and art["groups"] is None
    assert art["n"] == 300 and art["provenance"] is None  # synthetic records have none
    # eq. 2 by hand: the largest v with Beta^-1_{301-v, v}(0.01) >= 0.85, eps_hat = v / 301
    v = max(v for v in range(1, 301) if beta.ppf(0.01, 301 - v, v) >= 0.85)
    assert art["epsilon_hat"] == pytest.approx(v / 301, abs=1e-12) and art["epsilon_hat"] < 0.15
    assert "eps_hat=" in capsys.readouterr().out
    sets = tmp_path / "sets.jsonl"
    assert main(["predict", str(EXAMPLE), "--calibration", str(cal), "--out", str(sets)]) == 0
    lines = [json.loads(l) for l in sets.read_text().splitlines()]
    assert len(lines) == 300 and set(lines[0]) == {"id", "steps", "help", "covered"}
    # in sample, qhat is the k-th smallest of 300 distinct scores, k = ceil(301 (1 - v/301)):
    # exactly k records are covered
    assert sum(l["covered"] for l in lines) == 301 - v
    assert "coverage=" in capsys.readouterr().out


def test_risk_controlled_acting_end_to_end(tmp_path, capsys):
    cal = tmp_path / "risk.json"
    assert main(["calibrate", str(EXAMPLE), "--epsilon", "0.2", "--delta", "0.01", "--method", "risk",
                 "--out", str(cal)]) == 0
    art = json.loads(cal.read_text())
    out = capsys.readouterr().out
    assert art["method"] == "risk" and art["act_risk"] == 0.1 and 0 < art["act_threshold"] < 1
    assert f"scoring >= {art['act_threshold']:.4g} (tau)" in out and "Learn-then-Test" in out
    sets = tmp_path / "sets.jsonl"
    assert main(["predict", str(EXAMPLE), "--calibration", str(cal), "--out", str(sets)]) == 0
    lines = [json.loads(l) for l in sets.read_text().splitlines()]
    records = [json.loads(l) for l in EXAMPLE.read_text().splitlines()]
    for line, rec in zip(lines, records):
        scores = rec["steps"][0]["scores"]
        top = max(scores, key=scores.get)
        if scores[top] >= art["act_threshold"] and top != rec["steps"][0]["not_listed"]:
            assert line["steps"][0] == {"set": [top], "help": False}
    assert f"tau={art['act_threshold']:.6g}" in capsys.readouterr().out
    assert main(["sweep", str(EXAMPLE), "--epsilons", "0.1,0.2", "--methods", "knowno,risk",
                 "--out", str(tmp_path / "sweep")]) == 0
    rows = (tmp_path / "sweep" / "sweep.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[3].startswith("risk,0.1,") and "act_threshold" in rows[0]


def test_sweep_writes_csv_and_plots(tmp_path):
    assert main(["sweep", str(EXAMPLE), "--epsilons", "0.05:0.3:0.05", "--methods", "knowno,simple,nohelp",
                 "--out", str(tmp_path)]) == 0
    rows = (tmp_path / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("method,epsilon,task_success") and len(rows) == 1 + 6 + 6 + 1
    for png in ("success_vs_set_size.png", "success_vs_help.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, message", [
    (["calibrate", "{bad}", "--epsilon", "0.1"], "bad.jsonl:2: invalid JSON"),
    (["calibrate", "{good}", "--epsilon", "1.5"], "--epsilon: must be a number strictly between 0 and 1"),
    (["calibrate", "{small}", "--epsilon", "0.01"], "too few for epsilon=0.01: need at least 99"),
    (["calibrate", "{small}", "--epsilon", "0.1", "--delta", "0.01"], "need at least 44"),
    (["predict", "{good}", "--calibration", "{bad}"], "bad.jsonl"),
    (["sweep", "{good}", "--methods", "knowno,magic"], "unknown method(s) ['magic']"),
    (["sweep", "{good}", "--epsilons", "0.1:x"], "cannot read epsilons"),
    (["sweep", "{good}", "--methods", "ensemble"], "needs the step field 'ensemble'"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, args, message):
    good = tmp_path / "good.jsonl"
    good.write_text(EXAMPLE.read_text())
    small = tmp_path / "small.jsonl"
    small.write_text("".join(r.to_json_line() + "\n" for r in synthetic_records(20)))
    bad = tmp_path / "bad.jsonl"
    bad.write_text(EXAMPLE.read_text().splitlines()[0] + "\n{oops\n")
    out = tmp_path / "out"
    args = [a.format(bad=bad, good=good, small=small) for a in args] + ["--out", str(out)]
    res = knowno(*args)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())

