"""A person answering the robot in the browser, beside the live Meshcat scene.

:class:`HelpPage` serves one page on localhost: the live Meshcat view (an iframe of
``meshcat.web_url()``) with a panel showing the open question, one button per option of
the prediction set (ranked as in the query), "none of these", and a box to type another
action. :class:`MeshcatHuman` is the human system: it puts each help query on the page,
highlights the objects the options name in Meshcat, and blocks the simulation until an
answer comes. Typed text is read by the setting's action grammar
(:func:`planners.llm.grammar.parse_action`), which only ever returns names of the scene:
anything else is refused on the page and asked again. Text is never executed.

Only the person answers. Meshcat's own buttons are no answer channel: its websocket takes
any client and any Origin, without authentication. Every answer is a POST to the page
carrying the page's token (in a header, which another site cannot send without a CORS
preflight the page refuses), with the Host the page serves and, when a browser names one,
its own Origin; ``/state`` needs the token too. The token is only in the page, which
another site cannot read (no CORS), frame (``X-Frame-Options``, CSP ``frame-ancestors``)
or reach by another name (DNS rebinding: the Host check).
"""
from __future__ import annotations

import base64
import hashlib
import html
import json
import queue
import re
import secrets
import sys
import threading
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform

from planners.actions import Observation
from planners.llm.grammar import render_action
from station.objects import get_object
from knowno_drake.human import TYPED_MAX, HumanSystem, read_typed_action
from knowno_drake.planner_system import HelpQuery, HumanResponse

NONE_OF_THESE = "none of these (stop)"
HIGHLIGHT = "/knowno/highlight"
HIGHLIGHT_RGBA = Rgba(1.0, 0.8, 0.0, 0.45)
BODY_MAX = 4096  # bytes of a POST to the page
TOKEN_HEADER = "X-KnowNo-Token"
SOCKET_TIMEOUT_S = 10.0  # a client that sends nothing this long is dropped
CONNECTIONS_MAX = 16  # open at once; more are closed at once (a browser polls with one or two)
LOOPBACK = ("localhost", "127.0.0.1", "[::1]")

_STYLE = """
body { margin: 0; display: flex; height: 100vh; font: 16px system-ui, sans-serif; }
iframe { flex: 1; border: 0; }
aside { width: 380px; padding: 16px; background: #f4f4f8; overflow-y: auto; }
#question { font-size: 20px; font-weight: 600; margin: 8px 0 12px; }
#message { color: #b00020; min-height: 1.2em; }
li { margin: 6px 0; } input { width: 100%; box-sizing: border-box; padding: 6px; }
button.option, #halt { text-align: left; width: 100%; padding: 6px; font: inherit; }
.hint { color: #555; font-size: 14px; }
"""

_SCRIPT = """
const TOKEN = "@TOKEN@";
let open = null, shown = "";
function send(answer) {
  document.getElementById("message").textContent = "sent...";
  return fetch("/answer", {method: "POST", body: JSON.stringify({query: open, ...answer}),
                           headers: {"Content-Type": "application/json", "@HEADER@": TOKEN}});
}
function option([label, text, choosable]) {
  const li = document.createElement("li");
  if (!choosable) { li.textContent = label + ") " + text + " (type it below)"; return li; }
  const b = document.createElement("button");
  b.type = "button"; b.className = "option"; b.textContent = label + ") " + text;
  b.addEventListener("click", () => send({option: label}));
  li.append(b); return li;
}
function render(s) {
  const key = JSON.stringify(s);
  if (key === shown) return;
  shown = key; open = s.query;
  document.getElementById("question").textContent =
    s.query === null ? "No question open: the robot is working." : s.question;
  document.getElementById("options").replaceChildren(...s.options.map(option));
  for (const id of ["how", "halt", "typed"]) document.getElementById(id).hidden = s.query === null;
  document.getElementById("message").textContent = s.message;
}
async function poll() {
  try { render(await (await fetch("/state", {headers: {"@HEADER@": TOKEN}})).json()); } catch (e) {}
  setTimeout(poll, 500);
}
document.getElementById("halt").addEventListener("click", () => send({halt: true}));
document.getElementById("typed").addEventListener("submit", (ev) => {
  ev.preventDefault(); send({text: document.getElementById("action").value});
});
poll();
"""

_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>KnowNo: the robot asks</title>
<style>{style}</style></head><body>
<iframe id="scene" src="{meshcat}" title="Meshcat scene"></iframe>
<aside>
<h2>The robot asks</h2>
<div id="question">No question open: the robot is working.</div>
<p class="hint" id="how" hidden>Click your answer: the options, best first. The objects they
name glow yellow in the scene.</p>
<ol id="options"></ol>
<button type="button" id="halt" hidden>{none}</button>
<form id="typed" hidden>
<label for="action">Or type another action:</label>
<input id="action" name="action" autocomplete="off" maxlength="{typed_max}"
 placeholder="put the ... in the ...">
