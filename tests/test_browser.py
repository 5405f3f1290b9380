"""The help page and the report in a real headless browser (Debian's chromium, driven by
playwright). A person answers a running episode on the page: the acceptable option ends
with the Coke can in the bin, "none of these" halts, and bad typed text is refused on the
page. A hostile page on another origin cannot answer or halt the robot (through Meshcat's
websocket, the help page, or DNS rebinding). The report opens offline without console
errors, every recording loading."""
from __future__ import annotations

import json
import os
import shutil
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from planners.actions import Action
from planners.llm.questions import help_question
from knowno_drake.episode import run_episode
from knowno_drake.meshcat_human import NONE_OF_THESE, HelpPage, MeshcatHuman
from station.viewer import new_meshcat
from conftest import make_artifact, require
from test_episode import SCENARIO, fixed_mcqa

try:
    from playwright import sync_api as playwright
except ImportError:  # the test extra: pip install playwright
    playwright = None

CHROMIUM = shutil.which("chromium")

OPTIONS = {"A": Action(("Coke can",), "right bin", "right"), "B": Action(("Coke can",), "left bin", "left"),
           "C": Action(("mango",), "left bin", "left"), "D": Action(("Coke can",), "hand-over", "left"), "E": None}
SCORES = {"A": 0.4, "B": 0.35, "C": 0.1, "D": 0.1, "E": 0.05}
TIMEOUT_MS = 60_000


@pytest.fixture(autouse=True)
def browser():
    """Every case here drives chromium: skipped without it, failed under KNOWNO_REQUIRE_ALL=1."""
    require(playwright is not None, "playwright is not installed (pip install playwright)")
    require(CHROMIUM is not None, "no chromium browser (.ci/run installs Debian's)")


@pytest.fixture(scope="module")
def page_server():
    with HelpPage(new_meshcat()) as page:
        yield page


def _episode_answered_in_browser(page: HelpPage, person, browser_args=()) -> tuple:
    """Runs the episode here (Meshcat is used from the thread that made it) while
    ``person(tab, browser)`` answers in a headless browser in another thread."""
    mcqa, _ = fixed_mcqa(OPTIONS, SCORES)
    human = MeshcatHuman(page, setting="bimanual", places=("left bin", "right bin", "hand-over"))
    seen = {}

    def browse():
        try:
            with playwright.sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM,
                                            args=["--no-sandbox", *browser_args])
                tab = browser.new_page(viewport={"width": 1400, "height": 800})
                tab.goto(page.url)
                tab.locator("#options li").first.wait_for(timeout=TIMEOUT_MS)
                seen.update(person(tab, browser) or {})
                tab.get_by_text("No question open").wait_for(timeout=TIMEOUT_MS)
                browser.close()
        except BaseException as e:  # re-raised in the test's thread (Drake's errors are SystemExit)
            seen["error"] = e
            page.answers.put((page.state()["query"], "halt", None))  # ends the episode
    t = threading.Thread(target=browse, daemon=True)
    t.start()
    r = run_episode(SCENARIO, artifact=make_artifact(0.7), mcqa=mcqa, question=help_question,
                    human=human, meshcat=page.meshcat)
    t.join(timeout=120)
    if "error" in seen:
        raise seen["error"]
    return r, seen


def test_clicking_the_acceptable_option_completes_the_task(page_server):
    def person(tab, browser):
        seen = {"options": tab.locator("#options li").all_inner_texts(),
                "halt": tab.locator("#halt").inner_text()}
        if os.environ.get("KNOWNO_SCREENSHOT"):  # docs/help-page.png is taken here
            tab.screenshot(path=os.environ["KNOWNO_SCREENSHOT"])
        tab.get_by_role("button", name="B) put the Coke can in the left bin").click()
        return seen
    r, seen = _episode_answered_in_browser(page_server, person)
    assert seen["options"] == ["A) put the Coke can in the right bin with the right arm",
                               "B) put the Coke can in the left bin with the left arm"]  # ranked
    assert seen["halt"] == NONE_OF_THESE
    assert r.answers[0][1].label == "B" and r.finish_reason == "all steps done"
    assert r.plan_success and r.task_success
    assert not page_server.meshcat.HasPath("/knowno/highlight")  # gone with the question


