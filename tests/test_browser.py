"""The default run's recording in a real browser: Rerun's web viewer served on loopback, opened
in headless Chromium (Debian's ``chromium`` package, WebGL through SwiftShader) by playwright.

Recipe (``--web-viewer --bind 127.0.0.1 --web-viewer-port P --port Q --renderer webgl FILE``,
the page ``http://127.0.0.1:P?url=rerun+http://127.0.0.1:Q/proxy&renderer=webgl``) as verified
for this project. The viewer draws everything into one canvas (no DOM text), so the test
asserts on the pixels of its screenshots, polled until the recording has loaded:

- the screenshot is not blank (hundreds of distinct colours, a real spread);
- the plots are there: the right half of the viewport (the default blueprint puts the plots
  beside the 3D view) holds pixels of the master and slave series colours
  (``recording._SIDE_RGB``: (40, 110, 220) and (230, 120, 30), within 12 per channel —
  anti-aliased line cores);
- the 3D view is there: its half holds a shaded scene (many distinct colours, dark arm/wall
  pixels and coloured ones), not an empty panel.

Skipped, with the reason, when Chromium or playwright is missing (README "Reliability" says how
to install them).
"""

from __future__ import annotations

import shutil
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium"
                                        if Path("/usr/bin/chromium").exists() else None)
playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed "
                                 "(pip install -e '.[dev]')")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium: apt-get install chromium "
                                "(README 'Reliability')")

VIEWPORT = (1280, 800)
LOAD_TIMEOUT_S = 240.0  # ~20 s on an idle machine; SwiftShader on 2 shared cores is slow
MASTER_RGB, SLAVE_RGB = (40, 110, 220), (230, 120, 30)
# regions of the 1280x800 viewport with Rerun 0.41's default panels (sources left, selection
# right, timeline below): the 3D view and the plots split the middle
SCENE = (slice(60, 480), slice(205, 585))
PLOTS = (slice(60, 480), slice(600, 975))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"the web viewer never listened on port {port}")


def _near(region: np.ndarray, rgb: tuple[int, int, int], tol: int = 12) -> int:
    return int((np.abs(region - np.array(rgb)).max(axis=-1) <= tol).sum())


def _loaded(img: np.ndarray) -> bool:
    plots = img[PLOTS]
    return _near(plots, MASTER_RGB) > 100 and _near(plots, SLAVE_RGB) > 100


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    from teleop_sim.apps.cli import main

    out = tmp_path_factory.mktemp("browser")
    assert main(["run", "--out", str(out), "--quiet"]) == 0  # the default demo, saved
    rrd = out / "default" / "recording.rrd"
    assert rrd.stat().st_size > 0
    return rrd


def test_default_recording_renders_in_chromium(recording, tmp_path) -> None:
    from PIL import Image

    from teleop_sim.apps.recording import rerun_cli_binary

    web, grpc = _free_port(), _free_port()
    viewer = subprocess.Popen(
        [str(rerun_cli_binary()), "--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port",
         str(web), "--port", str(grpc), "--renderer", "webgl", str(recording)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_port(web)
        url = (f"http://127.0.0.1:{web}?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
               "&renderer=webgl")
        with playwright.sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=CHROMIUM, headless=True,
                args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"])
            try:
                page = browser.new_page(viewport={"width": VIEWPORT[0], "height": VIEWPORT[1]})
                page.goto(url)
                assert page.title() == "Rerun Viewer"
                shot = tmp_path / "viewer.png"
                deadline = time.monotonic() + LOAD_TIMEOUT_S
                img = None
                while time.monotonic() < deadline:
                    time.sleep(3.0)
                    page.screenshot(path=str(shot))
                    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
                    if _loaded(img):
                        time.sleep(3.0)  # let the 3D view draw its last frame too
                        page.screenshot(path=str(shot))
                        img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
                        break
            finally:
                browser.close()
    finally:
        viewer.terminate()
        viewer.wait(timeout=30)
    assert img is not None and img.shape == (VIEWPORT[1], VIEWPORT[0], 3)
    # not blank
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 500
    assert img.std() > 20
    # the plots: both sides' series drawn
    assert _loaded(img), "the plots never showed the master and slave series"
    # the 3D view: a shaded scene, with dark solids and coloured parts, not an empty panel
    scene = img[SCENE]
    assert len(np.unique(scene.reshape(-1, 3), axis=0)) > 300
    dark = int((scene.max(axis=-1) < 90).sum())
    coloured = int((scene.max(axis=-1) - scene.min(axis=-1) > 60).sum())
    assert dark > 200 and coloured > 200, (dark, coloured)
