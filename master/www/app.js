// app.js: the viewer page of 'master --serve' (plain JavaScript, no
// libraries).  Everything the page changes goes to the master as lines of
// the scene language (POST /api/cmd); the master checks them with its
// scene parser and renders the newest state.  Frames come back through a
// long poll (GET /api/frame?after=N) as raw RGBA.  The view is always
// sent whole (view reset, three rotations, scale, translate), so the
// master may drop views it had no time to render.
'use strict';

const $ = (id) => document.getElementById(id);
const canvas = $('frame');
const ctx = canvas.getContext('2d');

// What tests and the benchmark read (window.pvr).
const pvr = {
  frame: { seq: 0, applied: 0, refined: 0, w: 0, h: 0 },
  acked: 0,          // newest command id the master accepted
  lat: [],           // {ms, refined, id}: pointer event -> frame on screen
  drawn: 0,          // frames drawn
  drafts: 0,         // of them drafts (a drag's cheaper quality)
  errors: 0,         // commands the master refused
  state: null,
};
window.pvr = pvr;

let state = null;          // the master's state (GET /api/state)
let stateSeq = -1;
let R = [1, 0, 0, 0, 1, 0, 0, 0, 1];   // world -> eye rotation, row-major
let zoom = 1, tx = 0, ty = 0;
let busy = 0;              // a drag or edit in progress: keep local values
const eventTime = new Map(); // command id -> time of its pointer event

// ---- talking to the master ----

const pending = new Map(); // kind -> {lines, inter, t}: newest per kind
let inflight = false;

function send(kind, lines, inter, t) {
  pending.set(kind, { lines, inter, t: t === undefined ? performance.now() : t });
  pump();
}

async function pump() {
  if (inflight || pending.size === 0) return;
  const items = [...pending.values()];
  pending.clear();
  inflight = true;
  const inter = items.every((i) => i.inter);
  const t = Math.min(...items.map((i) => i.t));
  try {
    const r = await fetch('api/cmd?interactive=' + (inter ? 1 : 0), {
      method: 'POST', body: items.map((i) => i.lines).join('\n'),
      credentials: 'same-origin' });
    const body = await r.text();
    if (r.ok) {
      const id = Number(body);
      pvr.acked = id;
      eventTime.set(id, t);
      showMsg('');
    } else {
      pvr.errors++;
      showMsg(body);
      stateSeq = -1;              // put the widgets back as the master has them
      await loadState(true);
    }
  } catch (e) {
    showMsg('cannot reach the master: ' + e);
  }
  inflight = false;
  pump();
}

function showMsg(s) { $('msg').textContent = s; }
function setStatus(s) { $('status').textContent = s; }

async function loadState(force) {
  const r = await fetch('api/state', { credentials: 'same-origin' });
  if (!r.ok) return;
  state = await r.json();
  pvr.state = state;
  stateSeq = state.state_seq;
  if (busy && !force) return;
  R = [0, 1, 2, 4, 5, 6, 8, 9, 10].map((i) => state.view[i]);
  zoom = state.zoom; tx = state.tx; ty = state.ty;
  fillWidgets();
}

async function frameLoop() {
  while (!pvr.stopped) {
    try {
      const r = await fetch('api/frame?after=' + pvr.frame.seq,
                            { credentials: 'same-origin' });
      if (r.status === 200) {
        const f = r.headers.get('X-Pvr-Frame').split(' ').map(Number);
        const tm = r.headers.get('X-Pvr-Time').split(' ').map(Number);
        const buf = await r.arrayBuffer();
        draw(f, tm, buf);
        setStatus('connected');
        if (f[5] !== stateSeq) await loadState(false);
      } else if (r.status !== 204) {
        setStatus('master answered ' + r.status);
        await sleep(1000);
      }
    } catch (e) {
      if (pvr.stopped) break;
      setStatus('master not reachable');
      await sleep(1000);
    }
  }
}

const sleep = (ms) => new Promise((ok) => setTimeout(ok, ms));
let fpsTimes = [];

function draw(f, tm, buf) {
  const [seq, applied, w, h, refined] = f;
  if (canvas.width !== w || canvas.height !== h) {
    canvas.width = w;
    canvas.height = h;
  }
  ctx.putImageData(new ImageData(new Uint8ClampedArray(buf), w, h), 0, 0);
  requestAnimationFrame(() => {
    const now = performance.now();
    let newest = -1;
    for (const id of eventTime.keys())
      if (id <= applied && id > newest) newest = id;
    if (newest >= 0) {
      pvr.lat.push({ ms: now - eventTime.get(newest), refined, id: newest });
      for (const id of [...eventTime.keys()])
        if (id <= applied) eventTime.delete(id);
    }
    pvr.frame = { seq, applied, refined, w, h };
    pvr.drawn++;
    if (!refined) pvr.drafts++;
    fpsTimes.push(now);
    fpsTimes = fpsTimes.filter((x) => x > now - 1000);
    $('timing').textContent =
      `frame ${seq}${refined ? '' : ' (draft)'}: setup ${tm[0].toFixed(1)} ` +
      `render ${tm[1].toFixed(1)} composite ${tm[2].toFixed(1)} collect ` +
      `${tm[3].toFixed(1)} total ${tm[4].toFixed(1)} ms; master ${tm[5]} ` +
      `fps, page ${fpsTimes.length} fps`;
  });
}

