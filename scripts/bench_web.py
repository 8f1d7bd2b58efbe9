"""bench_web.py URL LABEL [SHOT.png]: interaction latency of a 'master --serve' page,
measured in the browser (headless Chromium).  Run by scripts/bench_web.sh.

  step:    one drag step (a real pointer move through WebDriver), then
           wait for its frame: time from the pointer event's timeStamp to
           the animation frame after the image was drawn (the draft, one
           slice per voxel when the scene's quality is higher)
  release: the button released after a step: event to the refined frame
  drag:    a continuous drag, one pointer move every 10 ms for 4 s
           (synthetic events): frames drawn per second and their latency

Prints one line per measure: median, 10th and 90th percentile, count.
With SHOT.png: only a screenshot of the page (the README's), then quit.
"""
import os
import statistics
import sys
import time

from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "tests", "web"))
import browser  # noqa: E402

URL, LABEL = sys.argv[1], sys.argv[2]
STEPS = int(os.environ.get("STEPS", "30"))


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * (len(v) - 1) + 0.5))]


def line(what, v, unit="ms"):
    print("%-8s %-9s median %7.1f %s  p10 %7.1f  p90 %7.1f  n %d" %
          (LABEL, what, statistics.median(v), unit, pct(v, 0.1), pct(v, 0.9),
           len(v)), flush=True)


d = browser.start(*((980, 860) if len(sys.argv) > 3 else ()))
try:
    d.get(URL)
    browser.wait_idle(d)
    if len(sys.argv) > 3:
        time.sleep(1)
        d.save_screenshot(sys.argv[3])
        d.execute_script("pvr.stopped = true; fetch('api/quit', "
                         "{method: 'POST'})")
        time.sleep(0.5)
        sys.exit(0)
    cv = d.find_element(By.ID, "frame")
    steps, releases = [], []
    for i in range(STEPS):
        n0 = d.execute_script("return pvr.lat.length")
        a = ActionChains(d).move_to_element_with_offset(cv, -20, 0) \
            .click_and_hold()
        a.move_by_offset(4 + i % 3, 1).perform()
        browser.wait(d, "pvr.lat.length > %d && pvr.frame.applied >= "
                     "pvr.acked" % n0, 30, "a drag step's frame")
        steps.append(d.execute_script("return pvr.lat[pvr.lat.length-1].ms"))
        n0 = d.execute_script("return pvr.lat.length")
        ActionChains(d).release().perform()
        browser.wait_idle(d)
        lat = d.execute_script("return pvr.lat.slice(%d)" % n0)
        if lat:
            releases.append(lat[-1]["ms"])
    line("step", steps)
    line("release", releases)
    res = d.execute_async_script("""
        const done = arguments[arguments.length - 1];
        const cv = document.getElementById('frame');
        const r = cv.getBoundingClientRect();
        const cx = r.left + r.width / 2, cy = r.top + r.height / 2;
        const ev = (type, x, y) => cv.dispatchEvent(new PointerEvent(type,
            {clientX: x, clientY: y, bubbles: true, pointerId: 1,
             buttons: 1}));
        ev('pointerdown', cx, cy);
        const d0 = pvr.drawn, l0 = pvr.lat.length, t0 = performance.now();
        let k = 0;
        const tick = setInterval(() => {
          k++;
          const a = k * 0.05;
          ev('pointermove', cx + 40 * Math.sin(a), cy + 40 * Math.cos(a) - 40);
          if (performance.now() - t0 >= 4000) {
            clearInterval(tick);
            const t = performance.now() - t0, n = pvr.drawn - d0;
            const lat = pvr.lat.slice(l0).map((x) => x.ms);
            ev('pointerup', cx, cy);
            done({fps: n * 1000 / t, frames: n, moves: k, lat: lat});
          }
        }, 10);""")
    print("%-8s drag      %.1f frames/s (%d frames for %d pointer moves "
          "in 4 s)" % (LABEL, res["fps"], res["frames"], res["moves"]),
          flush=True)
    if res["lat"]:
        line("drag-lat", res["lat"])
    browser.wait_idle(d)
    d.execute_script("pvr.stopped = true; fetch('api/quit', "
                     "{method: 'POST'})")
    time.sleep(0.5)
finally:
    d.quit()
