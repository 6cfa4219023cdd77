"""The HTML report in a real browser (headless Chromium via playwright): ``mrta demo``'s
report renders its ranking table and figures (every image decoded: naturalWidth > 0) and
the page asks for nothing outside the machine (every request is recorded).

Skipped, with the reason, where playwright or /usr/bin/chromium is missing (CI has neither);
``apt-get install chromium`` and ``pip install playwright`` (the dev extra) enable it.
"""

from __future__ import annotations

import pytest

from mrta_opt.bench import browser
from mrta_opt.cli import main

_WHY = browser.missing()
if _WHY is not None:
    pytest.skip(_WHY, allow_module_level=True)


@pytest.fixture(scope="module")
def demo_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "-o", str(out), "--solvers", "greedy,auction", "--time-limit", "0.2", "--workers", "1"]) == 0
    return out / "report"


def test_demo_report_shows_ranking_and_figures_and_stays_local(demo_report, capsys):
    capsys.readouterr()
    with browser.open_report(demo_report) as (page, requests, base):
        assert page.locator("h1").first.is_visible()
        ranking = page.locator("h3[id$='-ranking']").first
        assert ranking.is_visible(), "no ranking heading"
        table = page.locator("h3[id$='-ranking'] ~ div.scroll table").first
        assert table.is_visible()
        rows = table.locator("tbody tr")
        assert rows.count() == 2  # greedy and auction, ranked
        assert {rows.nth(i).locator("td").nth(1).inner_text() for i in range(2)} == {"greedy", "auction"}
        images = page.locator("img")
        assert images.count() >= 4  # the set's figures
        assert browser.broken_images(page) == []
        for i in range(images.count()):
            images.nth(i).scroll_into_view_if_needed()
            assert images.nth(i).is_visible()
        # the report leads with its answer: the first h2 is the summary, visible on open
        summary = page.locator("h2#summary")
        assert summary.is_visible() and page.locator("h2").first.get_attribute("id") == "summary"
        outside = [u for u in requests if not browser.local(u, base)]
        assert requests and requests[0] == base + "index.html"
        assert outside == [], f"the report loaded from outside the machine: {outside[:5]}"


def test_the_request_collector_sees_an_outside_request(tmp_path):
    """The locality check can fail: a page that references a remote image is caught (the
    request is recorded even though this sandbox cannot reach it)."""
    (tmp_path / "index.html").write_text("<html><body><h1>x</h1><img src='http://example.invalid/a.png'></body></html>")
    with browser.open_report(tmp_path) as (page, requests, base):
        outside = [u for u in requests if not browser.local(u, base)]
        assert outside == ["http://example.invalid/a.png"]
        assert browser.broken_images(page) == ["http://example.invalid/a.png"]


def test_screenshot_script_writes_the_first_screen(demo_report, tmp_path):
    import subprocess
    import sys

    from tests.conftest import ROOT

    out = tmp_path / "shot.png"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "screenshot_report.py"), str(demo_report), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(data[16:20], "big") == browser.WIDTH  # the IHDR width: the first screen's