// ---- the view: arcball, pan, zoom ----

function mul3(a, b) {
  const r = new Array(9).fill(0);
  for (let i = 0; i < 3; i++)
    for (let j = 0; j < 3; j++)
      for (let k = 0; k < 3; k++) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}

// R = Rz(c) Ry(b) Rx(a), as 'rotate x a', 'rotate y b', 'rotate z c'.
function viewLines() {
  const d = 180 / Math.PI, cb = Math.hypot(R[0], R[3]);
  const b = Math.atan2(-R[6], cb);
  let a, c;
  if (cb > 1e-9) { a = Math.atan2(R[7], R[8]); c = Math.atan2(R[3], R[0]); }
  else { a = Math.atan2(-R[5], R[4]); c = 0; }
  return `view reset\nrotate x ${a * d}\nrotate y ${b * d}\n` +
    `rotate z ${c * d}\nscale ${zoom}\ntranslate ${tx} ${ty}`;
}

function sphere(e) {
  const r = canvas.getBoundingClientRect();
  const s = Math.min(r.width, r.height) / 2;
  let x = (e.clientX - r.left - r.width / 2) / s;
  let y = -(e.clientY - r.top - r.height / 2) / s;  // eye y points up
  const q = x * x + y * y;
  if (q > 1) { const n = Math.sqrt(q); x /= n; y /= n; return [x, y, 0]; }
  return [x, y, Math.sqrt(1 - q)];
}

// The rotation taking unit vector u to v (Rodrigues).
function rotBetween(u, v) {
  const ax = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
              u[0] * v[1] - u[1] * v[0]];
  const s = Math.hypot(...ax), c = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
  if (s < 1e-12) return [1, 0, 0, 0, 1, 0, 0, 0, 1];
  const [x, y, z] = ax.map((k) => k / s), t = 1 - c;
  return [t * x * x + c, t * x * y - s * z, t * x * z + s * y,
          t * x * y + s * z, t * y * y + c, t * y * z - s * x,
          t * x * z - s * y, t * y * z + s * x, t * z * z + c];
}

let drag = null;
const capture = (el, e) => {
  try { el.setPointerCapture(e.pointerId); } catch (x) { /* synthetic */ }
};
canvas.addEventListener('pointerdown', (e) => {
  capture(canvas, e);
  busy++;
  drag = { pan: e.shiftKey, v0: sphere(e), R0: R.slice(), x0: e.clientX,
           y0: e.clientY, tx0: tx, ty0: ty };
});
canvas.addEventListener('pointermove', (e) => {
  if (!drag) return;
  if (drag.pan) {
    const w = canvas.getBoundingClientRect().width;
    tx = drag.tx0 + (e.clientX - drag.x0) / w;
    ty = drag.ty0 - (e.clientY - drag.y0) / w;
  } else {
    R = mul3(rotBetween(drag.v0, sphere(e)), drag.R0);
  }
  send('view', viewLines(), true, e.timeStamp);
});
function endDrag(e) {
  if (!drag) return;
  drag = null;
  busy--;
  send('view', viewLines(), false, e.timeStamp);
}
canvas.addEventListener('pointerup', endDrag);
canvas.addEventListener('pointercancel', endDrag);

let wheelTimer = null;
canvas.addEventListener('wheel', (e) => {
  e.preventDefault();
  zoom = Math.min(1e3, Math.max(1e-3, zoom * Math.exp(-e.deltaY * 0.0015)));
  if (!wheelTimer) busy++;
  clearTimeout(wheelTimer);
  send('view', viewLines(), true, e.timeStamp);
  wheelTimer = setTimeout(() => {
    wheelTimer = null;
    busy--;
    send('view', viewLines(), false);
  }, 250);
}, { passive: false });

$('reset').onclick = () => send('view', 'view reset', false);

// ---- ramp editors (opacity by value over the histogram, by gradient) ----

