"""viewer_test.py URL BIN OUTDIR: the browser half of t2201.

Against a running 'master --serve' at URL (with its token):
  - requests without the token, with a foreign Host header, over the body
    limit, malformed or for other files are refused (4xx) and change
    nothing;
  - in headless Chromium: drag (rotate), wheel (zoom), move a point of the
    opacity ramp, switch the colour preset; after each, the frame on the
    page changed and equals bin/vprender's render of the scene the master
    saved (PSNR >= 40 dB);
  - bad input typed into the page (unsorted ramp, NaN, unknown preset)
    shows the master's message, keeps the image, and the session goes on;
  - a second tab (cookie only, no token in its URL) shows the same state;
    closing it in the middle of a frame leaves the master serving;
  - 'quit' on the page (the shell checks that everything ended).
Prints '# ...' lines; exits non-zero with 'FAIL: ...' on the first failure.
"""
import http.client
import json
import os
import subprocess
import sys
import time
import urllib.parse

from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import Select

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import browser  # noqa: E402

URL, BIN, OUT = sys.argv[1], sys.argv[2], sys.argv[3]
VPRENDER = os.path.join(BIN, "vprender")
u = urllib.parse.urlparse(URL)
PORT = u.port
TOKEN = urllib.parse.parse_qs(u.query)["token"][0]
MIN_PSNR = 40.0


def say(s):
    print("# " + s, flush=True)


def fail(s):
    print("FAIL: " + s, flush=True)
    sys.exit(1)


def req(method, path, body=None, host=None, cookie=None):
    c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=30)
    c.putrequest(method, path, skip_host=True)
    if host != "":
        c.putheader("Host", host or "127.0.0.1:%d" % PORT)
    if cookie:
        c.putheader("Cookie", cookie)
    if body is not None:
        c.putheader("Content-Length", str(len(body)))
    c.endheaders()
    if body is not None:
        c.send(body)
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, data


def state():
    st, data = req("GET", "/api/state?token=" + TOKEN)
    if st != 200:
        fail("GET /api/state with the token: %d" % st)
    return json.loads(data)


# ---- the server's checks, without a browser ----

def check_refusals():
    s0 = state()
    cases = [
        ("no token", "GET", "/api/state", None, None, None, 403),
        ("wrong token", "GET", "/api/state?token=" + "0" * 32, None, None,
         None, 403),
        ("token in a cookie", "GET", "/api/state", None, None,
         "pvr_token=" + TOKEN, 200),
        ("foreign Host (DNS rebinding)", "GET", "/?token=" + TOKEN, None,
         "attacker.example:%d" % PORT, None, 403),
        ("Host with another port", "GET", "/?token=" + TOKEN, None,
         "127.0.0.1:%d" % (PORT + 1), None, 403),
        ("no Host", "GET", "/?token=" + TOKEN, None, "", None, (400, 403)),
        ("a file outside the page", "GET", "/../../etc/passwd?token=" + TOKEN,
         None, None, None, 404),
        ("a directory of the page", "GET", "/www/?token=" + TOKEN, None,
         None, None, 404),
        ("body over the limit", "POST", "/api/cmd?token=" + TOKEN,
         b"rotate x 1\n" * 7000, None, None, 413),
        ("bad query value", "POST",
         "/api/cmd?interactive=maybe&token=" + TOKEN, b"rotate x 1", None,
         None, 400),
        ("unsorted ramp", "POST", "/api/cmd?token=" + TOKEN,
         b"opacity scalar 10 0 5 1", None, None, 400),
        ("a volume path from the page", "POST", "/api/cmd?token=" + TOKEN,
         b"volume /etc/passwd raw 1 1 1 uint8", None, None, 400),
        ("a render file from the page", "POST", "/api/cmd?token=" + TOKEN,
         b"render /tmp/x.png", None, None, 400),
        ("a NUL byte", "POST", "/api/cmd?token=" + TOKEN, b"rotate x 1\0",
         None, None, 400),
        ("an empty command", "POST", "/api/cmd?token=" + TOKEN, b"", None,
         None, 400),
        ("a good line after a bad one", "POST", "/api/cmd?token=" + TOKEN,
         b"rotate x 10\nopacity scalar 1 nan 2 1", None, None, 400),
        ("save at a path of its own", "POST",
         "/api/save?what=/tmp/evil&token=" + TOKEN, b"", None, None, 400),
        ("another method", "DELETE", "/api/state?token=" + TOKEN, None, None,
         None, 405),
    ]
    for name, method, path, body, host, cookie, want in cases:
        st, data = req(method, path, body, host, cookie)
        if st not in (want if isinstance(want, tuple) else (want,)):
            fail("%s: %s %s answered %d (expected %d): %r" %
                 (name, method, path[:40], st, want, data[:200]))
        say("%s: %d %s" % (name, st, data[:70].decode(errors="replace")))
    s1 = state()
    if s1["state_seq"] != s0["state_seq"] or s1["view"] != s0["view"]:
        fail("a refused request changed the state")
    say("refused requests changed nothing (state_seq %d)" % s1["state_seq"])


