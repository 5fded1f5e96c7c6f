"""Load a page in headless Chromium and take a screenshot, over the DevTools protocol.

Used by the browser tests of the report and the viewer; needs only Debian's `chromium` and the
`websockets` package (a dependency of viser). From a shell:

    python -m robocell.report.browser URL out.png

`snapshot(url, png)` starts Chromium with an empty profile and no background networking, loads the
page, waits for `wait_for` (a JavaScript expression) to become true, records every request and every
failed request, console error and uncaught exception, evaluates `expressions`, saves a full-page
screenshot and closes the browser.
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-quic", "--hide-scrollbars", "--mute-audio"]
WEBGL_FLAGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader"]   # WebGL on the CPU


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None


@dataclass
class Snapshot:
    url: str
    screenshot: Path
    requests: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)          # url: reason (network errors, HTTP >= 400)
    console_errors: list[str] = field(default_factory=list)
    exceptions: list[str] = field(default_factory=list)
    values: dict = field(default_factory=dict)               # results of `expressions`
    waited: bool = True                                       # wait_for became true in time


class _Cdp:
    def __init__(self, ws_url: str):
        from websockets.sync.client import connect
        self.ws = connect(ws_url, max_size=None, open_timeout=20)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, timeout: float = 30.0, **params):
        self.next_id += 1
        my_id = self.next_id
        self.ws.send(json.dumps({"id": my_id, "method": method, "params": params}))
        end = time.monotonic() + timeout
        while True:
            msg = json.loads(self.ws.recv(timeout=max(0.1, end - time.monotonic())))
            if msg.get("id") == my_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                self.events.append(json.loads(self.ws.recv(timeout=max(0.01, end - time.monotonic()))))
            except TimeoutError:
                return

    def evaluate(self, expression: str):
        res = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"{expression}: {res['exceptionDetails'].get('text')}")
        return res.get("result", {}).get("value")

    def close(self):
        try:
            self.ws.close()
        except Exception:
            pass


def snapshot(url: str, png, *, width: int = 1280, height: int = 900, wait_for: str | None = None,
             timeout: float = 30.0, settle: float = 0.5, expressions: dict[str, str] | None = None,
             full_page: bool = True, webgl: bool = False, chromium: str | None = None,
             actions: list[str] | None = None) -> Snapshot:
    """Load `url`, wait, run `actions` (JavaScript, e.g. clicks), wait `settle` s, evaluate
    `expressions`, save the screenshot to `png`; see the module docstring."""
    chromium = chromium or find_chromium()
    if chromium is None:
        raise FileNotFoundError("chromium not found (Debian: apt-get install -y chromium)")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    profile = tempfile.mkdtemp(prefix="robocell-chromium-")
    cmd = [chromium, *FLAGS, *(WEBGL_FLAGS if webgl else []), f"--user-data-dir={profile}",
           "--remote-debugging-port=0", "--remote-allow-origins=*", f"--window-size={width},{height}",
           "about:blank"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cdp = None
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        end = time.monotonic() + timeout
        while not (port_file.exists() and port_file.read_text().strip()):
            if proc.poll() is not None or time.monotonic() > end:
                raise RuntimeError(f"chromium did not start (exit {proc.poll()})")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            targets = json.load(r)
        page = next(t for t in targets if t.get("type") == "page")
        cdp = _Cdp(page["webSocketDebuggerUrl"])
        for domain in ("Page", "Network", "Runtime"):
            cdp.call(f"{domain}.enable")
        cdp.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1,
                 mobile=False)
        cdp.call("Page.navigate", url=url)
        loaded = False
        end = time.monotonic() + timeout
        while not loaded and time.monotonic() < end:
            cdp.pump(0.1)
            loaded = any(e.get("method") == "Page.loadEventFired" for e in cdp.events)
        waited = True
        if wait_for:
            waited = False
            while time.monotonic() < end:
                try:
                    if cdp.evaluate(wait_for):
                        waited = True
                        break
                except RuntimeError:
                    pass
                cdp.pump(0.2)
        for js in actions or []:
            cdp.evaluate(js)
        cdp.pump(settle)
        values = {k: cdp.evaluate(expr) for k, expr in (expressions or {}).items()}
        params = {"format": "png"}
        if full_page:
            m = cdp.call("Page.getLayoutMetrics")
            size = m.get("cssContentSize") or m.get("contentSize")
            params.update(captureBeyondViewport=True,
                          clip={"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1})
        shot = cdp.call("Page.captureScreenshot", timeout=60, **params)
        png.write_bytes(base64.b64decode(shot["data"]))
        snap = Snapshot(url=url, screenshot=png, values=values, waited=waited)
        for e in cdp.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Network.requestWillBeSent":
                snap.requests.append(p["request"]["url"])
            elif m == "Network.loadingFailed" and not p.get("canceled"):
                snap.failed.append(f"{p.get('requestId')}: {p.get('errorText')}")
            elif m == "Network.responseReceived" and p["response"].get("status", 200) >= 400:
                snap.failed.append(f"{p['response']['url']}: HTTP {p['response']['status']}")
            elif m == "Runtime.exceptionThrown":
                snap.exceptions.append(str(p.get("exceptionDetails", {}).get("exception", {}).get("description")
                                           or p.get("exceptionDetails", {}).get("text")))
            elif m == "Runtime.consoleAPICalled" and p.get("type") == "error":
                snap.console_errors.append(" ".join(str(a.get("value", a.get("description", "")))
                                                    for a in p.get("args", [])))
        try:
            cdp.call("Browser.close", timeout=5)
        except Exception:
            pass
        return snap
    finally:
        if cdp is not None:
            cdp.close()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        shutil.rmtree(profile, ignore_errors=True)


def image_stats(png) -> tuple[float, int]:
    """(standard deviation of the grey levels, number of distinct colours) of a screenshot: a blank
    page has a deviation near 0 and a handful of colours."""
    import numpy as np
    from PIL import Image
    img = np.asarray(Image.open(png).convert("RGB"))
    grey = img.mean(axis=2)
    colours = np.unique(img.reshape(-1, 3)[:: max(1, img.shape[0] * img.shape[1] // 200_000)], axis=0)
    return float(grey.std()), int(len(colours))


if __name__ == "__main__":
    s = snapshot(sys.argv[1], sys.argv[2], webgl="--webgl" in sys.argv)
    print(json.dumps({"screenshot": str(s.screenshot), "requests": len(s.requests), "failed": s.failed,
                      "exceptions": s.exceptions, "console_errors": s.console_errors}, indent=1))
