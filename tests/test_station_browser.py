"""The ground station in a real browser: Debian's chromium, driven headless by Playwright,
loads the page from a running `gozone simulate --live`, sees the step change, makes no request
off loopback, is refused a tokenless abort (the mission goes on), and aborts the mission with
the button.

Set ``GOZONE_STATION_SCREENSHOT=docs/station.png`` to keep the screenshot it takes mid-run
(docs/station.md shows it).
"""

from __future__ import annotations

import json
import os
import shutil
from urllib.parse import urlparse

import pytest

CHROMIUM = next((p for p in ("/usr/bin/chromium", shutil.which("chromium") or "",
                             shutil.which("chromium-browser") or "") if p and os.path.exists(p)),
                None)
playwright = pytest.importorskip("playwright.sync_api",
                                 reason="no Playwright: pip install playwright")
if CHROMIUM is None:
    pytest.skip("no browser: Debian's chromium is not installed (apt-get install chromium)",
                allow_module_level=True)

from livesim import LiveRun  # noqa: E402

QUERY = "loop small_l 1 time then reach b2"
LOOPBACK = {"127.0.0.1", "localhost", "::1"}


@pytest.fixture
def browser():
    with playwright.sync_playwright() as p:
        try:
            b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                  args=["--no-sandbox", "--disable-gpu"])
        except Exception as exc:  # a chromium that cannot start here (no sandbox support...)
            pytest.skip(f"no browser: {CHROMIUM} does not start ({str(exc).splitlines()[0]})")
        yield b
        b.close()


def test_station_follows_the_run_refuses_a_tokenless_abort_and_aborts(browser, tmp_path):
    log = tmp_path / "live.mcap"
    run = LiveRun(QUERY, "--json", "--mcap", log, realtime=12, linger=20)
    try:
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        requests, off_loopback = [], []

        def watch(route):  # every request the page makes, loopback or not
            url = route.request.url
            requests.append(url)
            if urlparse(url).hostname not in LOOPBACK:
                off_loopback.append(url)
                return route.abort()
            return route.continue_()
        page.route("**/*", watch)
        page.goto(run.station_url)
        page.wait_for_selector("#net svg circle.marked", timeout=20000)
        page.wait_for_function("() => document.getElementById('step').dataset.step !== ''",
                               timeout=20000)
        first = page.get_attribute("#step", "data-step")
        page.wait_for_function(
            f"() => document.getElementById('step').dataset.step !== '{first}'", timeout=30000)
        second = page.get_attribute("#step", "data-step")
        assert int(second) > int(first)
        assert page.locator("#status").inner_text().startswith("running")
        # The bathymetry and the track are drawn: the map canvas is not blank.
        drawn = page.evaluate("""() => { const c = document.getElementById('map');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i]) n++; return n; }""")
        assert drawn > 10000
        # A POST without the token is refused; the mission goes on.
        status = page.evaluate("async () => (await fetch('/abort', {method: 'POST'})).status")
        assert status == 403
        page.wait_for_function(
            f"() => document.getElementById('step').dataset.step !== '{second}'", timeout=30000)
        assert page.locator("#status").inner_text().startswith("running")
        page.wait_for_timeout(1500)  # some track on the map for the screenshot
        shot = tmp_path / "station.png"
        page.screenshot(path=str(shot), full_page=True)
        keep = os.environ.get("GOZONE_STATION_SCREENSHOT")
        if keep:
            shutil.copyfile(shot, keep)
        # Abort, behind its confirmation.
        page.click("#abort")
        assert page.locator("#confirm").is_visible()
        page.click("#confirm-abort")
        page.wait_for_function(
            "() => document.getElementById('status').textContent.startsWith('aborted')",
            timeout=10000)
        assert "operator" in page.locator("#status").inner_text()
        page.wait_for_selector("#end:not([hidden])", timeout=10000)
        report = json.loads(page.locator("#report").inner_text())
        assert report["status"] == "aborted" and report["cause"] == "operator"
        href = page.get_attribute("#log-link", "href")
        assert href == "/log.mcap"
        body = page.evaluate("async () => new Uint8Array(await (await fetch('/log.mcap'))"
                             ".arrayBuffer()).slice(0, 8).join(',')")
        assert body == ",".join(str(b) for b in b"\x89MCAP0\r\n")
        assert requests and not off_loopback, off_loopback
        page.close()
        run.proc.terminate()  # ends the linger; the exit code stays the mission's
        code, out, err = run.wait()
        assert code == 1, err
        final = json.loads(out[out.index("{"):])
        assert final["status"] == "aborted" and final["cause"] == "operator"
        assert any(e["kind"] == "operator_abort" and "station" in e["message"]
                   for e in final["events"])
    finally:
        run.kill()
