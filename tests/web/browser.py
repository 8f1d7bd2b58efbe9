"""browser.py: drive Debian's headless Chromium at a 'master --serve' page
(python3-selenium with chromedriver).  Shared by the viewer test
(tests/integration/t2201-web-viewer.sh through viewer_test.py) and the
latency benchmark (scripts/bench_web.py)."""
import base64
import os
import re
import subprocess
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def start(width=1400, height=1000):
    """A headless Chromium with a fresh profile (removed by the caller's
    trash directory or the OS)."""
    o = Options()
    o.binary_location = CHROMIUM
    for a in ("--headless", "--no-sandbox", "--disable-gpu",
              "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update",
              "--disable-sync", "--disable-dev-shm-usage",
              "--window-size=%d,%d" % (width, height),
              "--user-data-dir=" + tempfile.mkdtemp(prefix="chr.")):
        o.add_argument(a)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=o)


def wait(driver, js, timeout=60, what=None):
    """Poll a JavaScript expression until it is truthy; returns its value."""
    t_end = time.time() + timeout
    while True:
        v = driver.execute_script("return " + js)
        if v:
            return v
        if time.time() > t_end:
            raise AssertionError("timed out waiting for %s" % (what or js))
        time.sleep(0.05)


def wait_idle(driver, timeout=60):
    """Wait until the page shows the refined frame of its newest command."""
    wait(driver, "window.pvr && pvr.drawn > 0 && pvr.idle()", timeout,
         "the page to show the frame of its last command")


def canvas_png(driver, path):
    """Write the frame the page shows (its canvas) as PNG."""
    url = driver.execute_script("return pvr.canvasPNG()")
    with open(path, "wb") as f:
        f.write(base64.b64decode(url.split(",", 1)[1]))
    return path


def compare(vprender, a, b):
    """(max abs difference 0..255, PSNR dB) from 'vprender --compare'."""
    out = subprocess.run([vprender, "--compare", a, b], capture_output=True,
                         text=True).stdout
    m = re.search(r"max[^0-9]*([0-9]+)", out)
    p = re.search(r"psnr[^0-9inf]*([0-9.]+|inf)", out, re.I)
    if not m or not p:
        raise AssertionError("cannot read 'vprender --compare' output: %r"
                             % out)
    return int(m.group(1)), float(p.group(1))


def save(driver, what):
    """Ask the master to save the scene or frame; the path it wrote."""
    path = driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "pvr.save(arguments[0]).then(done);", what)
    if not path or not os.path.exists(path):
        raise AssertionError("save %s failed: %r" % (what, path))
    return path
