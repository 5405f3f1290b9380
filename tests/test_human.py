"""The humans: appendix A4's choice rule, the one reader of typed answers, and the systems in a Diagram."""
from __future__ import annotations

import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from planners.actions import Action, Observation, ObservedObject
from planners.llm.grammar import render_action
from knowno_drake.human import (ConsoleHuman, ScriptedHuman, SimulatedHuman, acceptable_labels,
                                read_typed_action, simulated_choice)
from knowno_drake.planner_system import HelpQuery

ACTIONS = {"A": Action(("Coke can",), "hand-over", "left"), "B": Action(("Coke can",), "hand-over", "right"),
           "C": Action(("mango",), "left bin", "left"), "D": None, "E": Action(("Coke can",), "left bin", "left")}
OPTIONS = {k: (render_action(a, "bimanual") if a else "an option not listed here") for k, a in ACTIONS.items()}


def query(ranked, qid=7) -> HelpQuery:
    return HelpQuery(id=qid, step=0, question="?", ranked=tuple(ranked), options=tuple(OPTIONS.items()),
                     actions=tuple(ACTIONS.items()), not_listed="D")


def test_picks_the_highest_ranked_acceptable_option():
    ok = [{"object": "Coke can", "target": "hand-over"}]  # either arm is fine
    assert simulated_choice(query(["C", "B", "A"]), ok).label == "B"
    assert simulated_choice(query(["A", "B"]), ok).label == "A"


def test_halts_when_no_acceptable_option_is_offered():
    ok = [{"object": "Coke can", "target": "hand-over", "arm": "right"}]
    resp = simulated_choice(query(["A", "C", "D"]), ok)  # B is acceptable but not in the set
    assert resp.halt and resp.label is None and resp.query_id == 7


def test_supplies_the_action_when_not_listed_is_true():
    ok = [{"object": "mango", "target": "pick-up", "arm": "right"}]
    assert acceptable_labels(ACTIONS, "D", ok) == ["D"]
    resp = simulated_choice(query(["C", "D"]), ok)
    assert resp.label == "D" and resp.action == Action(("mango",), "pick-up", "right")


def test_not_listed_is_false_when_a_listed_option_is_acceptable():
    ok = [{"object": "Coke can", "target": "left bin"}]  # E is listed but not in the set
    assert simulated_choice(query(["D", "C"]), ok).halt


def _answer_in_diagram(human, queries):
    b = DiagramBuilder()
    h = b.AddSystem(human)
    src = b.AddSystem(ConstantValueSource(AbstractValue.Make(queries[0])))
    b.Connect(src.get_output_port(), h.GetInputPort("help_query"))
    if h.HasInputPort("observation"):
        seen = Observation(tuple(ObservedObject(n, (0.4, 0.0, 0.02)) for n in ("Coke can", "mango")))
        b.Connect(b.AddSystem(ConstantValueSource(AbstractValue.Make(seen))).get_output_port(),
                  h.GetInputPort("observation"))
    sim = Simulator(b.Build())
    ctx = h.GetMyContextFromRoot(sim.get_mutable_context())
    sim.AdvanceTo(0.2)
    first = h.GetOutputPort("human_response").Eval(ctx)
    return first, h.answers


def test_systems_answer_each_query_once():
    ok = [{"object": "Coke can", "target": "hand-over", "arm": "right"}]
    resp, answers = _answer_in_diagram(SimulatedHuman(lambda done: ok), [query(["A", "B"])])
    assert resp.label == "B" and len(answers) == 1  # answered once over four update events
    resp, _ = _answer_in_diagram(ScriptedHuman([Action(("mango",), "pick-up")]), [query(["A", "B"])])
    assert resp.action == Action(("mango",), "pick-up") and resp.label == "D"



def console(*typed):
    """The answer a ConsoleHuman reads from ``typed`` lines, and what it said."""
    lines, said = iter(typed), []
    human = ConsoleHuman(setting="bimanual", places=("left bin", "hand-over"), read=lambda prompt: next(lines),
                         write=said.append)
    resp, _ = _answer_in_diagram(human, [query(["A", "B"])])
    return resp, said


def test_the_console_reads_labels_and_typed_actions_by_the_scenes_grammar():
    resp, said = console("nonsense", "mango -> pick-up", "put the banana in the left bin", " b ")
    assert resp.label == "B" and sum("Refused" in s for s in said) == 3  # the old arrow syntax too
    resp, _ = console("put the mango in the hand-over with the right arm")
    assert resp.label == "D" and resp.action == Action(("mango",), "hand-over", "right")
    resp, _ = console("Put the Coke can in the left bin with the left arm.")
    assert resp.label == "E" and resp.action is None  # a listed option, typed out
    assert console("q")[0].halt and console("")[0].halt


