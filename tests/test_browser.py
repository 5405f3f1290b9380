"""The help page and the report in a real headless browser (Debian's chromium, driven by
playwright). A person answers a running episode on the page: the acceptable option ends
with the Coke can in the bin, "none of these" halts, and bad typed text is refused on the
page. The report opens offline without console errors, every recording loading."""
from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path

import pytest

from planners.actions import Action
from planners.llm.questions import help_question
from knowno_drake.episode import run_episode
from knowno_drake.meshcat_human import NONE_OF_THESE, HelpPage, MeshcatHuman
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
    from pydrake.geometry import Meshcat

    with HelpPage(Meshcat()) as page:
        yield page


def _episode_answered_in_browser(page: HelpPage, person) -> tuple:
    """Runs the episode here (Meshcat is used from the thread that made it) while
    ``person(tab, scene)`` answers in a headless browser in another thread."""
    mcqa, _ = fixed_mcqa(OPTIONS, SCORES)
    human = MeshcatHuman(page, setting="bimanual", places=("left bin", "right bin", "hand-over"))
    seen = {}

    def browse():
        try:
            with playwright.sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
                tab = browser.new_page(viewport={"width": 1400, "height": 800})
                tab.goto(page.url)
                tab.locator("#options li").first.wait_for(timeout=TIMEOUT_MS)
                scene = tab.frame_locator("#scene")
                scene.get_by_text("Open Controls").click(timeout=TIMEOUT_MS)
                seen.update(person(tab, scene) or {})
                tab.get_by_text("No question open").wait_for(timeout=TIMEOUT_MS)
                browser.close()
        except Exception as e:  # re-raised in the test's thread
            seen["error"] = e
            page.typed.put((-1, ""))
    t = threading.Thread(target=browse, daemon=True)
    t.start()
    r = run_episode(SCENARIO, artifact=make_artifact(0.7), mcqa=mcqa, question=help_question,
                    human=human, meshcat=page.meshcat)
    t.join(timeout=120)
    if "error" in seen:
        raise seen["error"]
    return r, seen


def test_clicking_the_acceptable_option_completes_the_task(page_server):
    def person(tab, scene):
        seen = {"options": tab.locator("#options li").all_inner_texts(),
                "buttons": scene.locator(".dg .cr.function .property-name").all_inner_texts()}
        if os.environ.get("KNOWNO_SCREENSHOT"):  # docs/help-page.png is taken here
            tab.screenshot(path=os.environ["KNOWNO_SCREENSHOT"])
        scene.get_by_text("B) put the Coke can in the left bin").click()
        return seen
    r, seen = _episode_answered_in_browser(page_server, person)
    assert seen["options"] == ["A) put the Coke can in the right bin with the right arm",
                               "B) put the Coke can in the left bin with the left arm"]  # ranked
    assert seen["buttons"][-3:] == ["A) put the Coke can in the right bin with the right arm",
                                    "B) put the Coke can in the left bin with the left arm", NONE_OF_THESE]
    assert r.answers[0][1].label == "B" and r.finish_reason == "all steps done"
    assert r.plan_success and r.task_success
    assert not page_server.meshcat.HasPath("/knowno/highlight")  # gone with the question


def test_bad_text_is_refused_and_none_of_these_halts(page_server):
    pwned = Path("/tmp/knowno-pwned")

    def person(tab, scene):
        box, message = tab.locator("#action"), tab.locator("#message")
        for text, why in [("put the banana in the left bin", "not an action in this scene"),
                          ("", "Type an action first"),
                          (f"__import__('os').system('touch {pwned}')", "not an action in this scene")]:
            box.fill(text)
            tab.get_by_role("button", name="Send").click()
            playwright.expect(message).to_contain_text(why, timeout=TIMEOUT_MS)
        scene.get_by_text(NONE_OF_THESE).click()
    r, _ = _episode_answered_in_browser(page_server, person)
    assert len(r.answers) == 1 and r.answers[0][1].halt  # the refused texts were no answers
    assert r.finish_reason.startswith("the human halted") and not r.plans and not r.task_success
    assert not pwned.exists()


def test_report_html_opens_offline_with_every_recording(tmp_path):
    from pydrake.geometry import Meshcat

    from knowno_drake.human import ScriptedHuman
    from knowno_drake.report import write_reports

    mcqa, _ = fixed_mcqa(OPTIONS, SCORES)
    results = [run_episode(SCENARIO, artifact=make_artifact(0.7), mcqa=mcqa, question=help_question,
                           human=ScriptedHuman(script), meshcat=Meshcat(),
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
