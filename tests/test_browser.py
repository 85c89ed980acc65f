"""The Rerun log in a real browser: serve the web viewer for a mujoco episode's ``episode.rrd``
(``aavsim view DIR --web``),
open it in headless Chromium (Debian's ``chromium``, driven by Playwright; no browser download),
and check after the first rescue that the valley and the vehicles fill the 3D view.

Skipped, saying why, when Playwright or a Chromium binary is missing (``.ci/run`` installs both).
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aavsim.config import load_scenario
from aavsim.output.recorder import RerunRecorder
from aavsim.sim.episode import run_episode

CHROMIUM = next((p for p in (os.environ.get("AAVSIM_CHROMIUM"), shutil.which("chromium"),
                             shutil.which("chromium-browser")) if p), None)
pytestmark = [
    pytest.mark.skipif(importlib.util.find_spec("playwright") is None,
                       reason="no Playwright client (pip install playwright; .ci/run installs it)"),
    pytest.mark.skipif(CHROMIUM is None, reason="no Chromium browser (apt-get install chromium; "
                                                "or set AAVSIM_CHROMIUM to its path)"),
]
VIEWPORT = {"width": 1280, "height": 720}
#: The 3D view's area in the default blueprint (left 3/5 of the width, above the event log),
#: as fractions of the page, kept inside the view's borders.
VIEW_3D = (0.02, 0.10, 0.55, 0.68)  # x0, y0, x1, y1
#: Software WebGL (SwiftShader) on a busy 2-core machine draws a frame in seconds, not ms.
TIMEOUT_S = 200.0
#: Rerun's web viewer (0.47) sometimes frames the whole recording's bounds when it opens while the
#: machine is busy (seen with two pytest workers); one reload after this long frames it as a user's
#: second look would.
RELOAD_AFTER_S = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _coloured_share(png: bytes) -> float:
    """Share of the 3D view's pixels that are coloured (terrain, water, vehicles): the viewer's
    background and grid are grey (channel spread < 40)."""
    import io

    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    h, w = img.shape[:2]
    x0, y0, x1, y1 = VIEW_3D
    view = img[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
    spread = view.max(axis=-1) - view.min(axis=-1)
    return float((spread >= 40).mean())


def _open(page: object, url: str, deadline: float) -> None:
    """Load ``url``, retrying while the viewer's server starts."""
    while True:
        try:
            page.goto(url, timeout=10_000)  # type: ignore[attr-defined]
            return
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(1.0)


def test_web_viewer_frames_the_valley_after_the_first_rescue(tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    rrd = tmp_path / "episode.rrd"
    result = run_episode(load_scenario("I"), "greedy", "mujoco", 0, max_steps=32,
                         observers=[RerunRecorder(rrd)])
    first = min(pt["step"] for pt in result.rescue_points)
    assert first < result.steps  # the viewer opens at the last step: after the first rescue
    web, grpc = _free_port(), _free_port()
    # The user's command, on free ports (its --web also asks for a local browser: none here).
    server = subprocess.Popen([sys.executable, "-m", "aavsim", "view", str(tmp_path), "--web", "--port", str(web),
                               "--grpc-port", str(grpc)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)  # its own process group: the viewer is a child
    url = (f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
           "&renderer=webgl")
    share, shot = 0.0, b""
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
                "--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                "--ignore-gpu-blocklist"])
            page = browser.new_page(viewport=VIEWPORT)
            deadline = time.monotonic() + TIMEOUT_S
            _open(page, url, deadline)
            reload_at = time.monotonic() + RELOAD_AFTER_S
            while time.monotonic() < deadline:  # a software rasteriser takes a while to draw
                time.sleep(3.0)
                shot = page.screenshot(timeout=90_000)
                share = _coloured_share(shot)
                if share >= 0.6:
                    break
                if time.monotonic() > reload_at:  # the viewer framed the scene before the data came
                    _open(page, url, deadline)
                    reload_at = deadline
            browser.close()
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # aavsim view and the rerun viewer it started
        server.wait(timeout=10)
    (tmp_path / "viewer.png").write_bytes(shot)
    # Parked victims logged 10 km away shrank the valley to a speck (share ~0.01).
    assert share >= 0.6, f"the valley fills {share:.0%} of the 3D view (screenshot {tmp_path / 'viewer.png'})"
