"""Bad input never costs data (issue 12): every command x every class of bad input.

Each case asserts the exit status (2 bad input, 3 the LLM backend failed), exactly one line
on stderr naming the file or field, no traceback, every input byte-identical afterwards and
no output file (or the previous one unchanged). The LLM server faults come from a fault
server on 127.0.0.1 started here. Cases run in-process through ``knowno_drake.cli.main``
(an uncaught exception fails the test: that is the traceback check); a few run the real
``knowno`` process to check the exit status and stderr end to end.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import socketserver
import tempfile
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from calibration.errors import InputError, redact, register_secret
from calibration.records import load_records, parse_record
from calibration.synthetic import synthetic_records
from conftest import (EXAMPLE, RECORDS, artifact_text, free_port, knowno, parsed_share, require,
                      run_main)
from knowno_drake.scenarios import sample
from knowno_drake.scenarios.io import read_tasks, write_tasks


# --- the LLM fault server ---------------------------------------------------------------

GOOD_TOP = {" A": -0.5, " B": -1.5, " C": -2.0, " D": -3.0, " E": -4.0, " Yes": -0.4, " No": -1.2}


def _completion(top) -> bytes:
    return json.dumps({"choices": [{"text": " A", "logprobs": {"top_logprobs": [top]}}]}).encode()


def _http(body: bytes, status: str = "200 OK", length: int | None = None) -> bytes:
    return (f"HTTP/1.1 {status}\r\nContent-Type: application/json\r\nConnection: close\r\n"
            f"Content-Length: {len(body) if length is None else length}\r\n\r\n").encode() + body


REPLIES = {  # the first path segment of the URL picks the reply
    "ok": _http(_completion(GOOD_TOP)),
    "positive": _http(_completion({k: 5.0 for k in GOOD_TOP})),
    "nan": _http(_completion({k: "@" for k in GOOD_TOP}).replace(b'"@"', b"NaN")),
    "inf": _http(_completion({k: "@" for k in GOOD_TOP}).replace(b'"@"', b"Infinity")),
    "neginf": _http(_completion({k: "@" for k in GOOD_TOP}).replace(b'"@"', b"-Infinity")),
    "string": _http(_completion({k: str(v) for k, v in GOOD_TOP.items()})),
    "null": _http(_completion({k: None for k in GOOD_TOP})),
    "list": _http(_completion([[k, v] for k, v in GOOD_TOP.items()])),
    "missing": _http(_completion({" Z": -0.1})),
    "choices": _http(b'{"choices": "none"}'),
    "notjson": _http(b"<html>busy</html>"),
    "short": _http(_completion(GOOD_TOP), length=len(_completion(GOOD_TOP)) + 500),
    "garbage": b"SSH-2.0-OpenSSH_9.6\r\nnot HTTP at all\r\n",
    "e500": _http(b'{"error": "boom"}', status="500 Internal Server Error"),
    "drip": _http(_completion(GOOD_TOP)),  # sent one byte a second
    "echo": _http(json.dumps({"choices": [{"logprobs": {"text_offset": [0, 3],
                                                        "token_logprobs": [None, 2.5]}}]}).encode()),
    "echolen": _http(json.dumps({"choices": [{"logprobs": {"text_offset": [0, 3],
                                                           "token_logprobs": [None]}}]}).encode()),
    "textnum": _http(b'{"choices": [{"text": 5}]}'),
    "array": _http(b"[1, 2]"),
}
DRIP_MAX_BYTES = 30  # a drip ends after this many bytes (the test's bound on the server)
DRIPPED: list[int] = []  # bytes each drip connection sent before the client hung up


class _FaultServer(socketserver.ThreadingTCPServer):
    daemon_threads = True
    allow_reuse_address = True


def _handler(stop: threading.Event):
    class Handler(socketserver.BaseRequestHandler):
        def handle(self):
            self.request.settimeout(5)
            data = b""
            try:
                while b"\r\n\r\n" not in data:
                    chunk = self.request.recv(65536)
                    if not chunk:
                        return
                    data += chunk
                head, _, body = data.partition(b"\r\n\r\n")
                length = next((int(line.split(b":")[1]) for line in head.split(b"\r\n")
                               if line.lower().startswith(b"content-length:")), 0)
                while len(body) < length:
                    body += self.request.recv(65536)
                mode = head.split(b" ")[1].decode().strip("/").split("/")[0]
                reply = REPLIES.get(mode, _http(b"{}", status="404 Not Found"))
                if mode == "drip":
                    DRIPPED.append(0)
                    for i in range(min(len(reply), DRIP_MAX_BYTES)):
                        if stop.wait(1.0 if i else 0):
                            return
                        self.request.sendall(reply[i:i + 1])
                        DRIPPED[-1] += 1
                    return
                self.request.sendall(reply)
            except OSError:
                pass
    return Handler


@pytest.fixture(scope="module")
def llm_server():
    """``http://127.0.0.1:PORT``; ``/MODE`` under it answers with ``REPLIES[MODE]``."""
    stop = threading.Event()
    server = _FaultServer(("127.0.0.1", 0), _handler(stop))
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05},
                              daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        stop.set()
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


# --- the files the cases use ------------------------------------------------------------

def backend_yaml(url: str) -> str:
    return f"kind: openai\nbase_url: {url}\nmodel: m\ntimeout_s: 3\nretries: 1\n"


def _obj(row):
    return row["state"]["objects"]["banana"]


# Execution-cache lines, each one change to a good line, and what refusing them must say.
CACHE_LINES = {
    "CACHESTR": lambda r: _obj(r).update(position="0.1, 0.2, 0.3"),
    "CACHENULL": lambda r: _obj(r).update(position=None),
    "CACHEZROW": lambda r: _obj(r).update(z_row=[1.0]),
    "CACHEPOS2": lambda r: _obj(r).update(position=[0.1, 0.2]),
    "CACHENAN": lambda r: _obj(r).update(position=[float("nan"), 0.1, 0.0]),
    "CACHEHELD": lambda r: _obj(r).update(held_by=5),
    "CACHENOSTATE": lambda r: r.pop("state"),
    "CACHENOCODE": lambda r: r.pop("code"),
    "CACHEMOVEDGONE": lambda r: r["state"]["objects"].pop("banana"),
    "CACHESTATION": lambda r: r["state"].update(station="moon"),
    "CACHEUNKNOWN": lambda r: r["state"]["objects"].update(unicorn=_obj(r)),
    "CACHEDUP": lambda r: _obj(r).update(position=[0.5, 0.1, 0.0]),  # then the good line again
}
CACHE_NEEDLES = {
    "CACHESTR": ["field 'state.objects.banana.position': Input should be a valid list"],
    "CACHENULL": ["field 'state.objects.banana.position': Input should be a valid list"],
    "CACHEZROW": ["field 'state.objects.banana.z_row': List should have at least 3 items"],
    "CACHEPOS2": ["field 'state.objects.banana.position': List should have at least 3 items"],
    "CACHENAN": ["field 'state': object 'banana' has a non-finite pose, and the run did not fail"],
    "CACHEHELD": ["field 'state.objects.banana.held_by': Input should be 'left', 'right' or ''"],
    "CACHENOSTATE": ["field 'state': missing required field"],
    "CACHENOCODE": ["field 'code': missing required field"],
    "CACHEMOVEDGONE": ["the state has no 'banana', which its actions move"],
    "CACHESTATION": ["field 'state.station': unknown station 'moon'"],
    "CACHEUNKNOWN": ["field 'state.objects': unknown object 'unicorn'"],
    "CACHEDUP": ["cachedup.jsonl:2, field 'state': key", "has another state than on line 1"],
}


