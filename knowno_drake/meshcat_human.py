"""A person answering the robot in the browser, beside the live Meshcat scene.

:class:`HelpPage` serves one page on localhost: the live Meshcat view (an iframe of
``meshcat.web_url()``) with a panel showing the open question, the options of the
prediction set ranked as in the query, and a box to type another action. The options and
"none of these" are Meshcat buttons (``AddButton``/``GetButtonClicks``/``DeleteButton``)
in the scene's control panel. :class:`MeshcatHuman` is the human system: it puts each help
query on the page, highlights the objects the options name, and blocks the simulation
until an answer comes (it waits on the page's queue, polling the buttons at ``poll_s``;
no busy loop). Typed text is read by the setting's action grammar
(:func:`planners.llm.grammar.parse_action`), which only ever returns names of the scene:
anything else is refused on the page and asked again. Text is never executed.
"""
from __future__ import annotations

import html
import json
import queue
import secrets
import threading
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

_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>KnowNo: the robot asks</title>
<style>
body {{ margin: 0; display: flex; height: 100vh; font: 16px system-ui, sans-serif; }}
iframe {{ flex: 1; border: 0; }}
aside {{ width: 380px; padding: 16px; background: #f4f4f8; overflow-y: auto; }}
#question {{ font-size: 20px; font-weight: 600; margin: 8px 0 12px; }}
#message {{ color: #b00020; min-height: 1.2em; }}
li {{ margin: 4px 0; }} input {{ width: 100%; box-sizing: border-box; padding: 6px; }}
.hint {{ color: #555; font-size: 14px; }}
</style></head><body>
<iframe id="scene" src="{meshcat}" title="Meshcat scene"></iframe>
<aside>
<h2>The robot asks</h2>
<div id="question">No question open: the robot is working.</div>
<ol id="options"></ol>
<p class="hint" id="how" hidden>Click your answer in the scene's control panel
(<b>Open Controls</b>, top right): one button per option, best first, and
<b>{none}</b>. The objects the options name glow yellow.</p>
<form id="typed" hidden>
<label for="action">Or type another action:</label>
<input id="action" name="action" autocomplete="off" maxlength="{typed_max}"
 placeholder="put the ... in the ...">
<button type="submit">Send</button>
</form>
<p id="message" role="alert"></p>
</aside>
<script>
let open = null;
function render(s) {{
  open = s.query;
  document.getElementById("question").textContent =
    s.query === null ? "No question open: the robot is working." : s.question;
  const ol = document.getElementById("options");
  ol.replaceChildren(...s.options.map(([label, text]) => {{
    const li = document.createElement("li"); li.textContent = label + ") " + text; return li; }}));
  document.getElementById("how").hidden = s.query === null;
  document.getElementById("typed").hidden = s.query === null;
  document.getElementById("message").textContent = s.message;
}}
async function poll() {{
  try {{ render(await (await fetch("/state")).json()); }} catch (e) {{}}
  setTimeout(poll, 500);
}}
document.getElementById("typed").addEventListener("submit", async (ev) => {{
  ev.preventDefault();
  const text = document.getElementById("action").value;
  await fetch("/answer", {{method: "POST", headers: {{"Content-Type": "application/json"}},
                          body: JSON.stringify({{query: open, text, token: "{token}"}})}});
  document.getElementById("message").textContent = "checking...";
}});
poll();
</script></body></html>
"""


class HelpPage:
    """The page a person answers on (localhost only; typed answers must carry the page's
token); ``url`` is where to open it.

    ``show`` sets what the page displays; typed answers arrive in ``typed`` as
    ``(query_id, text)``. One page serves every episode of a run.
    """

    def __init__(self, meshcat: Meshcat, host: str = "localhost", port: int = 0):
        self.meshcat = meshcat
        self._board = _Board()
        self.typed = self._board.typed
        # Only this page may answer: another site open in the browser cannot read the token.
        token = secrets.token_urlsafe(16)
        page = _PAGE.format(meshcat=html.escape(meshcat.web_url()), none=html.escape(NONE_OF_THESE),
                            typed_max=TYPED_MAX, token=token).encode()
        # The server knows the board, not the page: no reference cycle keeps the Meshcat
        # alive until a garbage collection on some other thread (Drake forbids that).
        self._server = ThreadingHTTPServer((host, port), _handler(self._board, page, token))
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()
        self.url = f"http://{host}:{self._server.server_address[1]}/"

    def show(self, query: HelpQuery | None = None, options: list[tuple[str, str]] = (),
             message: str = "") -> None:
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
    """What the page shows and the typed answers it got, shared with the server's threads."""

    def __init__(self):
        self.typed: queue.Queue[tuple[int, str]] = queue.Queue()
        self._lock = threading.Lock()
        self._state = {"query": None, "question": "", "options": [], "message": ""}

    def set(self, state: dict) -> None:
        with self._lock:
            self._state = state

    def get(self) -> dict:
        with self._lock:
            return dict(self._state)


def _handler(board: _Board, body: bytes, token: str):
    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):
            if self.path == "/":
                self._reply(200, "text/html; charset=utf-8", body)
            elif self.path == "/state":
                self._reply(200, "application/json", json.dumps(board.get()).encode())
            else:
                self._reply(404, "text/plain", b"not found")

        def do_POST(self):
            n = self.headers.get("Content-Length", "")
            n = int(n) if n.isdigit() else 0
            if self.path != "/answer" or not 0 < n <= BODY_MAX:
                return self._reply(400, "text/plain", b"bad request")
            try:
                sent = json.loads(self.rfile.read(n))
                qid, text = int(sent["query"]), str(sent["text"])
            except (ValueError, KeyError, TypeError):
                return self._reply(400, "text/plain", b"bad request")
            if not secrets.compare_digest(str(sent.get("token")), token):
                return self._reply(403, "text/plain", b"forbidden")
            board.typed.put((qid, text))
            self._reply(202, "text/plain", b"")

        def _reply(self, status: int, kind: str, data: bytes):
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(data)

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
    """Asks on ``page`` (and its Meshcat): the ``observation`` input tells it where the
    objects are; ``setting`` and ``places`` are what typed actions may name."""

    def __init__(self, page: HelpPage, *, setting: str, places: tuple[str, ...],
                 poll_s: float = 0.1, **kw):
        super().__init__(**kw)
        self._page, self._setting, self._places, self._poll_s = page, setting, tuple(places), poll_s
        self._observation = self.DeclareAbstractInputPort(
            "observation", AbstractValue.Make(Observation(objects=())))

    def respond(self, context, query: HelpQuery) -> HumanResponse:
        seen: Observation = self._observation.Eval(context)
        meshcat = self._page.meshcat
        buttons = {f"{k}) {render_action(query.action_of(k), self._setting)}": k
                   for k in query.ranked if query.action_of(k) is not None}
        buttons[NONE_OF_THESE] = None
        options = [(k, dict(query.options)[k]) for k in query.ranked]
        for name in buttons:
            meshcat.AddButton(name)
        for name in named_objects(query, seen.object_names):
            path = f"{HIGHLIGHT}/{name}"
            meshcat.SetObject(path, Sphere(get_object(name).footprint_radius + 0.03), HIGHLIGHT_RGBA)
            meshcat.SetTransform(path, RigidTransform(seen.find(name).position))
        self._page.show(query, options)
        try:
            return self._wait(query, buttons, options, seen.object_names)
        finally:
            for name in buttons:
                meshcat.DeleteButton(name)
            meshcat.Delete(HIGHLIGHT)
            self._page.show()

    def _wait(self, query: HelpQuery, buttons: dict[str, str | None], options, objects) -> HumanResponse:
        meshcat = self._page.meshcat
        while True:
            for name, label in buttons.items():
                if meshcat.GetButtonClicks(name):
                    return HumanResponse(query.id, label=label) if label else HumanResponse(query.id, halt=True)
            try:
                qid, text = self._page.typed.get(timeout=self._poll_s)
            except queue.Empty:
                continue
            if qid != query.id:
                continue
            resp, why = read_typed_action(text, query, setting=self._setting, objects=objects,
                                          places=self._places)
            if resp is not None:
                return resp
            self._page.show(query, options, why)