function rampEditor(cv, getPts, kind, xrange, hist) {
  const g = cv.getContext('2d');
  const ed = { pts: [], dragging: -1 };
  const pad = 8;
  const X = (x) => { const [a, b] = xrange(); return pad + (x - a) / (b - a) * (cv.width - 2 * pad); };
  const Y = (y) => cv.height - pad - y * (cv.height - 2 * pad);
  const invX = (px) => { const [a, b] = xrange(); return a + (px - pad) / (cv.width - 2 * pad) * (b - a); };
  const invY = (py) => Math.min(1, Math.max(0, (cv.height - pad - py) / (cv.height - 2 * pad)));
  ed.paint = () => {
    g.clearRect(0, 0, cv.width, cv.height);
    const hs = hist ? hist() : null;
    if (hs && state) {
      const [a, b] = xrange(), [lo, hi] = state.range;
      const mx = Math.log1p(Math.max(...hs));
      g.fillStyle = '#345';
      for (let i = 0; i < hs.length; i++) {
        const x0 = X(lo + (hi - lo) * i / hs.length), x1 = X(lo + (hi - lo) * (i + 1) / hs.length);
        const h = Math.log1p(hs[i]) / mx * (cv.height - 2 * pad);
        g.fillRect(x0, cv.height - pad - h, Math.max(1, x1 - x0), h);
      }
      void a; void b;
    }
    g.strokeStyle = '#fc6';
    g.beginPath();
    ed.pts.forEach((p, i) => (i ? g.lineTo : g.moveTo).call(g, X(p[0]), Y(p[1])));
    g.stroke();
    g.fillStyle = '#fff';
    for (const p of ed.pts) { g.beginPath(); g.arc(X(p[0]), Y(p[1]), 4, 0, 7); g.fill(); }
  };
  ed.load = () => { if (ed.dragging < 0) ed.pts = getPts().map((p) => p.slice()); ed.paint(); };
  ed.line = () => ed.pts.length === 0 ? `opacity ${kind} off` :
    `opacity ${kind} ` + ed.pts.map((p) => `${p[0]} ${p[1]}`).join(' ');
  ed.xy = (i) => { const r = cv.getBoundingClientRect(); const s = r.width / cv.width;
    return [r.left + X(ed.pts[i][0]) * s, r.top + Y(ed.pts[i][1]) * s]; };
  const local = (e) => { const r = cv.getBoundingClientRect(); const s = cv.width / r.width;
    return [(e.clientX - r.left) * s, (e.clientY - r.top) * s]; };
  const near = (px, py) => ed.pts.findIndex((p) => Math.hypot(X(p[0]) - px, Y(p[1]) - py) < 7);
  cv.addEventListener('pointerdown', (e) => {
    const [px, py] = local(e);
    const i = near(px, py);
    if (i < 0) return;
    capture(cv, e);
    ed.dragging = i;
    busy++;
  });
  cv.addEventListener('pointermove', (e) => {
    if (ed.dragging < 0) return;
    const [px, py] = local(e), i = ed.dragging, p = ed.pts;
    let x = invX(px);
    // keep the points in order; the master refuses an unsorted ramp
    const [a, b] = xrange(), eps = (b - a) * 1e-4;
    if (i > 0) x = Math.max(x, p[i - 1][0] + eps);
    if (i < p.length - 1) x = Math.min(x, p[i + 1][0] - eps);
    p[i] = [Number(x.toPrecision(6)), Number(invY(py).toFixed(4))];
    ed.paint();
    send('opacity ' + kind, ed.line(), true, e.timeStamp);
  });
  const up = (e) => {
    if (ed.dragging < 0) return;
    ed.dragging = -1;
    busy--;
    send('opacity ' + kind, ed.line(), false, e.timeStamp);
  };
  cv.addEventListener('pointerup', up);
  cv.addEventListener('pointercancel', up);
  cv.addEventListener('dblclick', (e) => {
    const [px, py] = local(e), i = near(px, py);
    if (i >= 0) {
      if (ed.pts.length <= 2) { showMsg('a ramp needs at least 2 points'); return; }
      ed.pts.splice(i, 1);
    } else {
      const x = Number(invX(px).toPrecision(6));
      let k = ed.pts.findIndex((p) => p[0] > x);
      if (k < 0) k = ed.pts.length;
      ed.pts.splice(k, 0, [x, Number(invY(py).toFixed(4))]);
    }
    ed.paint();
    send('opacity ' + kind, ed.line(), false);
  });
  return ed;
}

const span = (pts, lo, hi) => {
  const xs = pts.map((p) => p[0]);
  return [Math.min(lo, ...xs), Math.max(hi, ...xs)];
};
const ramp = rampEditor($('ramp'), () => state.opacity_scalar, 'scalar',
  () => span(state.opacity_scalar, state.range[0], state.range[1]),
  () => state.hist);
const gramp = rampEditor($('gramp'), () => state.opacity_gradient, 'gradient',
  () => span(state.opacity_gradient, 0, Math.max(1, state.range[1] - state.range[0])),
  null);
pvr.rampPoint = (i) => ramp.xy(i);