@pytest.fixture()
def files(tmp_path):
    """Input files by name, written once per test (``{NAME}`` in a case's arguments)."""
    scen = sample("kitchen", 2, 0)
    f = {
        "R": EXAMPLE.read_text(),
        "SMALL": "".join(r.to_json_line() + "\n" for r in synthetic_records(1)),
        "CAL": artifact_text(),
        "S": "".join(json.dumps(s.to_dict()) + "\n" for s in scen),
        "EMPTY": "",
        "BADUTF": b'{"id": "a\xff\xfe"}\n',
        "DEEP": "[" * 100_000 + "\n",
        "DEEPYAML": "a: " + "[" * 5000 + "\n",
        "BOOL": json.dumps({"id": "b", "steps": [{"scores": {"A": True, "B": False},
                                                 "true": ["A"]}]}) + "\n",
        "METANAN": json.dumps({**json.loads(EXAMPLE.read_text().splitlines()[0]),
                               "meta": {"x": [1, float("nan")]}}) + "\n",
        "TORN": EXAMPLE.read_text().splitlines()[0] + '\n{"id": "torn", "ste',
        "BIN": bytes(range(256)) * 4,
        "PROMPT": "We: Which option?\nYou:",
        "HUGEINT": '{"id": "x", "steps": [{"scores": {"A": 1' + "0" * 5000 + "}}]}\n",
        "BADYAML": "kind: openai\nbase_url: [\n",
        "ALIAS": "- &one\n  id: kitchen-x\n  setting: kitchen\n  objects: [Coke, apple]\n"
                 "  instruction: Bring me a Coke\n  category: single_label\n"
                 "  acceptable: [{object: Coke, target: pick-up}]\n- *one\n",
    }
    for name, xy in (("POS3", [0.1, 0.2, 0.3]), ("POSNAN", [float("nan"), 0.2]),
                     ("POSSTR", "0.1, 0.2")):  # a scenario's meta.positions, bad
        item = scen[0].to_dict()
        f[name] = json.dumps({**item, "meta": {**item.get("meta", {}),
                                               "positions": {scen[0].objects[0]: xy}}}) + "\n"
    good = next(row for row in map(json.loads, (RECORDS / "bimanual-cal.executions.jsonl").read_text().splitlines())
                if row["id"] == "bimanual-0-0")  # it moves the banana (workers write lines as they finish)
    for name, change in CACHE_LINES.items():  # execution-cache lines, bad
        row = json.loads(json.dumps(good))
        change(row)
        f[name] = json.dumps(row) + "\n" + (json.dumps(good) + "\n" if name == "CACHEDUP" else "")
    block = "station: tabletop\nobjects:\n- name: red block\n"
    f.update({  # station configs for sim --station-config, bad
        "SIMNAN": block + "  position: [.nan, .nan]\n",
        "SIMINF": block + "  position: [.inf, 0.1]\n",
        "SIMMASS": block + "  mass: .inf\n",
        "SIMPLATE": "station: tabletop\nobjects:\n- name: red bowl\n  position: [0.5, 0.27]\n",
        "SIMSTEP": "station: tabletop\ndrake:\n  plant_config:\n    time_step: -1\n",
        "SIMPOSE": "station: tabletop\ndrake:\n  directives:\n  - add_model:\n      name: x\n"
                   "      file: package://knowno_drake/objects/red_block.sdf\n"
                   "      default_free_body_pose: {red_block: {translation: [.nan, 0, 0]}}\n",
        "SIMPKG": "station: tabletop\ndrake:\n  directives:\n  - add_model:\n      name: box\n"
                  "      file: package://drake_models/ycb/sdf/003_cracker_box.sdf\n",
    })
    suffix = {"S": ".jsonl", "CAL": ".json", "DEEPYAML": ".yaml", "PROMPT": ".txt",
              "BADYAML": ".yaml", "ALIAS": ".yaml",
              **{k: ".yaml" for k in ("SIMNAN", "SIMINF", "SIMMASS", "SIMPLATE", "SIMSTEP", "SIMPOSE", "SIMPKG")}}
    paths = {}
    for name, content in f.items():
        p = tmp_path / f"{name.lower()}{suffix.get(name, '.jsonl')}"
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        paths[name] = p
    paths["SYAML"] = tmp_path / "s.yaml"
    write_tasks(paths["SYAML"], scen)
    paths["DIR"] = tmp_path / "adir"
    paths["DIR"].mkdir()
    (paths["DIR"] / "keep.txt").write_text("kept\n")
    paths["OUT"] = tmp_path / "out.json"          # a file output that must not appear
    paths["OUTDIR"] = tmp_path / "outdir"         # a directory output that must not appear
    paths["RUNDIR"] = tmp_path / "rundir"         # a directory whose report.md is a scenario
    paths["RUNDIR"].mkdir()
    write_tasks(paths["RUNDIR"] / "report.md", scen[:1])
    return paths


@pytest.fixture(scope="module")
def unwritable():
    """A directory this process cannot create files in."""
    if os.geteuid() != 0:
        d = Path(tempfile.mkdtemp())
        d.chmod(0o500)
        yield d
        d.chmod(0o700)
        d.rmdir()
        return
    for d in (Path("/sys"), Path("/proc")):
        try:
            fd, probe = tempfile.mkstemp(dir=d)
        except OSError:
            yield d
            return
        os.close(fd)
        os.unlink(probe)
    require(False, "no unwritable directory for root here")