def test_typed_actions_are_read_by_the_grammar_of_the_scene():
    from knowno_drake.meshcat_human import named_objects

    scene = {"setting": "bimanual", "objects": ("Coke can", "mango"), "places": ("left bin", "hand-over")}
    q = query(["A", "C"])
    listed, why = read_typed_action("Put the Coke can in the left bin with the left arm.", q, **scene)
    assert listed.label == "E" and listed.action is None and why == ""  # it is option E
    unlisted, _ = read_typed_action("put the mango in the hand-over with the right arm", q, **scene)
    assert unlisted.label == "D" and unlisted.action == Action(("mango",), "hand-over", "right")
    for bad in ["", "   ", "put the banana in the left bin", "put the Coke can in the right bin",
                "__import__('os').system('ls')", "put the Coke can\nin the left bin", "x" * 300]:
        resp, why = read_typed_action(bad, q, **scene)
        assert resp is None and why, bad
    assert named_objects(q, scene["objects"]) == ["Coke can", "mango"]


# --- the help page: only the person answers ------------------------------------------

def _request(page, method: str, path: str, *, body: bytes = b"", headers: dict | None = None,
             raw: bytes | None = None) -> tuple[int, dict]:
    """(status, headers) of one request to ``page`` over a raw socket (0: no reply)."""
    import socket

    port = int(page.url.rsplit(":", 1)[1].strip("/"))
    head = {"Host": f"localhost:{port}", "Content-Length": str(len(body)), **(headers or {})}
    data = raw if raw is not None else (f"{method} {path} HTTP/1.1\r\n" + "".join(
        f"{k}: {v}\r\n" for k, v in head.items()) + "\r\n").encode("utf-8") + body
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(data)
        reply = b""
        while chunk := s.recv(65536):
            reply += chunk
    if not reply:
        return 0, {}
    lines = reply.split(b"\r\n\r\n")[0].decode("latin-1").split("\r\n")
    return int(lines[0].split()[1]), dict(line.split(": ", 1) for line in lines[1:])


def _token(page) -> str:
    import urllib.request

    html = urllib.request.urlopen(page.url, timeout=10).read().decode()
    return html.split('const TOKEN = "')[1].split('"')[0]


@pytest.fixture(scope="module")
def help_page():
    from station.viewer import new_meshcat
    from knowno_drake.meshcat_human import HelpPage

    with HelpPage(new_meshcat()) as page:
        yield page


def _post(page, answer: dict, *, token: str | None, **headers) -> int:
    import json

    from knowno_drake.meshcat_human import TOKEN_HEADER

    return _request(page, "POST", "/answer", body=json.dumps(answer).encode(),
                    headers={**({TOKEN_HEADER: token} if token is not None else {}), **headers})[0]


def test_help_page_takes_answers_only_from_itself(help_page):
    from knowno_drake.meshcat_human import TOKEN_HEADER

    page, token = help_page, _token(help_page)
    port = page.url.rsplit(":", 1)[1].strip("/")
    assert _post(page, {"query": 7, "text": "x"}, token=None) == 403  # another site cannot answer
    assert _post(page, {"query": 7, "text": "x"}, token="guess") == 403
    assert _post(page, {"query": 7, "option": "B"}, token=token, Origin="http://evil.example") == 403
    assert _post(page, {"query": 7, "halt": True}, token=token, Host="evil.example") == 403
    assert _post(page, {"query": 7, "halt": True}, token=token, Host=f"evil.example:{port}") == 403
    assert _request(page, "GET", "/", headers={"Host": "evil.example"})[0] == 403  # DNS rebinding
    assert _request(page, "GET", "/state")[0] == 403  # the question is the person's too
    assert _request(page, "GET", "/state", headers={TOKEN_HEADER: token})[0] == 200
    for bad in ({"query": "seven", "text": "x"}, {"query": 7.0, "halt": True},
                {"query": 7, "halt": False}, {"query": 7, "option": 3},
                {"query": 7, "option": "B", "halt": True}, {"query": 7}):
        assert _post(page, bad, token=token) == 400, bad
    assert page.answers.empty()
    assert _post(page, {"query": 7, "text": "put the mango in the left bin"}, token=token,
                 Origin=f"http://localhost:{port}") == 202
    assert _post(page, {"query": 7, "option": "B"}, token=token) == 202
    assert _post(page, {"query": 7, "halt": True}, token=token) == 202
    assert [page.answers.get_nowait() for _ in range(3)] == [
        (7, "text", "put the mango in the left bin"), (7, "option", "B"), (7, "halt", None)]


