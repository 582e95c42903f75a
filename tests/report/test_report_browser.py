"""The report page in a real browser: headless Chromium, driven by Playwright.

The page must load with no console error and no request beyond its own file, a click on the
block ``arm`` must plot ``arm.x`` (with the other outputs of the arm), a click on a wire must
plot the signal it carries, hovering must show values, and a screenshot is taken.

Chromium comes from Debian's packages (``.ci/run`` installs it); where it is missing the test
skips with the reason, and fails instead where ``BLOCKS_TESTS_REQUIRE_NATIVE`` is set (CI).
"""

from __future__ import annotations

import os
import shutil

import pytest

from blocks.report import write_report
from tests.fmu.native_tools import missing_tool
from tests.report.pages import FIGURE1, ROOT, run

#: Chromium's flags for a machine with no display and a closed network: no sandbox (root in a
#: container), no GPU, and none of the background connections it would otherwise try.
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_path() -> str:
    """The Chromium program to drive ($BLOCKS_TESTS_CHROMIUM, else chromium on PATH)."""
    found = os.environ.get("BLOCKS_TESTS_CHROMIUM") or next(
        (p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None
    )
    if not found:
        missing_tool("no Chromium: install Debian's chromium package to test the report page")
    return found


@pytest.fixture(scope="module")
def browser():
    executable = chromium_path()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing_tool("no playwright: pip install playwright (the test extra has it)")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=executable, args=CHROMIUM_FLAGS, headless=True
        )
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("figure1") / "results"
    assert run("run", FIGURE1, "--out", out, "--duration", "6", "--engine", "python") == 0
    return write_report(out)


@pytest.fixture(scope="module")
def subsystems_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("figure1_subsystems") / "results"
    diagram = ROOT / "diagrams" / "figure1_subsystems.yaml"
    assert run("run", diagram, "--out", out, "--duration", "1", "--engine", "python") == 0
    return write_report(out)


def plotted(page) -> list[str]:
    """The names of the traces the page's plot shows now."""
    return page.evaluate("Array.from(document.getElementById('plot').data || [], d => d.name)")


def watched_page(browser, uri: str):
    """A page opened at ``uri`` and ready, the console's messages and errors said in
    ``problems``, every address it requests in ``requests``."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}"))
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(uri)
    page.wait_for_selector("body[data-ready=true]")
    return page, problems, requests


def test_the_page_loads_clean_and_a_click_on_the_arm_plots_arm_x(browser, report, tmp_path):
    page, problems, requests = watched_page(browser, report.as_uri())

    # A click on the arm's box (on its title text, as a user would) plots its outputs.
    page.locator("#drawing text", has_text="two_link_arm").first.click()
    page.wait_for_function("document.getElementById('plot').data !== undefined")
    names = plotted(page)
    assert "arm.x[0]" in names and "arm.x[1]" in names and "arm.F[0]" in names
    assert page.inner_text("#plot-title").startswith("block arm")
    assert page.locator('rect.block[data-block="arm"].selected').count() == 1
    axis_titles = page.locator("#plot .g-ytitle text").all_text_contents()
    assert "arm.x (m)" in axis_titles

    # Hovering over the plot shows the values there.
    drag = page.locator("#plot .nsewdrag").first
    drag.scroll_into_view_if_needed()
    box = drag.bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
    page.wait_for_function("document.querySelector('#plot .hoverlayer').textContent.length > 0")
    hover = page.locator("#plot .hoverlayer").text_content()
    assert "arm.x[0]" in hover and any(c.isdigit() for c in hover)

    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 50_000
    assert problems == []
    assert requests == [report.as_uri()]
    page.close()


def test_a_click_on_a_wire_plots_the_signal_it_carries(browser, report):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(report.as_uri())
    page.wait_for_selector("body[data-ready=true]")
    wire = page.locator('#drawing path.wire-hit[data-source="impedance.xa"]').first
    wire.dispatch_event("click")
    page.wait_for_function(
        "Array.from(document.getElementById('plot').data, d => d.name).includes('impedance.xa[0]')"
    )
    assert plotted(page) == ["impedance.xa[0]", "impedance.xa[1]"]
    assert page.inner_text("#plot-title").startswith("wire impedance.xa -> ")
    # A wire whose signal is not recorded says so.
    page.locator('#drawing path.wire-hit[data-source="force_error.y"]').first.dispatch_event(
        "click"
    )
    assert "nothing of it is recorded" in page.inner_text("#plot-title")
    # A signal's button plots that signal alone; the address can name one too.
    page.locator('#signal-list button[data-signal="controller.theta_hat"]').click()
    assert plotted(page) == ["controller.theta_hat[0]", "controller.theta_hat[1]"]
    page.goto(report.as_uri() + "#arm.F")
    page.reload()
    page.wait_for_selector("body[data-ready=true]")
    assert plotted(page) == ["arm.F[0]", "arm.F[1]"]
    page.close()


#: What a text of a results folder would do if it got into the page unescaped (or if the page
#: were edited afterwards): run an inline script, an event handler, a javascript: address,
#: and send the page's data away in a form.
INJECTED = """
<script>document.title = "script ran";</script>
<img src="data:image/png;base64,AA==" onerror="document.title = 'handler ran'">
<a id="js-link" href="javascript:document.title = 'link ran'">link</a>
<form id="leak" action="http://127.0.0.1:9/collect" method="post">
<input name="data" value="the run's secrets"><button id="send" type="submit">send</button>
</form>
"""


def test_an_injected_script_or_form_can_neither_run_nor_send(browser, report, tmp_path):
    """The page's policy is a wall behind the escaping: what got in cannot run or submit."""
    page_text = report.read_text(encoding="utf-8")
    assert page_text.count("<main>") == 1
    hostile = tmp_path / "hostile.html"
    hostile.write_text(page_text.replace("<main>", "<main>" + INJECTED), encoding="utf-8")
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    console: list[str] = []
    page.on("console", lambda m: console.append(m.text))
    page.goto(hostile.as_uri())
    page.wait_for_selector("body[data-ready=true]")  # the page's own two scripts ran
    title = "figure1 · blocks report"
    assert page.evaluate("document.title") == title  # the injected script and handler did not
    assert any("Executing inline script violates" in c for c in console), console
    assert any("Executing inline event handler violates" in c for c in console), console
    with page.expect_console_message(lambda m: "Running the JavaScript URL violates" in m.text):
        page.click("#js-link", no_wait_after=True)
    with page.expect_console_message(lambda m: "form-action 'none'" in m.text):
        page.click("#send", no_wait_after=True)
    # (page.title() reads '' after a refused navigation in Playwright; the document's stays.)
    assert page.evaluate("[document.title, location.href]") == [title, hostile.as_uri()]
    assert requests == [hostile.as_uri()]
    page.close()


