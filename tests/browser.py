"""A page opened in a real headless browser (Debian's ``chromium``, which ``make test-slow``
installs), driven over the Chrome DevTools Protocol: what its images did, what the console
said, and a screenshot.

:func:`open_page` starts ``chromium --headless`` on a free port with a fresh profile, navigates
to the file, waits for the load event, reads every ``<img>`` (complete, natural size), collects
console messages, uncaught exceptions and log entries of level error (a resource that failed to
load), optionally saves a PNG screenshot of the viewport (``width`` × 900), and closes the
browser.
"""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import websocket

TIMEOUT = 60.0  # s: start-up, load and each answer (a loaded 2-core machine is slow, not stuck)


@dataclass
class Loaded:
    """What the browser saw: ``images`` (alt, complete, natural width and height), ``errors``
    (console errors and warnings, exceptions, error log entries, as text) and the page's
    ``title`` and body ``text``."""

    images: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    title: str = ""
    text: str = ""


def browser() -> str:
    """The chromium executable; AssertionError (not a skip) where it is missing."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    assert found, "chromium is not installed: `make test-slow` installs Debian's chromium"
    return found


class _Session:
    def __init__(self, url: str) -> None:
        self.socket = websocket.create_connection(url, timeout=TIMEOUT, suppress_origin=True)
        self.next_id = 0
        self.events: list[dict[str, Any]] = []

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        self.next_id += 1
        self.socket.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.recv())
            if message.get("id") == self.next_id:
                assert "error" not in message, (method, message["error"])
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, method: str) -> None:
        deadline = time.monotonic() + TIMEOUT
        while not any(e.get("method") == method for e in self.events):
            assert time.monotonic() < deadline, f"no {method} within {TIMEOUT} s"
            self.events.append(json.loads(self.socket.recv()))


def _errors(events: list[dict[str, Any]]) -> list[str]:
    out = []
    for event in events:
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in (
            "error",
            "warning",
            "assert",
        ):
            out.append(f"console.{params['type']}: {params.get('args')}")
        elif method == "Runtime.exceptionThrown":
            out.append(f"exception: {params.get('exceptionDetails')}")
        elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
            out.append(f"log: {params['entry'].get('text')} ({params['entry'].get('url')})")
    return out


def _endpoint(profile: Path, process: subprocess.Popen) -> str:
    """The websocket address of the browser's first page, once it listens."""
    port_file = profile / "DevToolsActivePort"
    deadline = time.monotonic() + TIMEOUT
    while not (port_file.is_file() and port_file.read_text().count("\n") >= 1):
        assert process.poll() is None, f"chromium exited with {process.returncode}"
        assert time.monotonic() < deadline, f"chromium did not listen within {TIMEOUT} s"
        time.sleep(0.05)
    port = int(port_file.read_text().splitlines()[0])
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=TIMEOUT) as r:
        targets = json.load(r)
    return next(t["webSocketDebuggerUrl"] for t in targets if t.get("type") == "page")


def open_page(path: Path, screenshot: Path | None = None, width: int = 1280) -> Loaded:
    """Open ``path`` (an HTML file) in headless chromium (module docstring)."""
    profile = Path(tempfile.mkdtemp(prefix="rfggd-chromium-"))
    process = subprocess.Popen(
        [browser(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--no-default-browser-check", "--disable-extensions", "--remote-debugging-port=0",
         f"--user-data-dir={profile}", f"--window-size={width},900", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        session = _Session(_endpoint(profile, process))
        for domain in ("Runtime", "Log", "Page"):
            session.call(f"{domain}.enable")
        session.call("Page.navigate", url=Path(path).resolve().as_uri())
        session.wait_for("Page.loadEventFired")
        script = (
            "JSON.stringify({images: [...document.images].map(i => ({alt: i.alt, complete: "
            "i.complete, width: i.naturalWidth, height: i.naturalHeight})), title: "
            "document.title, text: document.body.innerText})"
        )
        value = session.call("Runtime.evaluate", expression=script, returnByValue=True)
        seen = json.loads(value["result"]["value"])
        if screenshot is not None:
            shot = session.call("Page.captureScreenshot", format="png", captureBeyondViewport=False)
            Path(screenshot).write_bytes(base64.b64decode(shot["data"]))
        time.sleep(0.2)  # late console messages of the load
        session.socket.settimeout(0.5)
        try:
            while True:
                session.events.append(json.loads(session.socket.recv()))
        except websocket.WebSocketTimeoutException:
            pass
        loaded = Loaded(seen["images"], _errors(session.events), seen["title"], seen["text"])
        session.socket.close()
        return loaded
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        shutil.rmtree(profile, ignore_errors=True)