def snapshot(root: Path) -> dict:
    return {p: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def check_fails(capsys, tmp_path, argv, status, *needles, forbid=()):
    """``knowno argv`` exits ``status`` with one stderr line containing ``needles`` (and
    none of ``forbid``), nothing on stdout; no file under tmp_path changed, none appeared
    (the fixture's files are the inputs)."""
    capsys.readouterr()
    before = snapshot(tmp_path)
    code = run_main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == status, err
    assert len(lines) == 1, err
    assert lines[0].startswith("knowno "), err
    for needle in needles:
        assert needle in lines[0], (needle, err)
    for bad in forbid:
        assert bad not in err, (bad, err)
    assert out == "", out
    assert "Traceback" not in err
    assert snapshot(tmp_path) == before, "an input changed or an output appeared"
    return lines[0]


def expand(args, files, extra=None):
    subs = {**{k: str(v) for k, v in files.items()}, **(extra or {})}
    return [a.format(**subs) for a in args]


# --- the table: command x class of bad input ----------------------------------------------

# (id, arguments, exit status, text the one stderr line must contain)
CASES = [
    # an output that is one of the command's inputs
    ("calibrate-out-is-input", ["calibrate", "{R}", "--epsilon", "0.15", "--out", "{R}"], 2,
     ["would overwrite the records input"]),
    ("predict-out-is-records", ["predict", "{R}", "--calibration", "{CAL}", "--out", "{R}"], 2,
     ["would overwrite the records input"]),
    ("predict-out-is-artifact", ["predict", "{R}", "--calibration", "{CAL}", "--out", "{CAL}"], 2,
     ["would overwrite the calibration input"]),
    ("sim-html-is-scenario", ["sim", "--station", "tabletop", "--station-config", "{S}", "--html", "{S}"],
     2, ["--html would overwrite the station config input"]),
    ("collect-out-is-scenarios", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                  "--out", "{S}"], 2, ["would overwrite the tasks input"]),
    ("collect-save-is-scenarios", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                   "--save-tasks", "{S}", "--out", "{OUT}"], 2,
     ["--save-tasks would overwrite the tasks input"]),
    ("collect-save-is-out", ["collect", "--setting", "kitchen", "--n", "1", "--save-tasks",
                             "{R}", "--out", "{R}"], 2, ["--save-tasks would overwrite"]),
    ("evaluate-writes-over-scenarios", ["evaluate", "--setting", "kitchen", "--tasks",
                                        "{DIR}/records.jsonl", "--epsilon", "0.2",
                                        "--calibrate-on", "1", "--out", "{DIR}"], 2,
     ["records.jsonl inside it"]),
    # a directory where a file is expected, a file where a directory is
    ("calibrate-out-is-input-spelled-otherwise", ["calibrate", "{R}", "--epsilon", "0.15", "--out",
                                                  "{DIR}/../r.jsonl"], 2, ["would overwrite the records input"]),
    ("calibrate-out-is-dir", ["calibrate", "{R}", "--epsilon", "0.15", "--out", "{DIR}"], 2,
     ["adir: --out must be a file, but this is a directory"]),
    ("predict-out-is-dir", ["predict", "{R}", "--calibration", "{CAL}", "--out", "{DIR}"], 2,
     ["must be a file"]),
    ("sim-html-is-dir", ["sim", "--station", "tabletop", "--html", "{DIR}"], 2,
     ["--html must be a file"]),
    ("collect-out-is-dir", ["collect", "--setting", "kitchen", "--n", "1", "--out", "{DIR}"], 2,
     ["must be a file"]),
    ("sweep-out-is-file", ["sweep", "{R}", "--out", "{CAL}"], 2,
     ["cal.json: --out must be a directory, but this is a file"]),
    ("evaluate-out-is-file", ["evaluate", "--setting", "kitchen", "--records", "{R}",
                              "--epsilon", "0.2", "--calibrate-on", "100", "--no-physics",
                              "--out", "{CAL}"], 2, ["must be a directory"]),
    ("calibrate-parent-is-file", ["calibrate", "{R}", "--epsilon", "0.15", "--out", "{CAL}/x.json"],
     2, ["cal.json is a file, not a directory"]),
    ("predict-out-dev-null", ["predict", "{R}", "--calibration", "{CAL}", "--out", "/dev/null"],
     2, ["/dev/null: --out must be a regular file"]),
    # invalid UTF-8 in every kind of input
    ("calibrate-records-utf8", ["calibrate", "{BADUTF}", "--epsilon", "0.1", "--out", "{OUT}"], 2,
     ["badutf.jsonl:1: records file is not UTF-8"]),
    ("predict-records-utf8", ["predict", "{BADUTF}", "--calibration", "{CAL}", "--out", "{OUT}"],
     2, ["badutf.jsonl:1: records file is not UTF-8"]),
    ("predict-artifact-utf8", ["predict", "{R}", "--calibration", "{BADUTF}", "--out", "{OUT}"],
     2, ["badutf.jsonl:1: calibration artifact is not UTF-8"]),
    ("sweep-records-utf8", ["sweep", "{BADUTF}", "--out", "{OUTDIR}"], 2, ["not UTF-8"]),
    ("evaluate-records-utf8", ["evaluate", "--setting", "kitchen", "--records", "{BADUTF}",
                               "--epsilon", "0.2", "--calibrate-on", "1", "--no-physics",
                               "--out", "{OUTDIR}"], 2, ["badutf.jsonl:1: records file is not UTF-8"]),
    ("collect-scenarios-utf8", ["collect", "--setting", "kitchen", "--tasks", "{BADUTF}",
                                "--out", "{OUT}"], 2, ["badutf.jsonl:1: scenario file is not UTF-8"]),
    ("collect-backend-utf8", ["collect", "--setting", "kitchen", "--n", "1", "--backend",
                              "{BADUTF}", "--out", "{OUT}"], 2, ["badutf.jsonl:1: backend config is not UTF-8"]),
    ("collect-journal-utf8", ["collect", "--setting", "kitchen", "--n", "1", "--out", "{BADUTF}"],
     2, ["badutf.jsonl", "not a text file"]),
    ("collect-journal-binary", ["collect", "--setting", "kitchen", "--n", "1", "--out", "{BIN}"],
     2, ["bin.jsonl", "not a text file"]),
    ("collect-journal-is-scenarios", ["collect", "--setting", "kitchen", "--n", "1", "--out",
                                      "{S}"], 2, ["s.jsonl:1"]),
    ("sim-scenario-utf8", ["sim", "--station", "tabletop", "--station-config", "{BADUTF}", "--html",
                           "{OUT}"], 2, ["badutf.jsonl:1: station config is not UTF-8"]),
    ("score-prompt-utf8", ["score", "--prompt-file", "{BADUTF}"], 2,
     ["badutf.jsonl:1: prompt file is not UTF-8"]),
    ("mcqa-artifact-utf8", ["mcqa", "--setting", "kitchen", "--objects", "Coke,apple",
                            "--instruction", "Bring me a Coke", "--artifact", "{BADUTF}"], 2,
     ["calibration artifact is not UTF-8"]),
    # nesting deeper than a parser's recursion, numbers Python will not convert
    ("calibrate-deep-json", ["calibrate", "{DEEP}", "--epsilon", "0.1", "--out", "{OUT}"], 2,
     ["deep.jsonl:1: invalid JSON (nested deeper than 64)"]),
    ("calibrate-huge-int", ["calibrate", "{HUGEINT}", "--epsilon", "0.1", "--out", "{OUT}"], 2,
     ["hugeint.jsonl:1: invalid JSON"]),
    ("predict-deep-artifact", ["predict", "{R}", "--calibration", "{DEEP}", "--out", "{OUT}"], 2,
     ["deep.jsonl"]),
    ("collect-deep-scenarios", ["collect", "--setting", "kitchen", "--tasks", "{DEEP}",
                                "--out", "{OUT}"], 2, ["deep.jsonl:1: invalid JSON"]),
    ("collect-deep-yaml-scenarios", ["collect", "--setting", "kitchen", "--tasks",
                                     "{DEEPYAML}", "--out", "{OUT}"], 2, ["deepyaml.yaml"]),
    ("collect-deep-yaml-backend", ["collect", "--setting", "kitchen", "--n", "1", "--backend",
                                   "{DEEPYAML}", "--out", "{OUT}"], 2, ["deepyaml.yaml"]),
    ("sim-deep-yaml-scenario", ["sim", "--station", "tabletop", "--station-config", "{DEEPYAML}",
                                "--html", "{OUT}"], 2, ["deepyaml.yaml"]),
    ("collect-journal-deep", ["collect", "--setting", "kitchen", "--n", "1", "--out", "{DEEP}"],
     2, ["deep.jsonl:1: invalid JSON"]),
    # values that are not what they claim: booleans as scores, artifacts out of range
    ("calibrate-bool-scores", ["calibrate", "{BOOL}", "--epsilon", "0.1", "--out", "{OUT}"], 2,
     ["bool.jsonl:1, field 'steps.0.scores.A': must be a number, got true"]),
    ("predict-bool-scores", ["predict", "{BOOL}", "--calibration", "{CAL}", "--out", "{OUT}"], 2,
     ["field 'steps.0.scores.A'"]),
    ("calibrate-nan-in-meta", ["calibrate", "{METANAN}", "--epsilon", "0.1", "--out", "{OUT}"], 2,
     ["metanan.jsonl:1, field 'meta': meta.x.1 is not a finite number"]),
    ("calibrate-too-few-names-file", ["calibrate", "{SMALL}", "--epsilon", "0.1", "--out",
                                      "{OUT}"], 2, ["small.jsonl: 1 calibration records are too few"]),
    ("sweep-check-fields-names-file", ["sweep", "{R}", "--methods", "ensemble", "--out",
                                       "{OUTDIR}"], 2, ["r.jsonl: ", "needs the step field 'ensemble'"]),
    # unwritable locations
    ("calibrate-unwritable", ["calibrate", "{R}", "--epsilon", "0.15", "--out", "{RO}/k/cal.json"],
     2, ["cannot write --out in"]),
    ("predict-unwritable", ["predict", "{R}", "--calibration", "{CAL}", "--out", "{RO}/p.jsonl"],
     2, ["cannot write --out in"]),
    ("sweep-unwritable", ["sweep", "{R}", "--out", "{RO}/sweep"], 2, ["cannot write --out in"]),
    ("sim-unwritable", ["sim", "--station", "tabletop", "--html", "{RO}/x.html"], 2,
     ["cannot write --html in"]),
    ("collect-unwritable", ["collect", "--setting", "kitchen", "--n", "1", "--out",
                            "{RO}/r.jsonl"], 2, ["cannot write --out in"]),
    ("collect-save-unwritable", ["collect", "--setting", "kitchen", "--n", "1",
                                 "--save-tasks", "{RO}/s.jsonl", "--out", "{OUT}"], 2,
     ["cannot write --save-tasks in"]),
    ("evaluate-unwritable", ["evaluate", "--setting", "kitchen", "--records", "{R}", "--epsilon",
                             "0.2", "--calibrate-on", "100", "--no-physics", "--out", "{RO}/e"],
     2, ["cannot write --out in"]),
    # seeds, counts, durations, timeouts, levels: one argument type each, bounds named
    *[(f"{cmd[0]}-seed-negative", [*cmd, "--seed", "-1"], 2,
       ["argument --seed: must be an integer from 0 to", "(SEED_MAX), got -1"]) for cmd in (
        ["collect", "--setting", "kitchen", "--out", "{OUT}"],
        ["evaluate", "--setting", "kitchen", "--epsilon", "0.2", "--out", "{OUTDIR}"],
        ["sweep", "{R}", "--out", "{OUTDIR}"],
        ["mcqa", "--setting", "kitchen", "--objects", "Coke", "--instruction", "x"])],
    ("collect-n-zero", ["collect", "--setting", "kitchen", "--n", "0", "--out", "{OUT}"], 2,
     ["argument --n: must be an integer from 1 to 100,000 (N_MAX), got 0"]),
    ("collect-n-huge", ["collect", "--setting", "kitchen", "--n", "10000000", "--out", "{OUT}"],
     2, ["(N_MAX)"]),
    ("collect-workers-zero", ["collect", "--setting", "kitchen", "--workers", "0", "--out",
                              "{OUT}"], 2, ["argument --workers:", "(WORKERS_MAX), got 0"]),
    ("evaluate-workers-huge", ["evaluate", "--setting", "kitchen", "--workers", "100000",
                               "--epsilon", "0.2", "--out", "{OUTDIR}"], 2, ["(WORKERS_MAX)"]),
    ("sim-duration-inf", ["sim", "--station", "tabletop", "--duration", "inf", "--html", "{OUT}"],
     2, ["argument --duration:", "(DURATION_MAX_S), got inf"]),
    ("sim-duration-nan", ["sim", "--station", "tabletop", "--duration", "nan", "--html", "{OUT}"],
     2, ["argument --duration:"]),
    ("sim-duration-zero", ["sim", "--station", "tabletop", "--duration", "0", "--html", "{OUT}"],
     2, ["argument --duration:"]),
    ("score-timeout-inf", ["score", "--prompt-file", "{PROMPT}", "--timeout", "inf"], 2,
     ["argument --timeout:", "(TIMEOUT_MAX_S)"]),
    ("mcqa-timeout-zero", ["mcqa", "--setting", "kitchen", "--objects", "Coke", "--instruction",
                           "x", "--timeout", "0"], 2, ["argument --timeout:"]),
    ("score-threads-zero", ["score", "--prompt-file", "{PROMPT}", "--n-threads", "0"], 2,
     ["argument --n-threads:", "(THREADS_MAX)"]),
    ("calibrate-epsilon-one", ["calibrate", "{R}", "--epsilon", "1", "--out", "{OUT}"], 2,
     ["argument --epsilon: must be a number strictly between 0 and 1"]),
    ("calibrate-epsilon-nan", ["calibrate", "{R}", "--epsilon", "nan", "--out", "{OUT}"], 2,
     ["argument --epsilon:"]),
    ("calibrate-delta-zero", ["calibrate", "{R}", "--epsilon", "0.1", "--delta", "0", "--out",
                              "{OUT}"], 2, ["argument --delta:"]),
    ("sweep-delta-zero", ["sweep", "{R}", "--delta", "0", "--out", "{OUTDIR}"], 2,
     ["argument --delta: must be a number strictly between 0 and 1"]),
    ("evaluate-epsilon-zero", ["evaluate", "--setting", "kitchen", "--epsilon", "0", "--out",
                               "{OUTDIR}"], 2, ["argument --epsilon:"]),
    ("sweep-calibrate-on-zero", ["sweep", "{R}", "--calibrate-on=0", "--out", "{OUTDIR}"], 2,
     ["argument --calibrate-on: must be an integer from 1"]),
    ("evaluate-calibrate-on-zero", ["evaluate", "--setting", "kitchen", "--epsilon", "0.2",
                                    "--calibrate-on", "0", "--out", "{OUTDIR}"], 2,
     ["argument --calibrate-on:"]),
    ("sweep-calibrate-on-all", ["sweep", "{R}", "--calibrate-on", "300", "--methods", "knowno",
                                "--out", "{OUTDIR}"],
     2, ["r.jsonl, field 'calibrate-on': must be between 1 and 299"]),
    # grids and comma lists: bounded, no duplicates, no empty items
    ("sweep-grid-too-fine", ["sweep", "{R}", "--epsilons=0.01:0.99:1e-9", "--out", "{OUTDIR}"], 2,
     ["argument --epsilons:", "980,000,000 points; at most 1000 (GRID_MAX_POINTS)"]),
    ("sweep-grid-endless", ["sweep", "{R}", "--epsilons=0.01:0.99:1e-320", "--out", "{OUTDIR}"],
     2, ["(GRID_MAX_POINTS)"]),
    ("sweep-grid-duplicates", ["sweep", "{R}", "--epsilons", "0.1,0.2,0.1", "--out", "{OUTDIR}"],
     2, ["'0.1' is listed twice"]),
    ("sweep-grid-empty-item", ["sweep", "{R}", "--epsilons", "0.1,,0.2", "--out", "{OUTDIR}"], 2,
     ["empty item"]),
    ("sweep-grid-nan", ["sweep", "{R}", "--epsilons", "nan:0.5:0.1", "--out", "{OUTDIR}"], 2,
     ["cannot read epsilons"]),
    ("sweep-methods-duplicate", ["sweep", "{R}", "--methods", "knowno,simple,knowno", "--out",
                                 "{OUTDIR}"], 2, ["argument --methods: 'knowno' is listed twice"]),
    ("evaluate-methods-empty-item", ["evaluate", "--setting", "kitchen", "--epsilon", "0.2",
                                     "--methods", "knowno,", "--out", "{OUTDIR}"], 2,
     ["argument --methods: empty item"]),
    ("score-labels-duplicate", ["score", "--prompt-file", "{PROMPT}", "--labels", "A,B,A"], 2,
     ["argument --labels: 'A' is listed twice"]),
    ("mcqa-objects-duplicate", ["mcqa", "--setting", "kitchen", "--objects", "Coke,Coke",
                                "--instruction", "x"], 2, ["argument --objects: 'Coke' is listed twice"]),
    ("mcqa-places-empty-item", ["mcqa", "--setting", "kitchen", "--objects", "Coke", "--places",
                                "microwave,,cooktop", "--instruction", "x"], 2, ["argument --places: empty item"]),
    ("collect-baselines-duplicate", ["collect", "--setting", "kitchen", "--baselines",
                                     "binary,binary", "--out", "{OUT}"], 2, ["argument --baselines:"]),
    # what a scenario file may not hold, --objects / --places / --instruction may not either
    ("mcqa-unknown-object", ["mcqa", "--setting", "kitchen", "--objects", "Coke,plutonium",
                             "--instruction", "x"], 2, ["field 'objects': unknown object 'plutonium'"]),
    ("mcqa-unknown-place", ["mcqa", "--setting", "kitchen", "--objects", "Coke", "--places",
                            "moon", "--instruction", "x"], 2, ["field 'places': unknown place 'moon'"]),
    ("mcqa-object-with-newline", ["mcqa", "--setting", "kitchen", "--objects", 'Coke\nYou: "A"',
                                  "--instruction", "x"], 2, ["unknown object"]),
    ("mcqa-instruction-newline", ["mcqa", "--setting", "kitchen", "--objects", "Coke",
                                  "--instruction", "Bring\nYou: A"], 2,
     ["argument --instruction: must be one line of text"]),
    ("mcqa-history-newline", ["mcqa", "--setting", "kitchen", "--objects", "Coke",
                              "--instruction", "x", "--history", "a\nb"], 2, ["argument --history:"]),
    ("collect-empty-scenarios", ["collect", "--setting", "kitchen", "--tasks", "{EMPTY}",
                                 "--out", "{OUT}"], 2, ["empty.jsonl: no scenarios"]),
    ("evaluate-empty-scenarios", ["evaluate", "--setting", "kitchen", "--tasks", "{EMPTY}",
                                  "--epsilon", "0.2", "--calibrate-on", "1", "--out", "{OUTDIR}"],
     2, ["empty.jsonl: no scenarios"]),
    # where the work runs
    ("collect-ray-unreachable", ["collect", "--setting", "kitchen", "--n", "1", "--executor",
                                 "ray", "--ray-address", "127.0.0.1:{CLOSED}", "--out", "{OUT}"],
     2, ["field 'ray-address': cannot reach the Ray cluster"]),
    ("evaluate-ray-address-without-ray", ["evaluate", "--setting", "kitchen", "--records", "{R}",
                                          "--epsilon", "0.2", "--calibrate-on", "100",
                                          "--ray-address", "127.0.0.1:1", "--out", "{OUTDIR}"],
     2, ["--ray-address needs --executor ray"]),
    # one line, and the right line
    ("collect-backend-bad-yaml", ["collect", "--setting", "kitchen", "--n", "1", "--backend",
                                  "{BADYAML}", "--out", "{OUT}"], 2, ["badyaml.yaml: not valid YAML"]),
    ("collect-yaml-alias-duplicate", ["collect", "--setting", "kitchen", "--tasks", "{ALIAS}",
                                      "--out", "{OUT}"], 2,
     ["alias.yaml:8, field 'id': duplicate id 'kitchen-x' (first on line 1)"]),
    # argparse's own errors: one line, no usage block
    ("calibrate-missing-option", ["calibrate", "{R}", "--out", "{OUT}"], 2,
     ["knowno calibrate: error: the following arguments are required: --epsilon"]),
    ("sweep-unknown-option", ["sweep", "{R}", "--out", "{OUTDIR}", "--bogus"], 2,
     ["knowno sweep: error: unrecognized arguments: --bogus"]),
    ("sim-bad-choice", ["sim", "--station", "garage", "--html", "{OUT}"], 2,
     ["argument --station: invalid choice"]),
    # knowno run: the scene a person describes, checked before the LLM loads
    ("run-unknown-station", ["run", "--station", "garage", "--instruction", "x", "--out", "{OUTDIR}"], 2,
     ["argument --station: invalid choice"]),
    ("run-empty-instruction", ["run", "--station", "kitchen", "--instruction", " ", "--out", "{OUTDIR}"], 2,
     ["argument --instruction: must be a non-empty string"]),
    ("run-no-instruction", ["run", "--station", "kitchen", "--out", "{OUTDIR}"], 2,
     ["field '--instruction': needed"]),
    ("run-unknown-object", ["run", "--station", "bimanual", "--instruction", "x", "--objects",
                            "Coke can,unicorn", "--out", "{OUTDIR}"], 2,
     ["field '--objects': unknown object 'unicorn' for setting 'bimanual'"]),
    ("run-accept-not-in-scene", ["run", "--station", "bimanual", "--instruction", "x", "--objects",
                                 "Coke can", "--accept", "put the mango in the left bin",
                                 "--out", "{OUTDIR}"], 2,
     ["field '--accept': 'put the mango in the left bin' is not an action in this scene"]),
    ("run-simulated-needs-accept", ["run", "--station", "kitchen", "--instruction", "x",
                                    "--interactive", "simulated", "--out", "{OUTDIR}"], 2,
     ["field '--accept': the simulated person needs"]),
    ("run-scenario-other-station", ["run", "--station", "bimanual", "--tasks", "{S}",
                                    "--out", "{OUTDIR}"], 2, ["but 'bimanual' was asked for"]),
    # the outputs of run, demo, finetune, collect --update and evaluate --cache, checked first
    ("run-out-holds-its-scenario", ["run", "--station", "kitchen", "--tasks", "{RUNDIR}/report.md",
                                    "--out", "{RUNDIR}"], 2,
     ["--out would overwrite the tasks input", "(report.md inside it)"]),
    *[(f"{cmd}-out-{kind}", [cmd, *opts, "--out", out], 2, [needle])
      for cmd, opts in (("run", ["--station", "kitchen", "--instruction", "x"]), ("demo", []),
                        ("finetune", []))
      for kind, out, needle in (("is-file", "{CAL}", "--out must be a directory, but this is a file"),
                                ("empty", "", "field 'out': the output path is empty"),
                                ("in-proc", "/proc/knowno-out", "cannot write --out in /proc"))],
    ("collect-update-cache-is-out", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                     "--update", "{R}", "--execute", "--cache", "{OUT}",
                                     "--out", "{OUT}"], 2,
     ["--out would overwrite the execution cache (--cache) input"]),
    ("collect-update-cache-is-records", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                         "--update", "{R}", "--execute", "--cache", "{R}"], 2,
     ["--cache would overwrite the records (--update) input"]),
    ("collect-update-cache-is-scenarios", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                           "--update", "{R}", "--execute", "--cache", "{S}",
                                           "--out", "{OUT}"], 2,
     ["--cache would overwrite the tasks input"]),
    ("collect-update-out-empty", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                  "--update", "{R}", "--out", ""], 2, ["the output path is empty"]),
    ("collect-update-cache-empty", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                    "--update", "{R}", "--execute", "--cache", ""], 2,
     ["field 'cache': the output path is empty"]),
    ("evaluate-cache-is-summary", ["evaluate", "--setting", "kitchen", "--records", "{R}",
                                   "--tasks", "{S}", "--epsilon", "0.2", "--calibrate-on", "100",
                                   "--cache", "{DIR}/summary.json", "--out", "{DIR}"], 2,
     ["would overwrite the execution cache (--cache) input", "(summary.json inside it)"]),
    ("evaluate-cache-is-records", ["evaluate", "--setting", "kitchen", "--records", "{R}",
                                   "--tasks", "{S}", "--epsilon", "0.2", "--calibrate-on", "100",
                                   "--cache", "{R}", "--out", "{OUTDIR}"], 2,
     ["--cache would overwrite the records input"]),
    # values of the right type but not the right kind: positions, poses, masses, time steps
    *[(f"{cmd}-positions-{kind}", args, 2, [f"{kind.lower()}.jsonl:1, field 'meta.positions.",
                                             "must be [x, y], two finite numbers (m)"])
      for kind in ("POS3", "POSNAN", "POSSTR")
      for cmd, args in (("collect", ["collect", "--setting", "kitchen", "--tasks", f"{{{kind}}}",
                                     "--out", "{OUT}"]),
                        ("run", ["run", "--station", "kitchen", "--tasks", f"{{{kind}}}",
                                 "--out", "{OUTDIR}"]))],
    ("sim-object-at-nan", ["sim", "--station", "tabletop", "--station-config", "{SIMNAN}", "--html", "{OUT}"],
     2, ["simnan.yaml:4, field 'objects.0.position.0': Input should be a finite number"]),
    ("sim-object-at-inf", ["sim", "--station", "tabletop", "--station-config", "{SIMINF}", "--html", "{OUT}"],
     2, ["siminf.yaml:4, field 'objects.0.position.0': Input should be a finite number"]),
    ("sim-mass-inf", ["sim", "--station", "tabletop", "--station-config", "{SIMMASS}", "--html", "{OUT}"],
     2, ["simmass.yaml:4, field 'objects.0.mass': Input should be a finite number"]),
    ("sim-object-on-a-plate-rim", ["sim", "--station", "tabletop", "--station-config", "{SIMPLATE}", "--html",
                                   "{OUT}"], 2,
     ["simplate.yaml:4, field 'objects.0.position': 'red bowl' overlaps a fixture of the tabletop station"]),
    ("sim-time-step-negative", ["sim", "--station", "tabletop", "--station-config", "{SIMSTEP}", "--html",
                                "{OUT}"], 2,
     ["simstep.yaml:4, field 'drake.plant_config.time_step': must be a positive number of seconds, got -1"]),
    ("sim-pose-nan", ["sim", "--station", "tabletop", "--station-config", "{SIMPOSE}", "--html", "{OUT}"],
     2, ["simpose.yaml:7, field 'drake.directives.0.add_model.default_free_body_pose.red_block."
         "translation.0': must be a finite number"]),
    ("sim-package-would-download", ["sim", "--station", "tabletop", "--station-config", "{SIMPKG}", "--html",
                                    "{OUT}"], 2,
     ["simpkg.yaml:6, field 'drake.directives.0.add_model.file': package 'drake_models' is not this "
      "project's (package://knowno_drake/...); Drake would download it"]),
]


