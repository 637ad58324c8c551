"""A page in a real browser: Debian's Chromium, headless, driven over the Chrome DevTools protocol (`websockets`).

`check_page(index_html) -> PageCheck` loads a report's page from its file and tells what a reader's
browser would: every image and its natural size, every request the page made (and those outside its
folder), the console's errors and uncaught exceptions, the touchdown table's cells (`#touchdown td[data-key]`),
and a full-page screenshot written beside the page (`screenshot.png`). `Page` is the session under it, for
tests that click and type on a page (`evaluate`).

Why the DevTools protocol: it is what a browser's own test tools speak, it tells console errors, network
requests and image sizes directly, and it needs only `websockets` (already a test dependency) and the
browser Debian packages. Playwright's Python package would bring its own driver and expect a browser
build of its own, which cannot be downloaded here (nothing but the package registries is reachable);
`chromium --headless --dump-dom/--screenshot` alone says nothing of console errors or requests.

Chromium's binary is `/usr/bin/chromium` (`ACLS_CHROMIUM` overrides it), installed by `scripts/setup.sh --test`.
"""
from __future__ import annotations

import contextlib
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

CHROMIUM = os.environ.get("ACLS_CHROMIUM", "/usr/bin/chromium")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-extensions",
         "--disable-default-apps", "--mute-audio", "--hide-scrollbars", "--window-size=1280,900",
         "--remote-debugging-port=0")
TIMEOUT = 30.0        # s, bound on the browser's start, the page's load and each command

_IMAGES = """Array.from(document.images).map(i => ({src: i.currentSrc || i.src, complete: i.complete,
    width: i.naturalWidth, height: i.naturalHeight}))"""
_TOUCHDOWN = """Array.from(document.querySelectorAll('#touchdown td[data-key]')).map(td => [td.dataset.key,
    td.textContent])"""


def chromium_available() -> bool:
    return os.access(CHROMIUM, os.X_OK)


class Page:
    """One page in a headless Chromium of its own (a fresh profile), with what it logged and requested."""

    def __init__(self, url: str, timeout: float = TIMEOUT):
        from websockets.sync.client import connect

        self.timeout = timeout
        self.console_errors: list[str] = []
        self.requests: list[str] = []
        self.failed: list[str] = []
        self._ids = itertools.count(1)
        self._events: list[dict] = []
        self._profile = tempfile.mkdtemp(prefix="acls-chromium-")
        self._browser = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={self._profile}", "about:blank"],
                                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            port_file = Path(self._profile) / "DevToolsActivePort"
            deadline = time.monotonic() + timeout
            while not (port_file.is_file() and len(port_file.read_text().splitlines()) >= 2):
                if self._browser.poll() is not None:
                    raise RuntimeError(f"{CHROMIUM} exited with {self._browser.returncode}: "
                                       f"{self._browser.stderr.read()[-2000:]}")
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{CHROMIUM} did not open its DevTools port within {timeout} s")
                time.sleep(0.05)
            port, path = port_file.read_text().splitlines()[:2]
            self._ws = connect(f"ws://127.0.0.1:{port}{path}", max_size=None, open_timeout=timeout, legacy=True)
            target = self._call("Target.createTarget", {"url": "about:blank"})["targetId"]
            self._session = self._call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Network", "Log"):
                self.call(f"{domain}.enable")
            self.call("Page.navigate", {"url": url})
            self._wait_event("Page.loadEventFired")
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ protocol

    def _send(self, method: str, params: dict | None, session: str | None) -> int:
        message_id = next(self._ids)
        message = {"id": message_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        self._ws.send(json.dumps(message))
        return message_id

    def _receive(self, deadline: float) -> dict:
        message = json.loads(self._ws.recv(timeout=max(0.01, deadline - time.monotonic())))
        if "method" in message:
            self._note(message)
        return message

    def _note(self, event: dict) -> None:
        method, params = event["method"], event.get("params", {})
        self._events.append(event)
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            self.console_errors.append(" ".join(str(a.get("value", a.get("description", "")))
                                                for a in params.get("args", ())))
        elif method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            self.console_errors.append(details.get("exception", {}).get("description") or details.get("text", ""))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            entry = params["entry"]
            self.console_errors.append(f"{entry.get('text', '')} {entry.get('url', '')}".strip())
        elif method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"])
        elif method == "Network.loadingFailed":
            self.failed.append(params.get("errorText", ""))

    def _call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        message_id = self._send(method, params, session)
        deadline = time.monotonic() + self.timeout
        while True:
            message = self._receive(deadline)
            if message.get("id") == message_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})

    def call(self, method: str, params: dict | None = None) -> dict:
        """A DevTools command on the page (its session)."""
        return self._call(method, params, self._session)

    def _wait_event(self, method: str) -> dict:
        deadline = time.monotonic() + self.timeout
        seen = len(self._events)
        while True:
            for event in self._events[seen:]:
                if event["method"] == method:
                    return event
            seen = len(self._events)
            self._receive(deadline)

    # ------------------------------------------------------------------ page

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (promises awaited); an exception fails loudly."""
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression[:80]}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def screenshot(self, path: Path) -> Path:
        """The whole page (not only the window) as a PNG."""
        size = self.call("Page.getLayoutMetrics")["cssContentSize"]
        shot = self.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True, "clip": {
            "x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1}})
        import base64
        path.write_bytes(base64.b64decode(shot["data"]))
        return path

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._ws.close()
        if self._browser.poll() is None:
            self._browser.terminate()
            try:
                self._browser.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._browser.kill()
                self._browser.wait()
        if self._browser.stderr is not None:
            self._browser.stderr.close()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Page:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class PageCheck:
    """What a browser made of a page (see the module docstring)."""

    page: Path
    images: list[dict] = field(default_factory=list)          # src, complete, width, height (natural, px)
    requests: list[str] = field(default_factory=list)         # every URL the page requested
    outside: list[str] = field(default_factory=list)          # requests that leave the page's folder
    console_errors: list[str] = field(default_factory=list)
    touchdown: dict[str, list[str]] = field(default_factory=dict)    # table key -> its cells, one per run
    screenshot: Path | None = None

    @property
    def broken_images(self) -> list[dict]:
        return [i for i in self.images if not (i["complete"] and i["width"] > 0 and i["height"] > 0)]

    @property
    def ok(self) -> bool:
        return bool(self.images) and not (self.broken_images or self.outside or self.console_errors)


def inside(url: str, folder: Path) -> bool:
    """Whether a request stays in the page's folder (file: URLs below it; data: URLs carry nothing away)."""
    parsed = urlparse(url)
    if parsed.scheme == "data":
        return True
    if parsed.scheme != "file":
        return False
    target = Path(unquote(parsed.path)).resolve()
    return target == folder or folder in target.parents


def check_page(index_html: str | os.PathLike, screenshot: str | os.PathLike | None = None,
               timeout: float = TIMEOUT) -> PageCheck:
    """Load the page from its file in headless Chromium; the screenshot goes beside it unless named."""
    page_path = Path(index_html).resolve()
    folder = page_path.parent
    shot = Path(screenshot) if screenshot is not None else folder / "screenshot.png"
    with Page(page_path.as_uri(), timeout) as page:
        images = page.evaluate(_IMAGES)
        cells: dict[str, list[str]] = {}
        for key, text in page.evaluate(_TOUCHDOWN):
            cells.setdefault(key, []).append(text)
        page.screenshot(shot)
        check = PageCheck(page_path, images=images, requests=list(page.requests), console_errors=page.console_errors,
                          touchdown=cells, screenshot=shot)
    check.outside = [url for url in check.requests if not inside(url, folder)]
    return check