$('grad-on').onchange = (e) => {
  const g = Math.max(1, state.range[1] - state.range[0]) / 4;
  send('opacity gradient', e.target.checked ?
    `opacity gradient 0 0 ${g} 1` : 'opacity gradient off', false);
};

// ---- colour ----

const hex = (v) => Math.round(Math.min(1, Math.max(0, v)) * 255).toString(16).padStart(2, '0');
const toHex = (rgb) => '#' + rgb.map(hex).join('');
const fromHex = (h) => [1, 3, 5].map((i) => parseInt(h.substr(i, 2), 16) / 255);
let colors = [];

function colorLine() {
  return colors.length === 0 ? 'color off' : 'color ' +
    colors.map((c) => `${c[0]} ${c[1].toFixed(4)} ${c[2].toFixed(4)} ${c[3].toFixed(4)}`).join(' ');
}

function fillColors() {
  const t = $('colors');
  t.textContent = '';
  colors.forEach((c, i) => {
    const tr = t.insertRow();
    const v = document.createElement('input');
    v.type = 'number'; v.value = c[0]; v.step = 'any';
    v.onchange = () => { colors[i][0] = Number(v.value); sendColors(); };
    const col = document.createElement('input');
    col.type = 'color'; col.value = toHex(c.slice(1));
    col.onchange = () => { colors[i] = [colors[i][0], ...fromHex(col.value)]; sendColors(); };
    const del = document.createElement('button');
    del.textContent = 'remove';
    del.onclick = () => { colors.splice(i, 1); sendColors(); fillColors(); };
    tr.insertCell().append(v);
    tr.insertCell().append(col);
    tr.insertCell().append(del);
  });
}

function sendColors() { $('preset').value = ''; send('color', colorLine(), false); }

$('color-add').onclick = () => {
  const last = colors.length ? colors[colors.length - 1][0] : state.range[0];
  colors.push([last + Math.max(1, (state.range[1] - state.range[0]) / 8), 1, 1, 1]);
  fillColors();
  sendColors();
};
$('color-off').onclick = () => { colors = []; fillColors(); sendColors(); };
$('preset').onchange = (e) => {
  if (e.target.value) send('color', 'preset ' + e.target.value, false);
};

// ---- switches ----

$('shading').onchange = (e) => {
  const p = state.phong.every((v) => v === 0) ? [0.2, 0.7, 0.3, 10] : state.phong;
  send('shading', e.target.checked ? 'shading phong ' + p.join(' ') +
       (state.two_sided ? ' two-sided' : '') : 'shading off', false);
};
$('depthcue').onchange = (e) => {
  const f = state.dc[0] > 0 ? state.dc : [1, 0.5];
  send('depthcue', e.target.checked ? `depthcue ${f[0]} ${f[1]}` : 'depthcue off', false);
};
$('mode').onchange = (e) => send('mode', 'mode ' + e.target.value, false);
$('quality').onchange = (e) => send('quality', 'quality ' + e.target.value, false);
$('line-form').onsubmit = (e) => {
  e.preventDefault();
  send('line', $('line').value, false);
};

async function post(path) {
  let r, t;
  try {
    r = await fetch(path, { method: 'POST', credentials: 'same-origin' });
    t = await r.text();
  } catch (e) {
    showMsg('no answer from the master: ' + e);
    return null;
  }
  if (r.ok) { $('note').textContent = t; showMsg(''); } else showMsg(t);
  return r.ok ? t : null;
}
pvr.save = (what) => post('api/save?what=' + what);
$('save-scene').onclick = () => pvr.save('scene');
$('save-frame').onclick = () => pvr.save('frame');
$('quit').onclick = async () => {
  pvr.stopped = true;           // the frame loop ends too
  await post('api/quit');
  setStatus('the master has stopped');
};

function fillWidgets() {
  ramp.load();
  gramp.load();
  $('grad-on').checked = state.opacity_gradient.length > 0;
  colors = state.color.map((c) => c.slice());
  fillColors();
  const ps = $('preset');
  if (ps.options.length === 1)
    for (const n of state.presets.split(' ')) ps.add(new Option(n, n));
  $('shading').checked = !!state.shading;
  $('depthcue').checked = !!state.depthcue;
  $('mode').value = state.mode;
  const q = state.quality.join(' ');
  if (![...$('quality').options].some((o) => o.value === q))
    $('quality').add(new Option(q, q));
  $('quality').value = q;
  if (state.note) $('note').textContent = state.note;
}

pvr.canvasPNG = () => canvas.toDataURL('image/png');
pvr.idle = () => !inflight && pending.size === 0 && busy === 0 &&
  pvr.frame.applied >= pvr.acked && pvr.frame.refined === 1;
pvr.send = (line) => send('line', line, false);

loadState(true).catch(() => setStatus("master not reachable")).finally(frameLoop);