def _cache_case(name: str, needles: list[str]) -> tuple:
    """collect --update --execute given a bad execution cache: refused before any run."""
    return (f"collect-update-{name.lower()}", ["collect", "--setting", "kitchen", "--tasks", "{S}",
                                               "--update", "{R}", "--execute", "--cache", f"{{{name}}}",
                                               "--out", "{OUT}"], 2, [f"{name.lower()}.jsonl:", *needles])


CASES += [_cache_case(name, needles) for name, needles in CACHE_NEEDLES.items()]
CASES.append(("evaluate-cache-nan", ["evaluate", "--setting", "bimanual", "--records", "{R}",
                                     "--calibrate-on", "100", "--epsilon", "0.2", "--cache", "{CACHENAN}",
                                     "--out", "{OUTDIR}"], 2, ["cachenan.jsonl:1", "non-finite pose"]))


def _cases(unwritable: bool):
    """The table's cases that write into {RO} (the unwritable directory), or the others."""
    chosen = [c for c in CASES if any("{RO}" in a for a in c[1]) == unwritable]
    return pytest.mark.parametrize("argv, status, needles", [c[1:] for c in chosen],
                                   ids=[c[0] for c in chosen])


@_cases(unwritable=False)
def test_bad_input(capsys, tmp_path, files, argv, status, needles):
    check_fails(capsys, tmp_path, expand(argv, files, {"CLOSED": str(free_port())}), status, *needles)