def check_gimbal():
    """A view at 90 degrees about y (where the three saved rotations are
    degenerate) saves a scene that renders the same frame."""
    st, body = req("POST", "/api/cmd?token=" + TOKEN,
                   b"view reset\nrotate x 30\nrotate y 90\nrotate z 10")
    if st != 200:
        fail("gimbal view refused: %r" % body)
    want, seq = int(body), 0
    while True:
        c = http.client.HTTPConnection("127.0.0.1", PORT, timeout=60)
        c.request("GET", "/api/frame?after=%d&token=%s" % (seq, TOKEN))
        r = c.getresponse()
        r.read()
        if r.status == 200:
            f = [int(x) for x in r.getheader("X-Pvr-Frame").split()]
            seq = f[0]
            if f[1] >= want and f[4] == 1:
                break
        c.close()
    paths = []
    for what in ("scene", "frame"):
        st, body = req("POST", "/api/save?what=%s&token=%s" % (what, TOKEN),
                       b"")
        if st != 200:
            fail("save %s: %d %r" % (what, st, body))
        paths.append(body.decode())
    ref = os.path.join(OUT, "gimbal-%d.png")
    subprocess.run([VPRENDER, "--quiet", "-o", ref, paths[0]], check=True)
    md, psnr = browser.compare(VPRENDER, paths[1], ref % 0)
    say("view at y 90 degrees: saved frame vs vprender of %s: max diff %d, "
        "PSNR %.2f dB" % (os.path.basename(paths[0]), md, psnr))
    if psnr < MIN_PSNR:
        fail("gimbal view: PSNR %.2f dB < %.0f" % (psnr, MIN_PSNR))


check_refusals()
check_gimbal()

# ---- in the browser ----