def test_help_page_sends_its_security_headers(help_page):
    status, headers = _request(help_page, "GET", "/")
    assert status == 200 and headers["X-Frame-Options"] == "DENY"
    assert headers["Cache-Control"] == "no-store"
    csp = headers["Content-Security-Policy"]
    assert "frame-ancestors 'none'" in csp and "script-src 'sha256-" in csp
    assert "connect-src 'self'" in csp and "unsafe-inline" not in csp


def test_help_page_refuses_bad_requests_cleanly(help_page, capfd):
    from knowno_drake.meshcat_human import TOKEN_HEADER

    page, token = help_page, _token(help_page)
    assert _request(page, "POST", "/answer", body=b'{"query": 1e999, "halt": true}',
                    headers={TOKEN_HEADER: token})[0] == 400
    assert _request(page, "POST", "/answer", body=b"[" * 4000, headers={TOKEN_HEADER: token})[0] == 400
    assert _request(page, "POST", "/answer", body=b"\xff\xfe", headers={TOKEN_HEADER: token})[0] == 400
    assert _post(page, {"query": 7, "halt": True}, token="t\u00f6ken-\u2603") == 403
    for length in ("\u00b2", "\u0661", "-1", "1e3", "99999999999", str(10**6)):
        assert _request(page, "POST", "/answer", body=b"{}",
                        headers={"Content-Length": length, TOKEN_HEADER: token})[0] == 400, length
    assert _request(page, "GET", "/../../etc/passwd")[0] == 404
    assert _request(page, "GET", "/", raw=b"\x16\x03\x01garbage\r\n\r\n")[0] == 400
    import socket

    port = int(page.url.rsplit(":", 1)[1].strip("/"))
    for _ in range(20):  # clients that hang up mid-request or before the reply
        with socket.create_connection(("127.0.0.1", port)) as s:
            s.sendall(b"POST /answer HTTP/1.1\r\nHost: localhost:%d\r\nContent-Length: 100\r\n\r\n{" % port)
        with socket.create_connection(("127.0.0.1", port)) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
            s.sendall(b"GET / HTTP/1.1\r\nHost: localhost:%d\r\n\r\n" % port)
    assert _request(page, "GET", "/")[0] == 200  # still serving
    assert page.answers.empty()
    err = capfd.readouterr().err
    assert "Traceback" not in err and "Error" not in err, err


def test_help_page_bounds_its_connections_and_times_them_out(monkeypatch):
    import socket
    import threading
    import time

    from station.viewer import new_meshcat
    from knowno_drake import meshcat_human

    monkeypatch.setattr(meshcat_human, "SOCKET_TIMEOUT_S", 1.0)
    with meshcat_human.HelpPage(new_meshcat()) as page:
        port = int(page.url.rsplit(":", 1)[1].strip("/"))
        before = threading.active_count()
        idle = [socket.create_connection(("127.0.0.1", port)) for _ in range(100)]
        time.sleep(0.5)
        assert threading.active_count() - before <= meshcat_human.CONNECTIONS_MAX
        idle[0].sendall(b"GET / HTTP/1.1\r\n")  # slowloris: a request that never ends
        idle[0].settimeout(10)
        t0 = time.monotonic()
        while idle[0].recv(65536):
            pass
        assert time.monotonic() - t0 < 5  # the server hung up on it
        for s in idle:
            s.close()
        time.sleep(1.5)
        assert _request(page, "GET", "/")[0] == 200


def _outward_address() -> str | None:
    """This machine's address on its network (None when it has only loopback)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.255.255.255", 1))  # UDP: picks the route, sends nothing
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


def test_meshcat_serves_this_machine_unless_asked():
    import socket
    import urllib.parse

    from station.viewer import new_meshcat

    meshcat = new_meshcat()
    port = urllib.parse.urlsplit(meshcat.web_url()).port
    socket.create_connection(("127.0.0.1", port), timeout=5).close()
    outward = _outward_address()
    if outward is not None:  # another interface of this machine does not reach it
        with pytest.raises(OSError):
            socket.create_connection((outward, port), timeout=5).close()
    with pytest.warns(UserWarning, match="anyone who can reach it sees the scene"):
        open_one = new_meshcat("0.0.0.0")
    del open_one