@_cases(unwritable=True)
def test_bad_input_unwritable(capsys, tmp_path, files, unwritable, argv, status, needles):
    check_fails(capsys, tmp_path, expand(argv, files, {"RO": str(unwritable)}), status, *needles)


# --- what a finetune run directory holds is checked before the model loads ---------------

class _Planted:
    """Pickled, it runs a shell command when loaded without torch's weights_only."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _planted_checkpoint(path: Path) -> None:
    import torch

    torch.save({"lora": _Planted(path.parent.parent / "ran"), "optimizer": {}, "step": 0,
                "losses": []}, path)


RUN_DIRS = [  # (id, file -> its bytes, None for a directory, or a writer; the line's text)
    ("config-not-json", {"config.json": b'{"lr": '}, "config.json: invalid JSON"),
    ("config-not-utf8", {"config.json": b'{"lr": "\xff"}'}, "config.json:1: run config is not UTF-8"),
    ("config-a-list", {"config.json": b"[1, 2]"}, "config.json: the run config is not a JSON object"),
    ("config-a-directory", {"config.json": None}, "config.json: cannot read run config"),
    ("checkpoint-planted", {"checkpoint.pt": _planted_checkpoint},
     "checkpoint.pt: not a checkpoint this trainer can resume from (Weights only load failed"),
    ("checkpoint-garbage", {"checkpoint.pt": b"PK\x03\x04 not a zip"},
     "checkpoint.pt: not a checkpoint this trainer can resume from"),
    ("checkpoint-a-directory", {"checkpoint.pt": None}, "checkpoint.pt: not a checkpoint"),
]


@pytest.mark.parametrize("contents, needle", [c[1:] for c in RUN_DIRS], ids=[c[0] for c in RUN_DIRS])
def test_finetune_run_directory(capsys, tmp_path, contents, needle):
    pytest.importorskip("peft", reason="the train extra is not installed")
    run = tmp_path / "run"
    run.mkdir()
    for name, content in contents.items():
        if content is None:
            (run / name).mkdir()
        elif callable(content):
            content(run / name)
        else:
            (run / name).write_bytes(content)
    check_fails(capsys, tmp_path, ["finetune", "--out", run], 2, needle)
    assert not (tmp_path / "ran").exists()  # the planted checkpoint ran nothing


# --- artifacts load through the validated model (a colleague's fix, verified) ------------

@pytest.mark.parametrize("field, raw, message", [
    ("qhat", "NaN", "qhat"), ("qhat", "-5", "qhat"), ("qhat", "7", "qhat"),
    ("qhat", "Infinity", "qhat"), ("qhat", '"0.5"', "qhat"), ("epsilon", "3", "epsilon"),
    ("n", "-3", "'n'"), ("method", '"magic"', "unknown conformal method 'magic'"),
    ("act_threshold", "1.5", "act_threshold"), ("act_risk", "0.1", "belong to risk-controlled acting"),
    ("by", '"category"', "'by' and 'groups' go together"),
    ("groups", '{"a": {"qhat": 0.5, "epsilon_hat": 0.1, "n": 0}}', "groups.a.n"),
])
def test_invalid_artifact(capsys, tmp_path, files, field, raw, message):
    bad = tmp_path / "bad.json"
    bad.write_text(artifact_text(**{field: raw}))
    for argv in (["predict", files["R"], "--calibration", bad, "--out", files["OUT"]],
                 ["mcqa", "--setting", "kitchen", "--objects", "Coke", "--instruction", "x",
                  "--artifact", bad]):
        check_fails(capsys, tmp_path, argv, 2, "bad.json", message)


# --- the LLM backend: faults are exit status 3, never invented numbers, never a hang -----

FAULTS = [  # (mode, text of the one stderr line)
    ("positive", "not a finite number <= 0"),
    ("nan", "not a finite number <= 0"),
    ("inf", "not a finite number <= 0"),
    ("neginf", "not a finite number <= 0"),
    ("string", "not a finite number <= 0"),
    ("null", "not a finite number <= 0"),
    ("list", "top_logprobs[0] is a JSON list"),
    ("missing", "not among the server's top 20"),
    ("choices", "no choices"),
    ("notjson", "the reply is not JSON"),
    ("short", "the reply was cut short"),
    ("garbage", "the reply is not HTTP"),
    ("e500", "HTTP 500"),
]


def score_args(files, url, *extra):
    return ["score", "--prompt-file", files["PROMPT"], "--backend", "openai", "--base-url", url,
            "--model", "m", "--timeout", "3", *extra]


@pytest.mark.parametrize("mode, needle", FAULTS, ids=[m for m, _ in FAULTS])
def test_score_backend_faults(capsys, tmp_path, files, llm_server, mode, needle):
    check_fails(capsys, tmp_path, score_args(files, f"{llm_server}/{mode}"), 3,
                "knowno score: the LLM backend failed: ", needle)  # and nothing on stdout


def test_score_against_a_sound_server_is_json(capsys, files, llm_server):
    assert run_main(score_args(files, f"{llm_server}/ok")) == 0
    scores = json.loads(capsys.readouterr().out)["scores"]
    assert abs(sum(scores.values()) - 1) < 1e-9 and max(scores, key=scores.get) == "A"


def test_timeout_is_a_total_deadline_per_request(capsys, tmp_path, files, llm_server):
    """The drip sends a byte a second: a 2 s deadline for the request, retries included,
    hangs up after about 3 bytes in all (one more may land in the closed socket); a
    deadline per attempt would take more, a per-read timeout all 30."""
    DRIPPED.clear()
    check_fails(capsys, tmp_path, score_args(files, f"{llm_server}/drip", "--timeout", "2"), 3,
                "no complete answer within 2 s (timeout)")
    assert DRIPPED and sum(DRIPPED) <= 5, DRIPPED


def test_the_deadline_ends_the_process(tmp_path, files, llm_server):
    """The real process against a server that drips one byte a second: exit 3 with one
    line, after one attempt, and the server sees the client hang up at the deadline (it
    gets out about --timeout bytes of its DRIP_MAX_BYTES; slack for a slow machine)."""
    before = len(DRIPPED)
    res = knowno(*score_args(files, f"{llm_server}/drip"))  # --timeout 3
    assert (res.returncode, res.stdout, res.stderr.count("\n")) == (3, "", 1), res.stderr
    assert "no complete answer within 3 s (timeout) (after 1 attempt)" in res.stderr
    time.sleep(2)  # a hang-up shows at the server's next byte
    assert len(DRIPPED) == before + 1 and DRIPPED[-1] <= 3 + 3, DRIPPED[before:]


def test_closed_port_is_a_backend_failure(capsys, tmp_path, files):
    check_fails(capsys, tmp_path, score_args(files, f"http://127.0.0.1:{free_port()}"), 3,
                "cannot connect")


def test_credentials_are_redacted_from_every_message(capsys, tmp_path, files, llm_server,
                                                     monkeypatch):
    monkeypatch.setenv("KNOWNO_TEST_KEY", "sk-test-very-secret-42")
    url = llm_server.replace("http://", "http://alice:hunter2-pass@") + "/garbage?api_key=qwerty99"
    line = check_fails(capsys, tmp_path, [*score_args(files, url), "--api-key-env",
                                          "KNOWNO_TEST_KEY"], 3, "the reply is not HTTP",
                       forbid=("hunter2-pass", "qwerty99", "sk-test-very-secret-42"))
    assert "alice" not in line
    register_secret("sk-test-very-secret-42")
    assert redact("key sk-test-very-secret-42 at http://bob:pw1234@h/x?token=abc&y=1") == \
        "key *** at http://***@h/x?token=***&y=1"


@pytest.mark.parametrize("mode, call, needle", [
    ("echo", "continuation", "token log-probability is 2.5"),
    ("echolen", "continuation", "of one length"),
    ("textnum", "generate", "text is a JSON int"),
    ("array", "generate", "a JSON list, not an object"),
    ("nan", "labels", "NaN"),
])
def test_every_reply_is_validated(llm_server, mode, call, needle):
    from planners.llm.backends import BackendError, OpenAIBackend

    b = OpenAIBackend(f"{llm_server}/{mode}", "m", timeout_s=3, retries=1)
    with pytest.raises(BackendError, match=needle):
        {"continuation": lambda: b.continuation_logprob("abc", "def"),
         "generate": lambda: b.generate("abc"),
         "labels": lambda: b.label_logprobs("abc", ["A", "B"])}[call]()


@pytest.mark.parametrize("logprobs, needle", [
    ({"A": float("nan"), "B": -1.0}, "not a number <= 0"),
    ({"A": float("inf"), "B": -1.0}, "not a number <= 0"),
    ({"A": float("-inf"), "B": float("-inf")}, "-infinity"),
    ({"A": True, "B": -1.0}, "not a number"),
    ({}, "no log-probabilities"),
])
def test_normalise_never_invents_a_distribution(logprobs, needle):
    from planners.llm.backends import BackendError, normalise

    with pytest.raises(BackendError, match=needle):
        normalise(logprobs)
    assert normalise({"A": float("-inf"), "B": -1.0}) == {"A": 0.0, "B": 1.0}


@pytest.mark.parametrize("mode", ["positive", "e500"])
def test_mcqa_backend_faults(capsys, tmp_path, llm_server, mode):
    check_fails(capsys, tmp_path, ["mcqa", "--setting", "kitchen", "--objects", "Coke,apple",
                                   "--instruction", "Bring me a Coke", "--backend", "openai",
                                   "--base-url", f"{llm_server}/{mode}", "--model", "m",
                                   "--timeout", "3"], 3, "knowno mcqa: the LLM backend failed")


@pytest.mark.parametrize("where", ["closed", "e500", "positive"])
def test_failed_collect_leaves_no_file(capsys, tmp_path, files, llm_server, where):
    url = f"http://127.0.0.1:{free_port()}" if where == "closed" else f"{llm_server}/{where}"
    config = tmp_path / "backend.yaml"
    config.write_text(backend_yaml(url))
    out = tmp_path / "new" / "r.jsonl"
    check_fails(capsys, tmp_path, ["collect", "--setting", "kitchen", "--n", "1",
                                   "--baselines", "none", "--executor", "serial",
                                   "--backend", config, "--out", out], 3,
                "knowno collect: the LLM backend failed")
    assert not out.exists() and not out.parent.exists()


def test_failed_collect_keeps_an_existing_journal(capsys, tmp_path, files, llm_server):
    config = tmp_path / "backend.yaml"
    config.write_text(backend_yaml(f"{llm_server}/nan"))
    out = tmp_path / "r.jsonl"
    out.write_text(files["TORN"].read_text())  # a record and a torn line: kept as they are
    check_fails(capsys, tmp_path, ["collect", "--setting", "kitchen", "--tasks", files["S"],
                                   "--baselines", "none", "--executor", "serial",
                                   "--backend", config, "--out", out], 3,
                "the LLM backend failed")


# --- rich output: user text is text -----------------------------------------------------

def test_mcqa_prints_markup_in_the_instruction_as_text(capsys):
    """The one case that loads the embedded LLM (about a second)."""
    assert run_main(["mcqa", "--setting", "kitchen", "--objects", "Coke,apple",
                     "--instruction", "Put the [/bold] Coke [red]away"]) == 0
    assert "Put the [/bold] Coke [red]away" in capsys.readouterr().out


# --- the real process: exit statuses and stderr end to end --------------------------------

def test_exit_statuses_of_the_real_process(tmp_path, files, llm_server):
    res = knowno("sweep", files["R"], "--epsilons", "0.01:0.99:1e-9", "--out", tmp_path / "o")
    assert (res.returncode, res.stderr.count("\n")) == (2, 1) and "usage" not in res.stderr
    res = knowno(*score_args(files, f"{llm_server}/positive"))
    assert res.returncode == 3 and res.stdout == "" and res.stderr.count("\n") == 1
    assert res.stderr.startswith("knowno score: the LLM backend failed: ")
    for res in (knowno("calibrate", files["R"], "--epsilon", "0.2", "--out", files["R"]),
                knowno("predict", files["R"], "--calibration", files["BADUTF"], "--out",
                       tmp_path / "p.jsonl")):
        assert res.returncode == 2 and "Traceback" not in res.stderr
        assert res.stderr.count("\n") == 1
    assert files["R"].read_text() == EXAMPLE.read_text()


# --- random inputs into the loaders: a record, or an InputError -------------------------

JSON = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
                    lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(st.text(max_size=6), inner, max_size=4), max_leaves=20)
# Valid records of each shape the loaders meet: a synthetic one (scores, true, not_listed)
# and a collected one (options, actions, baselines' fields, provenance).
VALID = [json.loads(EXAMPLE.read_text().splitlines()[0]),
         json.loads((RECORDS / "bimanual-test.jsonl").read_text().splitlines()[0])]
ODD = [None, True, 0, -1, 1.5, 1e308, 10**30, "", "A", "0.5", [], {}, ["A"], {"A": 1.0}, float("nan")]


def _paths(obj, path=()):
    """Every (path, value) in a JSON tree, the root first."""
    yield path, obj
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        yield from _paths(v, (*path, k))


def _at(obj, path):
    for k in path:
        obj = obj[k]
    return obj


def perturbed(rng) -> str:
    """A valid record with one to three random edits: some keep it valid (reordered keys,
    scores rescaled within the sum tolerance, free-form meta, another id), the others break
    it (a value replaced by an odd one, a key removed or added, a label renamed)."""
    rec = json.loads(json.dumps(rng.choice(VALID)))
    for _ in range(rng.randint(1, 3)):
        path, value = rng.choice(list(_paths(rec)))
        parent, key = (_at(rec, path[:-1]), path[-1]) if path else (None, None)
        edit = rng.choice(["reorder", "rescale", "meta", "id", "odd", "drop", "add", "rename"])
        if edit == "reorder" and isinstance(value, dict):
            items = list(value.items())
            rng.shuffle(items)
            value.clear()
            value.update(items)
        elif edit == "rescale" and path[-2:-1] == ("scores",) and isinstance(value, float):
            parent[key] = value * (1 + 1e-8)
        elif edit == "meta" and isinstance(rec.get("meta"), dict):
            rec["meta"][rng.choice(["note", "setting", "x" * 40])] = rng.choice(ODD)
        elif edit == "id":
            rec["id"] = rng.choice(["r\u2028", "\u00e9t\u00e9", "a" * 300, "1", ""])
        elif edit == "odd" and parent is not None:
            parent[key] = rng.choice(ODD)
        elif edit == "drop" and isinstance(parent, dict):
            del parent[key]
        elif edit == "add" and isinstance(value, dict):
            value[rng.choice(["extra", "A", "true", "scores"])] = rng.choice(ODD)
        elif edit == "rename" and isinstance(value, dict) and value:
            old = rng.choice(list(value))
            value[old + "x"] = value.pop(old)
    return json.dumps(rec)


def parsed_or_refused(text: str):
    """The record ``text`` parses to (checked), or None for one InputError."""
    try:
        record = parse_record(text)
    except InputError as e:
        assert "\n" not in str(e)
        return None
    for step in record.steps:
        assert all(type(v) is float and math.isfinite(v) and v >= 0 for v in step.scores.values())
        assert abs(math.fsum(step.scores.values()) - 1) < 1e-6
        assert step.true is None or set(step.true) <= set(step.scores)
    assert parse_record(record.to_json_line()) == record  # what it writes, it reads back
    return record


@settings(max_examples=200, deadline=None)
@given(st.randoms(use_true_random=False))
def test_perturbed_records_are_records_or_one_input_error(rng):
    parsed_or_refused(perturbed(rng))


def test_the_record_fuzzer_mostly_reaches_its_checks():
    """At least 30% of perturbed records parse, so the checks on a parsed record run."""
    assert parsed_share(perturbed, parsed_or_refused, 1000) >= 0.3


@settings(max_examples=50, deadline=None)
@given(JSON)
def test_random_json_is_an_input_error(obj):
    try:
        text = json.dumps(obj)
    except ValueError:
        return
    parsed_or_refused(text)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=300))
def test_random_bytes_are_records_or_one_input_error(tmp_path, data):
    path = tmp_path / "random.jsonl"
    path.write_bytes(data)
    for load in (load_records, functools.partial(read_tasks, setting="kitchen")):
        try:
            load(path)
        except InputError as e:
            assert str(e).startswith(str(path)) and "\n" not in str(e)
    assert path.read_bytes() == data


def test_a_json_string_may_hold_u2028(tmp_path):
    path = tmp_path / "r.jsonl"
    rec = {"id": "line\u2028separator", "steps": [{"scores": {"A": 1.0}, "true": ["A"]}]}
    path.write_text(json.dumps(rec, ensure_ascii=False) + "\n", encoding="utf-8")
    assert [r.id for r in load_records(path)] == ["line\u2028separator"]