d = browser.start()
try:
    d.get(URL)
    browser.wait_idle(d)
    say("page up: frame %s" % d.execute_script("return pvr.frame.seq"))
    canvas = d.find_element(By.ID, "frame")
    step = [0]
    prev = browser.canvas_png(d, os.path.join(OUT, "page-0.png"))

    def check(what):
        """The page shows a new frame equal to vprender's render of the
        scene the master saves now."""
        global prev
        browser.wait_idle(d)
        step[0] += 1
        shot = browser.canvas_png(d, os.path.join(OUT, "page-%d.png"
                                                  % step[0]))
        mx, _ = browser.compare(VPRENDER, prev, shot)
        if mx == 0:
            fail("%s: the image on the page did not change" % what)
        sc = browser.save(d, "scene")
        ref = os.path.join(OUT, "ref-%d-%%d.png" % step[0])
        r = subprocess.run([VPRENDER, "--quiet", "-o", ref, sc],
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail("%s: vprender on %s: %s" % (what, sc, r.stderr))
        md, psnr = browser.compare(VPRENDER, shot, ref % 0)
        say("%s: page changed (max diff %d from before); vs vprender of %s: "
            "max diff %d, PSNR %.2f dB" % (what, mx, os.path.basename(sc),
                                           md, psnr))
        if psnr < MIN_PSNR:
            fail("%s: page vs vprender PSNR %.2f dB < %.0f" %
                 (what, psnr, MIN_PSNR))
        prev = shot

    # drag: rotate (arcball), in small steps like a hand
    a = ActionChains(d).move_to_element(canvas).click_and_hold()
    for _ in range(8):
        a.move_by_offset(6, 2)
    a.release().perform()
    check("drag (rotate)")
    drafts = d.execute_script("return pvr.drafts")
    if drafts < 1:
        fail("the drag drew no draft frame (expected one slice per voxel "
             "while dragging at quality 2)")
    say("the drag drew %d draft frame(s) before the refined one" % drafts)

    # shift-drag: pan
    from selenium.webdriver.common.keys import Keys
    ActionChains(d).key_down(Keys.SHIFT).move_to_element(canvas) \
        .click_and_hold().move_by_offset(12, -8).release() \
        .key_up(Keys.SHIFT).perform()
    check("shift-drag (pan)")

    # wheel: zoom in
    ActionChains(d).scroll_from_origin(ScrollOrigin.from_element(canvas),
                                       0, -200).perform()
    check("wheel (zoom)")

    # move the third point of the opacity ramp down and left
    rc = d.find_element(By.ID, "ramp")
    x, y = d.execute_script("return pvr.rampPoint(2)")
    r = d.execute_script("const r = arguments[0].getBoundingClientRect();"
                         "return [r.left + r.width / 2, r.top + r.height / 2]",
                         rc)
    ActionChains(d).move_to_element_with_offset(rc, int(x - r[0]),
                                                int(y - r[1])) \
        .click_and_hold().move_by_offset(-15, 25).release().perform()
    sc = d.execute_script("return pvr.state.opacity_scalar")
    say("opacity ramp now %s" % sc)
    check("ramp point moved")

    # colour preset
    Select(d.find_element(By.ID, "preset")).select_by_value("hot")
    check("preset 'hot'")

    # bad input typed into the page: message shown, image and state kept
    seq0 = state()["state_seq"]
    for line, want in (("opacity scalar 10 0 5 1", "ramp out of order"),
                       ("opacity scalar nan 0 255 1", "bad V0 'nan'"),
                       ("preset sepia", "unknown preset 'sepia'")):
        n0 = d.execute_script("return pvr.errors")
        f = d.find_element(By.ID, "line")
        f.clear()
        f.send_keys(line)
        d.find_element(By.CSS_SELECTOR, "#line-form button").click()
        browser.wait(d, "pvr.errors > %d" % n0, 30, "the refusal of " + line)
        msg = d.find_element(By.ID, "msg").text
        if want not in msg:
            fail("bad input %r: the page says %r (expected %r)"
                 % (line, msg, want))
        say("bad input %r: page says %r" % (line, msg))
    browser.wait_idle(d)
    shot = browser.canvas_png(d, os.path.join(OUT, "page-bad.png"))
    if browser.compare(VPRENDER, prev, shot)[0] != 0 \
            or state()["state_seq"] != seq0:
        fail("bad input changed the image or the state")
    say("after bad input: same image, same state")

    # the session goes on
    d.find_element(By.ID, "shading").click()
    check("shading switched")

    # a second tab: no token in its address (the cookie), same state
    first = d.current_window_handle
    d.switch_to.new_window("tab")
    d.get("http://127.0.0.1:%d/" % PORT)
    browser.wait_idle(d)
    shot2 = browser.canvas_png(d, os.path.join(OUT, "tab2.png"))
    md, _ = browser.compare(VPRENDER, prev, shot2)
    st1 = d.execute_script("return pvr.state")
    if md != 0 or st1["view"] != state()["view"]:
        fail("the second tab shows another state (max diff %d)" % md)
    say("second tab: same image (max diff 0) and state")

    # close the second tab in the middle of a frame
    a = ActionChains(d).move_to_element(d.find_element(By.ID, "frame")) \
        .click_and_hold()
    for _ in range(4):
        a.move_by_offset(-8, 3)
    a.perform()
    d.close()
    d.switch_to.window(first)
    time.sleep(0.5)
    check("first tab after the second closed mid-frame")
    st, _ = req("GET", "/api/state?token=" + TOKEN)
    if st != 200:
        fail("master not serving after a tab closed mid-frame: %d" % st)
    say("master still serving after the tab closed mid-frame")

    # save frame: a PNG in the output directory, as shown
    fr = browser.save(d, "frame")
    if os.path.dirname(os.path.abspath(fr)) != os.path.abspath(OUT):
        fail("saved frame %s outside the output directory %s" % (fr, OUT))
    md, psnr = browser.compare(VPRENDER, prev, fr)
    if md > 1:
        fail("saved frame differs from the page: max diff %d" % md)
    say("saved frame %s equals the page (max diff %d)" % (fr, md))

    d.find_element(By.ID, "quit").click()
    browser.wait(d, "document.getElementById('status').textContent"
                 ".includes('stopped')", 30, "quit")
    say("quit from the page")
finally:
    d.quit()