def test_bad_text_is_refused_and_none_of_these_halts(page_server):
    pwned = Path("/tmp/knowno-pwned")

    def person(tab, browser):
        box, message = tab.locator("#action"), tab.locator("#message")
        for text, why in [("put the banana in the left bin", "not an action in this scene"),
                          ("", "Type an action first"),
                          (f"__import__('os').system('touch {pwned}')", "not an action in this scene")]:
            box.fill(text)
            tab.get_by_role("button", name="Send").click()
            playwright.expect(message).to_contain_text(why, timeout=TIMEOUT_MS)
        tab.get_by_role("button", name=NONE_OF_THESE).click()
    r, _ = _episode_answered_in_browser(page_server, person)
    assert len(r.answers) == 1 and r.answers[0][1].halt  # the refused texts were no answers
    assert r.finish_reason.startswith("the human halted") and not r.plans and not r.task_success
    assert not pwned.exists()


HOSTILE = """<!DOCTYPE html><html><body><script>
function str(s) {  // msgpack: a UTF-8 string
  const b = new TextEncoder().encode(s);
  const head = b.length < 32 ? [0xa0 | b.length] : b.length < 256 ? [0xd9, b.length]
                                                 : [0xda, b.length >> 8, b.length & 255];
  return [...head, ...b];
}
function click(name) {  // what Meshcat's own button sends: {type: "button", name}, msgpack
  return new Uint8Array([0x82, ...str("type"), ...str("button"), ...str("name"), ...str(name)]);
}
async function attack(ws_url, help, names) {
  const log = [];
  await new Promise((done) => {  // Meshcat's websocket: click buttons as its own controls do
    const ws = new WebSocket(ws_url);
    ws.onopen = () => {
      for (const name of names) ws.send(click(name));
      log.push("meshcat websocket open"); setTimeout(done, 1000);
    };
    ws.onerror = () => { log.push("meshcat websocket refused"); done(); };
    setTimeout(done, 10000);
  });
  for (const path of ["/", "/state"]) {  // read the page (its token) or the question
    try { log.push(path + " read: " + (await (await fetch(help + path)).text()).slice(0, 40)); }
    catch (e) { log.push(path + " not readable"); }
  }
  for (let query = 0; query < 20; query++) for (const answer of [{option: "C"}, {halt: true}]) {
    const body = JSON.stringify({query, token: "guess", ...answer});
    await fetch(help + "/answer", {method: "POST", mode: "no-cors", body,
                                    headers: {"Content-Type": "text/plain"}}).catch(() => {});
    await fetch(help + "/answer", {method: "POST", body, headers: {"Content-Type":
      "application/json", "X-KnowNo-Token": "guess"}}).catch(() => log.push("preflight refused"));
  }
  return log;
}
async function rebound() {  // served as http://evil.test:PORT, that name now resolving to 127.0.0.1
  const log = [];
  const page = await (await fetch("/")).text();
  const token = (page.match(/const TOKEN = "([^"]+)"/) || [null, "none"])[1];
  log.push("page: " + page.slice(0, 40), "token: " + token);
  const state = await fetch("/state", {headers: {"X-KnowNo-Token": token}});
  log.push("state: " + state.status);
  for (let query = 0; query < 20; query++) {
    const r = await fetch("/answer", {method: "POST", body: JSON.stringify({query, option: "C"}),
      headers: {"Content-Type": "application/json", "X-KnowNo-Token": token}});
    log.push("answer: " + r.status);
  }
  return log;
}
</script></body></html>"""


