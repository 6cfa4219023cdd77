"""A headless browser on a written report (the HTML check and its screenshots).

Needs ``playwright`` (Python package, the dev extra) and a Chromium binary at
:data:`CHROMIUM` (Debian: ``apt-get install chromium``); ``playwright install`` is not used.
The report folder is served from a local ``http.server`` thread on 127.0.0.1, and every
request the page makes is recorded, so a check can assert that nothing leaves the machine.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import os
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

CHROMIUM = os.environ.get("MRTA_CHROMIUM", "/usr/bin/chromium")
#: Headless and quiet: no GPU, no sandbox (root in a container), no calls home.
ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
#: The first screen: a laptop-sized window.
WIDTH, HEIGHT = 1280, 900


def missing() -> str | None:
    """Why no browser check can run here (None: it can)."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright not installed"
    if not Path(CHROMIUM).is_file():
        return f"chromium not found at {CHROMIUM}"
    return None


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:  # no access log on stderr
        pass


@contextlib.contextmanager
def serve(folder: str | os.PathLike) -> Iterator[str]:
    """Serve ``folder`` on 127.0.0.1 (a free port) from a thread; yields its base URL."""
    handler = functools.partial(_Quiet, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, name="mrta-report-server", daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)


@contextlib.contextmanager
def open_report(folder: str | os.PathLike, page_name: str = "index.html") -> Iterator[tuple[Any, list[str], str]]:
    """``(page, requests, base_url)``: ``folder/page_name`` loaded (network idle) in headless
    Chromium; ``requests`` lists every URL the page asked for, in order, as it goes."""
    from playwright.sync_api import sync_playwright

    with serve(folder) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=list(ARGS), headless=True)
        try:
            page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
            requests: list[str] = []
            page.on("request", lambda r: requests.append(r.url))
            page.goto(base + page_name, wait_until="networkidle")
            yield page, requests, base
        finally:
            browser.close()


def local(url: str, base: str) -> bool:
    """Whether ``url`` stays on this machine: the served folder, a file:, data: or blob: URL."""
    return url.startswith((base, "file:", "data:", "blob:", "about:"))


def broken_images(page) -> list[str]:
    """The images that did not load (naturalWidth 0), by their src (cut to 80 characters)."""
    return page.eval_on_selector_all(
        "img", "els => els.filter(e => !(e.complete && e.naturalWidth > 0)).map(e => e.src.slice(0, 80))"
    )


def screenshot(folder: str | os.PathLike, out: str | os.PathLike, *, full_page: bool = False) -> list[str]:
    """PNG of the report's first screen (``full_page``: all of it) at ``out``, written
    atomically; returns the requests that left the machine (should be none)."""
    from mrta_opt.io import write_atomic

    with open_report(folder) as (page, requests, base):
        data = page.screenshot(full_page=full_page, type="png")
        outside = [u for u in requests if not local(u, base)]
    write_atomic(out, data)
    return outside
