"""A minimal headless-Chromium driver for the browser tests (test-only, standard library).

It speaks the Chrome DevTools protocol over ``--remote-debugging-pipe`` (JSON messages
ended by a NUL byte; Chromium reads commands from its fd 3 and writes replies to its fd 4),
so no WebDriver, websocket library or free port is needed.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

#: Executable names of Chromium, in the order they are tried.
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class BrowserError(RuntimeError):
    """Chromium could not be started, or a protocol command failed or timed out."""


def find_browser() -> str | None:
    """The path of a Chromium executable on ``PATH`` (``$CHROMIUM`` first), else None."""
    for name in (os.environ.get("CHROMIUM"), *BROWSERS):
        if name and (path := shutil.which(name)):
            return path
    return None


class Chromium:
    """One headless Chromium process with one page (a context manager).

    ``call(method, **params)`` sends a command to the page and returns its result;
    ``wait_for(event)`` blocks until the page fires ``event``.
    """

    def __init__(self, executable: str, timeout: float = 60.0) -> None:
        self.timeout = timeout
        self._profile = tempfile.mkdtemp(prefix="hsmm-chromium-")
        self._log = tempfile.TemporaryFile()  # Chromium's stderr, for error messages
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def map_pipes() -> None:  # in the child: the pipes become its fds 3 and 4
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        args = [executable, "--headless", "--remote-debugging-pipe", "--disable-gpu",
                "--no-first-run", "--no-default-browser-check", "--disable-extensions",
                "--disable-dev-shm-usage", "--mute-audio", f"--user-data-dir={self._profile}"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            args.append("--no-sandbox")  # Chromium refuses to run its sandbox as root
        try:
            self._process = subprocess.Popen(
                args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=self._log, preexec_fn=map_pipes, pass_fds=(3, 4))
        except OSError as exc:
            raise BrowserError(f"{executable} could not be started: {exc}") from exc
        finally:
            os.close(to_child_r)
            os.close(from_child_w)
        self._buffer = b""
        self._next_id = 0
        self._events: list[dict] = []
        self._session = None
        try:
            target = self._send("Target.createTarget", {"url": "about:blank"})["targetId"]
            self._session = self._send("Target.attachToTarget",
                                       {"targetId": target, "flatten": True})["sessionId"]
        except BrowserError:
            self.close()
            raise

    # -- protocol --------------------------------------------------------------------------
    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([self._from_child], [], [], remaining)[0]:
                raise BrowserError(f"no reply from Chromium within {self.timeout:g} s")
            chunk = os.read(self._from_child, 1 << 16)
            if not chunk:
                self._log.seek(0)
                error = self._log.read().decode(errors="replace")[-2000:]
                raise BrowserError(f"Chromium closed its pipe (exit {self._process.poll()}): "
                                   f"{error.strip() or 'no message'}")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def _send(self, method: str, params: dict | None = None, session: str | None = None):
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session is not None:
            message["sessionId"] = session
        os.write(self._to_child, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method} failed: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self._events.append(reply)

    def call(self, method: str, **params):
        """Send ``method`` to the page; its result."""
        return self._send(method, params, self._session)

    def wait_for(self, event: str) -> dict:
        """The first ``event`` of the page not yet seen (waits for it)."""
        deadline = time.monotonic() + self.timeout
        while True:
            for index, message in enumerate(self._events):
                if message.get("method") == event:
                    return self._events.pop(index).get("params", {})
            self._events.append(self._read_message(deadline))

    # -- page helpers ----------------------------------------------------------------------
    def open(self, path: Path, width: int, height: int = 900) -> None:
        """Load the file ``path`` in a ``width`` x ``height`` CSS-pixel window."""
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height,
                  deviceScaleFactor=1, mobile=False)
        self.call("Page.enable")
        self._events.clear()
        self.call("Page.navigate", url=Path(path).resolve().as_uri())
        self.wait_for("Page.loadEventFired")

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (awaited when a promise)."""
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise BrowserError(f"script failed: {result['exceptionDetails']}")
        return result["result"].get("value")

    def print_pdf(self) -> bytes:
        """The page printed to PDF with its own ``@page`` size and margins."""
        result = self.call("Page.printToPDF", preferCSSPageSize=True, printBackground=True)
        return base64.b64decode(result["data"])

    def close(self) -> None:
        try:
            if self._process.poll() is None:
                try:
                    self._send("Browser.close")
                except (BrowserError, OSError):
                    pass
                try:
                    self._process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self._process.kill()
                    self._process.wait()
        finally:
            for fd in (self._to_child, self._from_child):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._log.close()
            shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