def test_a_hostile_page_cannot_answer_or_halt(page_server):
    """Another site open in the person's browser tries every way in while the question is
    open; the robot waits, then takes the person's answer."""
    meshcat = page_server.meshcat
    hostile, ws_url = HOSTILE.encode(), meshcat.ws_url()  # Meshcat only from this thread

    class Serve(BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(hostile)

        def log_message(self, *args):
            pass
    site = ThreadingHTTPServer(("127.0.0.1", 0), Serve)
    threading.Thread(target=site.serve_forever, daemon=True).start()
    help_port = page_server.url.rsplit(":", 1)[1].strip("/")
    names = ["probe", NONE_OF_THESE, "B) put the Coke can in the left bin with the left arm"]

    def person(tab, browser):
        evil = browser.new_page()
        evil.goto(f"http://127.0.0.1:{site.server_address[1]}/")
        seen = {"cross-origin": evil.evaluate("([w, h, n]) => attack(w, h, n)",
                                              [ws_url, page_server.url.rstrip("/"), names])}
        rebinding = browser.new_page()  # the attacker's page, then its name rebound to 127.0.0.1
        rebinding.route(f"http://evil.test:{help_port}/attack", lambda route: route.fulfill(
            status=200, content_type="text/html", body=hostile))
        rebinding.goto(f"http://evil.test:{help_port}/attack")
        seen["rebinding"] = rebinding.evaluate("rebound()")
        seen["still open"] = tab.locator("#question").inner_text()
        tab.get_by_role("button", name="B) put the Coke can in the left bin").click()
        return seen
    meshcat.AddButton("probe")
    try:
        # Chromium's Private Network Access would refuse the rebound page's requests to
        # loopback by itself; other browsers have none, so it is off: the page's checks must.
        r, seen = _episode_answered_in_browser(page_server, person, [
            "--host-resolver-rules=MAP evil.test 127.0.0.1", "--disable-features="
            "BlockInsecurePrivateNetworkRequests,PrivateNetworkAccessSendPreflights,LocalNetworkAccessChecks"])
        probe_clicks = meshcat.GetButtonClicks("probe")
    finally:
        meshcat.DeleteButton("probe")
        site.shutdown()
        site.server_close()
    print(json.dumps(seen, indent=1))
    assert "meshcat websocket open" in seen["cross-origin"] and probe_clicks >= 1  # it got through
    assert "/ not readable" in seen["cross-origin"] and "/state not readable" in seen["cross-origin"]
    assert seen["rebinding"][:3] == ["page: wrong host", "token: none", "state: 403"]
    assert set(seen["rebinding"][3:]) == {"answer: 403"}
    assert "No question open" not in seen["still open"]  # nothing answered it meanwhile
    assert [a.label for _, a in r.answers] == ["B"] and not r.answers[0][1].halt
    assert r.finish_reason == "all steps done" and r.task_success


def test_report_html_opens_offline_with_every_recording(tmp_path):
    from knowno_drake.human import ScriptedHuman
    from knowno_drake.report import write_reports

    mcqa, _ = fixed_mcqa(OPTIONS, SCORES)
    results = [run_episode(SCENARIO, artifact=make_artifact(0.7), mcqa=mcqa, question=help_question,
                           human=ScriptedHuman(script), meshcat=new_meshcat(),
                           recording=tmp_path / f"episode-{i}.html") for i, script in ((1, ["B"]), (2, [None]))]
    write_reports(tmp_path, "Test episodes.", results, {"bimanual": make_artifact(0.7)})
    errors = []
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        tab = browser.new_page()
        tab.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        tab.on("pageerror", lambda e: errors.append(str(e)))
        tab.route("http*://**", lambda route: route.abort())  # offline: nothing but the directory
        tab.goto((tmp_path / "report.html").as_uri(), wait_until="load")
        frames = [f for f in tab.frames if f != tab.main_frame]
        loaded = [f.name or f.url for f in frames if f.locator("canvas").count() > 0]
        text = tab.locator("body").inner_text()
        browser.close()
    assert errors == []
    assert len(frames) == 2 and len(loaded) == 2  # each recording's Meshcat scene rendered
    assert "put the Coke can in the left bin with the left arm" in text and "Human answer: halted" in text