<button type="submit">Send</button>
</form>
<p id="message" role="alert"></p>
</aside>
<script>{script}</script></body></html>
"""


def _sha256(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode()).digest()).decode() + "'"


class HelpPage:
    """The page a person answers on (localhost only; answers must carry the page's token);
    ``url`` is where to open it.

    ``show`` sets what the page displays; answers arrive in ``answers`` as ``(query_id,
    kind, value)``: ``("option", label)``, ``("halt", None)`` or ``("text", typed)``. One
    page serves every episode of a run.
    """

    def __init__(self, meshcat: Meshcat, port: int = 0):
        self.meshcat = meshcat
        self._board = _Board()
        self.answers = self._board.answers
        # Only this page may answer: another site open in the browser cannot read the token.
        token = secrets.token_urlsafe(16)
        script = _SCRIPT.replace("@TOKEN@", token).replace("@HEADER@", TOKEN_HEADER)
        page = _PAGE.format(style=_STYLE, meshcat=html.escape(meshcat.web_url()),
                            none=html.escape(NONE_OF_THESE), typed_max=TYPED_MAX,
                            script=script).encode()
        scene = urllib.parse.urlsplit(meshcat.web_url())
        csp = (f"default-src 'none'; script-src {_sha256(script)}; style-src {_sha256(_STYLE)}; "
               f"connect-src 'self'; frame-src {scene.scheme}://{scene.netloc}; "
               "frame-ancestors 'none'; base-uri 'none'; form-action 'none'")
        # The server knows the board, not the page: no reference cycle keeps the Meshcat
        # alive until a garbage collection on some other thread (Drake forbids that).
        self._server = _Server(("localhost", port), _handler(self._board, page, token, csp))
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()
        self.url = f"http://localhost:{self._server.server_address[1]}/"

    def show(self, query: HelpQuery | None = None, options: list[tuple[str, str, bool]] = (),
             message: str = "") -> None:
        """Put ``query`` on the page: ``options`` are (label, text, has a button)."""
        self._board.set({"query": None if query is None else query.id,
                         "question": "" if query is None else query.question,
                         "options": [list(o) for o in options], "message": message})

    def state(self) -> dict:
        return self._board.get()

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()

    def __enter__(self) -> HelpPage:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Board:
    """What the page shows and the answers it got, shared with the server's threads."""

    def __init__(self):
        self.answers: queue.Queue[tuple[int, str, str | None]] = queue.Queue()
        self._lock = threading.Lock()
        self._state = {"query": None, "question": "", "options": [], "message": ""}

    def set(self, state: dict) -> None:
        with self._lock:
            self._state = state

    def get(self) -> dict:
        with self._lock:
            return dict(self._state)


class _Server(ThreadingHTTPServer):
    """At most CONNECTIONS_MAX connections at once (more are closed unread); a client that
    hangs up or times out is no error on the terminal."""

    daemon_threads = True
    request_queue_size = CONNECTIONS_MAX
    def __init__(self, *args):
        super().__init__(*args)
        self._slots = threading.BoundedSemaphore(CONNECTIONS_MAX)
        self.hosts = {f"{h}:{self.server_address[1]}" for h in LOOPBACK}  # Host values served

    def process_request(self, request, client_address):
        if not self._slots.acquire(blocking=False):
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self._slots.release()
            raise

    def process_request_thread(self, request, client_address):
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()

    def handle_error(self, request, client_address):
        if not isinstance(sys.exc_info()[1], OSError):  # a bug here is still shown
            super().handle_error(request, client_address)


def _answer(body: bytes) -> tuple[int, str, str | None] | None:
    """``(query, kind, value)`` of a POSTed answer; None when it is not one."""
    try:
        sent = json.loads(body)
    except (ValueError, RecursionError):
        return None
    if not isinstance(sent, dict) or type(sent.get("query")) is not int:
        return None
    given = [k for k in ("option", "halt", "text") if k in sent]
    if len(given) != 1:
        return None
    kind, value = given[0], sent[given[0]]
    if kind == "halt":
        return (sent["query"], kind, None) if value is True else None
    return (sent["query"], kind, value) if isinstance(value, str) else None


def _handler(board: _Board, body: bytes, token: str, csp: str):
    secret = token.encode()
    length = re.compile(r"[0-9]{1,6}")

    class Handler(BaseHTTPRequestHandler):
        timeout = SOCKET_TIMEOUT_S
        default_request_version = "HTTP/1.0"  # a status line even before a garbled request line

        def _allowed(self, needs_token: bool) -> bool:
            """Host is the page's, Origin (when sent) its own, and the token when needed;
            otherwise a 4xx is sent."""
            host = self.headers.get("Host", "")
            if host not in self.server.hosts:
                self._reply(403, "text/plain", b"wrong host")
                return False
            origin = self.headers.get("Origin")
            if origin is not None and origin != f"http://{host}":
                self._reply(403, "text/plain", b"forbidden")
                return False
            sent = self.headers.get(TOKEN_HEADER, "").encode("utf-8", "replace")
            if needs_token and not secrets.compare_digest(sent, secret):
                self._reply(403, "text/plain", b"forbidden")
                return False
            return True

        def do_GET(self):
            if self.path == "/":
                if self._allowed(needs_token=False):
                    self._reply(200, "text/html; charset=utf-8", body)
            elif self.path == "/state":
                if self._allowed(needs_token=True):
                    self._reply(200, "application/json", json.dumps(board.get()).encode())
            else:
                self._reply(404, "text/plain", b"not found")

        def do_POST(self):
            n = self.headers.get("Content-Length", "")
            n = int(n) if length.fullmatch(n) else 0
            if self.path != "/answer" or not 0 < n <= BODY_MAX:
                return self._reply(400, "text/plain", b"bad request")
            if not self._allowed(needs_token=True):
                return
            sent = _answer(self.rfile.read(n))
            if sent is None:
                return self._reply(400, "text/plain", b"bad request")
            board.answers.put(sent)
            self._reply(202, "text/plain", b"")

        def _reply(self, status: int, kind: str, data: bytes):
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("Content-Security-Policy", csp)
            self.send_header("X-Frame-Options", "DENY")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.send_header("Referrer-Policy", "no-referrer")
            self.end_headers()
            self.wfile.write(data)

        def send_error(self, code, message=None, explain=None):
            """http.server's own refusals (garbled request, unknown method, timeout), as
            plain text with this page's headers."""
            self.close_connection = True
            self._reply(code, "text/plain", self.responses.get(code, ("error",))[0].encode())

        def log_message(self, *args):  # quiet: the terminal shows the robot, not HTTP
            pass
    return Handler


def named_objects(query: HelpQuery, objects: tuple[str, ...]) -> list[str]:
    """The scene objects the options of the set name: moved ones and reference objects."""
    named = []
    for label in query.ranked:
        a = query.action_of(label)
        if a is not None:
            named += [*a.objects, *(o for o in objects if a.target == o or a.target.endswith(" " + o))]
    return list(dict.fromkeys(n for n in named if n in objects))


class MeshcatHuman(HumanSystem):
    """Asks on ``page`` (highlighting in its Meshcat): the ``observation`` input tells it
    where the objects are; ``setting`` and ``places`` are what typed actions may name."""

    def __init__(self, page: HelpPage, *, setting: str, places: tuple[str, ...], **kw):
        super().__init__(**kw)
        self._page, self._setting, self._places = page, setting, tuple(places)
        self._observation = self.DeclareAbstractInputPort(
            "observation", AbstractValue.Make(Observation(objects=())))

    def respond(self, context, query: HelpQuery) -> HumanResponse:
        seen: Observation = self._observation.Eval(context)
        meshcat = self._page.meshcat
        options = [(k, render_action(query.action_of(k), self._setting)
                    if query.action_of(k) is not None else dict(query.options)[k],
                    query.action_of(k) is not None) for k in query.ranked]
        for name in named_objects(query, seen.object_names):
            path = f"{HIGHLIGHT}/{name}"
            meshcat.SetObject(path, Sphere(get_object(name).footprint_radius + 0.03), HIGHLIGHT_RGBA)
            meshcat.SetTransform(path, RigidTransform(seen.find(name).position))
        self._page.show(query, options)
        try:
            return self._wait(query, options, seen.object_names)
        finally:
            meshcat.Delete(HIGHLIGHT)
            self._page.show()

    def _wait(self, query: HelpQuery, options, objects) -> HumanResponse:
        choosable = {label for label, _, has_button in options if has_button}
        while True:
            qid, kind, value = self._page.answers.get()
            if qid != query.id:
                continue  # an answer to a question no longer open
            if kind == "halt":
                return HumanResponse(query.id, halt=True)
            if kind == "option":
                if value in choosable:
                    return HumanResponse(query.id, label=value)
                continue
            resp, why = read_typed_action(value, query, setting=self._setting, objects=objects,
                                          places=self._places)
            if resp is not None:
                return resp
            self._page.show(query, options, why)