def drawn_blocks(page) -> list[str]:
    """The boxes of the drawing shown now."""
    return page.evaluate(
        "Array.from(document.querySelectorAll('#drawing rect.block'), r => r.dataset.block)"
    )


def test_a_click_on_a_subsystem_opens_its_inside_and_the_path_leads_back(
    browser, subsystems_report, tmp_path
):
    uri = subsystems_report.as_uri()
    page, problems, requests = watched_page(browser, uri)
    assert drawn_blocks(page) == ["trajectory", "controller", "arm"]
    assert page.inner_text("#view-path") == "figure1_subsystems"

    # A click on the controller's box (on its type, as a user would) draws its inside and
    # plots its output.
    page.locator("#drawing text", has_text="adaptive_impedance_controller").first.click()
    page.wait_for_function("location.hash === '#controller'")
    inside = drawn_blocks(page)
    assert "controller.impedance" in inside and "controller.xd" in inside and "arm" not in inside
    assert page.inner_text("#view-path") == (
        "figure1_subsystems \u203a controller (adaptive_impedance_controller)"
    )
    assert plotted(page) == ["controller.Fa[0]", "controller.Fa[1]"]
    assert page.inner_text("#plot-title").startswith("subsystem controller")
    # Its blocks and wires plot their signals as at the top level, by their scoped names.
    page.locator("#drawing text", has_text="impedance_filter").first.click()
    assert plotted(page)[:2] == ["controller.impedance.xa[0]", "controller.impedance.xa[1]"]
    assert page.locator('rect.block[data-block="controller.impedance"].selected').count() == 1
    # The wire from the input terminal xd carries what drives it from outside.
    page.locator('#drawing path.wire-hit[data-source="controller.xd.xd"]').first.dispatch_event(
        "click"
    )
    assert plotted(page) == ["trajectory.xd[0]", "trajectory.xd[1]"]
    shot = tmp_path / "inside.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 50_000

    # The browser's Back leads out, to the top level with the controller's box marked.
    page.go_back()
    page.wait_for_function("document.querySelector('#drawing rect[data-block=arm]') !== null")
    assert drawn_blocks(page) == ["trajectory", "controller", "arm"]
    assert page.locator('rect.block[data-block="controller"].selected').count() == 1
    # ... and the path above the drawing leads out as well.
    page.go_forward()
    page.wait_for_function("location.hash === '#controller'")
    assert "controller.adaptive" in drawn_blocks(page)
    page.locator("#view-path button", has_text="figure1_subsystems").click()
    assert drawn_blocks(page) == ["trajectory", "controller", "arm"]

    # An address names a signal inside: its subsystem opens and the signal is plotted.
    page.goto(uri + "#controller.lambda_filter.v")
    page.reload()
    page.wait_for_selector("body[data-ready=true]")
    assert "controller.lambda_filter" in drawn_blocks(page)
    assert plotted(page) == ["controller.lambda_filter.v[0]", "controller.lambda_filter.v[1]"]
    assert problems == []
    assert set(requests) == {uri}  # (a request's address has no fragment)
    page.close()
