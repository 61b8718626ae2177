// mimic studio's page: register markers, label behaviours, train, classify and correct.
// Everything the page knows comes from the studio's API (pipelines/studio/studio.cpp); the
// page keeps the work in progress (named markers, ranges, corrections) and saves it as files.
'use strict';

const $ = (id) => document.getElementById(id);
const S = {
  token: new URLSearchParams(location.search).get('token') || '',
  server: null,        // the last /api/state
  generation: -1,      // which video the page shows
  times: [],           // PTS of every frame, seconds
  width: 320, height: 240, fps: 0,
  n: 0,                // the frame shown
  playing: false,
  image: null, imageFrame: -1,
  layout: { names: [], bones: [], source: '' },
  suggestion: null,    // {frame, blobs, frame_height}
  named: {},           // marker name -> blob index
  pendingBlob: -1,
  bones: [],           // [[a, b]] by name
  drawingBone: null,   // null, or [] / [first name] while drawing
  hueWiden: 0,
  preview: null,       // {frame, markers}
  tracks: null,        // /api/tracks
  ranges: [],          // [{first, last, label}] frame indices, inclusive
  markStart: null, markEnd: null,
  decisions: [],       // ipca's, from the last classification
  corrections: {},     // decision index -> label
  modelClasses: [],
  jobId: 0, watching: false,
};
window.studio = S;  // for the browser tests and the curious

// ---- the API -----------------------------------------------------------------------------

async function api(method, path, body) {
  const r = await fetch(path, {
    method,
    headers: { 'X-Mimic-Token': S.token, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  let j;
  try { j = await r.json(); } catch (_) { j = { error: `${r.status} ${r.statusText}` }; }
  if (!r.ok) {
    const e = new Error(j.error || `${r.status} ${r.statusText}`);
    e.status = r.status; e.body = j;
    throw e;
  }
  return j;
}

// POST that asks before replacing an existing file (the server answers 409 with exists).
async function postAsking(path, body) {
  try {
    return await api('POST', path, body);
  } catch (e) {
    if (e.status === 409 && e.body && e.body.exists) {
      if (!confirm(e.message)) return null;
      return await api('POST', path, Object.assign({}, body, { overwrite: true }));
    }
    throw e;
  }
}

function showError(e) {
  const msg = e instanceof Error ? e.message : String(e);
  $('error-text').textContent = msg;
  $('error').hidden = false;
  console.warn('mimic studio:', msg);
}
function clearError() { $('error').hidden = true; }
async function guarded(fn) {
  try { clearError(); await fn(); } catch (e) { showError(e); }
}
function status(text) { $('status').textContent = text; }
function q(path, params) {
  const u = new URLSearchParams(params);
  return `${path}?${u}`;
}
const frameUrl = (n) => q('/api/frame', { n, g: S.generation });

// ---- frames and time ---------------------------------------------------------------------

const N = () => S.times.length;
function frameDuration(n) {
  if (n + 1 < N()) return S.times[n + 1] - S.times[n];
  if (S.fps > 0) return 1 / S.fps;
  return N() > 1 ? S.times[n] - S.times[n - 1] : 1 / 30;
}
function nearestFrame(t) {
  const a = S.times;
  let lo = 0, hi = a.length - 1;
  if (hi < 0) return 0;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (a[mid] < t) lo = mid + 1; else hi = mid;
  }
  if (lo > 0 && t - a[lo - 1] < a[lo] - t) lo--;
  return lo;
}
// A range [first, last] as the file's [start, end): end is the next frame's time.
function rangeTimes(r) {
  return { start: S.times[r.first], end: S.times[r.last] + frameDuration(r.last) };
}
function rangeFrames(start, end) {
  let first = S.times.findIndex((t) => t >= start);
  let last = -1;
  for (let i = 0; i < N(); i++) if (S.times[i] < end) last = i;
  if (first < 0) first = N();
  return { first, last };
}
function fmt(t) { return t.toFixed(3); }

// ---- showing a frame ---------------------------------------------------------------------

function showFrame(n, opts = {}) {
  if (!N()) return;
  n = Math.max(0, Math.min(N() - 1, n | 0));
  S.n = n;
  $('scrub').value = n;
  $('frame-label').textContent =
    `frame ${n} / ${N() - 1} · ${fmt(S.times[n])} s`;
  document.body.dataset.frame = String(n);
  if (S.playing) { draw(); return; }
  const img = new Image();
  img.onload = () => {
    if (S.n !== n) return;
    S.image = img; S.imageFrame = n;
    document.body.dataset.shown = String(n);
    draw();
  };
  img.src = frameUrl(n);
  if (!opts.keepVideo) {
    const v = $('video');
    if (v.readyState > 0 && !S.playing) v.currentTime = S.times[n] + frameDuration(n) / 2;
  }
  // The live preview belongs to registration; while labelling the tracked markers are drawn.
  if ($('live-preview').checked && Object.keys(S.named).length && !opts.noPreview &&
      !$('tab-register').hidden) schedulePreview();
  updateMarks();
}

function markerColour(i, count) { return `hsl(${(i * 360 / Math.max(1, count)) | 0} 90% 55%)`; }
const palette = ['#4e79a7', '#f28e2b', '#59a14f', '#e15759', '#b07aa1', '#edc948', '#76b7b2',
  '#ff9da7', '#9c755f', '#bab0ac'];
const labelColours = {};
function labelColour(label) {
  if (!(label in labelColours)) labelColours[label] = palette[Object.keys(labelColours).length % palette.length];
  return labelColours[label];
}

// Marker positions to draw on frame n: the live preview there, else the tracked ones.
function positionsAt(n) {
  if (S.preview && S.preview.frame === n)
    return S.preview.markers.filter((m) => m.visible).map((m) => ({ name: m.name, x: m.x, y: m.y }));
  if (S.tracks && S.tracks.frames[n]) {
    const row = S.tracks.frames[n], out = [];
    S.tracks.names.forEach((name, k) => {
      if (row[2 * k] !== null) out.push({ name, x: row[2 * k], y: row[2 * k + 1] });
    });
    return out;
  }
  return [];
}

function draw() {
  const c = $('canvas'), g = c.getContext('2d');
  if (c.width !== S.width || c.height !== S.height) { c.width = S.width; c.height = S.height; }
  g.clearRect(0, 0, c.width, c.height);
  if (!S.playing && S.image && S.imageFrame === S.n) g.drawImage(S.image, 0, 0, c.width, c.height);
  const lw = Math.max(1, S.height / 240);
  g.lineWidth = lw;
  g.font = `${Math.round(10 * lw)}px sans-serif`;
  // The blobs of the suggestion, on its frame.
  if (S.suggestion && S.suggestion.frame === S.n && !S.playing) {
    const byBlob = {};
    for (const [name, i] of Object.entries(S.named)) byBlob[i] = name;
    S.suggestion.blobs.forEach((b, i) => {
      const named = byBlob[i];
      g.strokeStyle = named ? '#00ff66' : (i === S.pendingBlob ? '#ffff00' : '#ffffff');
      g.setLineDash(named ? [] : [3 * lw, 2 * lw]);
      g.beginPath();
      g.arc(b.x, b.y, b.radius + 3 * lw, 0, 2 * Math.PI);
      g.stroke();
      g.setLineDash([]);
      g.fillStyle = '#fff';
      g.fillText(named || String(i + 1), b.x + b.radius + 4 * lw, b.y - 2 * lw);
    });
  }
  // Markers (preview or tracked) and bones between them.
  const pos = positionsAt(S.n);
  const at = {};
  for (const p of pos) at[p.name] = p;
  g.strokeStyle = 'rgba(255,255,255,.8)';
  for (const [a, b] of S.bones) {
    if (!at[a] || !at[b]) continue;
    g.beginPath(); g.moveTo(at[a].x, at[a].y); g.lineTo(at[b].x, at[b].y); g.stroke();
  }
  pos.forEach((p) => {
    g.strokeStyle = '#000'; g.fillStyle = '#ffeb3b';
    g.beginPath(); g.arc(p.x, p.y, 3 * lw, 0, 2 * Math.PI); g.fill(); g.stroke();
    if (!(S.suggestion && S.suggestion.frame === S.n)) {
      g.fillStyle = '#fff';
      g.fillText(p.name, p.x + 4 * lw, p.y - 4 * lw);
    }
  });
  drawTimeline();
}

function drawTimeline() {
  const c = $('timeline'), g = c.getContext('2d');
  const w = c.clientWidth || 800;
  if (c.width !== w) c.width = w;
  g.clearRect(0, 0, c.width, c.height);
  const n = N();
  if (!n) return;
  const x = (i) => (i / Math.max(1, n - 1)) * (c.width - 2) + 1;
  const span = (first, last, y, h, fill, text, outline) => {
    const x0 = x(first), x1 = Math.max(x0 + 2, x(last + 1 < n ? last + 1 : last));
    g.fillStyle = fill; g.fillRect(x0, y, x1 - x0, h);
    if (outline) { g.strokeStyle = outline; g.lineWidth = 2; g.strokeRect(x0 + 1, y + 1, x1 - x0 - 2, h - 2); }
    if (text && x1 - x0 > 20) {
      g.fillStyle = '#000'; g.font = '11px sans-serif';
      g.fillText(text, x0 + 3, y + h - 5, x1 - x0 - 4);
    }
  };
  g.fillStyle = '#f3f3f3';
  for (const y of [4, 30, 56]) g.fillRect(0, y, c.width, 24);
  for (const r of S.ranges) span(r.first, r.last, 4, 24, labelColour(r.label), r.label);
  if (S.tracks)
    for (const s of S.tracks.segments) span(s.first, s.last, 30, 24, s.kept ? '#b8c4d6' : '#e0e0e0', 'cut');
  S.decisions.forEach((d, i) => {
    const mine = userLabel(d);
    const label = S.corrections[i] || d.label;
    span(d.first, d.last, 56, 24, labelColour(label), (S.corrections[i] ? '✎ ' : '') + label,
         mine && mine !== label ? '#c62828' : null);
  });
  if (S.markStart !== null) { g.fillStyle = '#1f6feb'; g.fillRect(x(S.markStart) - 1, 0, 3, c.height); }
  if (S.markEnd !== null) { g.fillStyle = '#8e24aa'; g.fillRect(x(S.markEnd) - 1, 0, 3, c.height); }
  g.fillStyle = '#d00';
  g.fillRect(x(S.n) - 1, 0, 2, c.height);
}

// ---- playing -----------------------------------------------------------------------------

function play() {
  const v = $('video');
  if (!v.src) return;
  S.playing = true;
  $('play').textContent = '❚❚';
  v.currentTime = S.times[S.n];
  const step = (_now, meta) => {
    if (!S.playing) return;
    showFrame(nearestFrame(meta.mediaTime), { keepVideo: true, noPreview: true });
    v.requestVideoFrameCallback(step);
  };
  if (v.requestVideoFrameCallback) v.requestVideoFrameCallback(step);
  v.play().catch(showError);
}
function pause() {
  const v = $('video');
  S.playing = false;
  $('play').textContent = '▶';
  v.pause();
  showFrame(S.n, { keepVideo: true });
}
$('video').addEventListener('ended', () => { if (S.playing) pause(); });
$('play').onclick = () => (S.playing ? pause() : play());
$('prev').onclick = () => { if (S.playing) pause(); showFrame(S.n - 1); };
$('next').onclick = () => { if (S.playing) pause(); showFrame(S.n + 1); };
$('scrub').oninput = () => { if (S.playing) pause(); showFrame(+$('scrub').value); };
(() => {
  const t = $('timeline');
  let dragging = false;
  const go = (e) => {
    const r = t.getBoundingClientRect();
    const f = Math.round(((e.clientX - r.left) / r.width) * (N() - 1));
    if (S.playing) pause();
    showFrame(f);
  };
  t.addEventListener('mousedown', (e) => { dragging = true; go(e); });
  window.addEventListener('mousemove', (e) => { if (dragging) go(e); });
  window.addEventListener('mouseup', () => { dragging = false; });
})();
document.addEventListener('keydown', (e) => {
  if (e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
  if (e.key === ' ') { e.preventDefault(); $('play').click(); }
  else if (e.key === 'ArrowLeft') $('prev').click();
  else if (e.key === 'ArrowRight') $('next').click();
  else if (e.key === '[') $('mark-start').click();
  else if (e.key === ']') $('mark-end').click();
});

// ---- tabs --------------------------------------------------------------------------------

for (const b of document.querySelectorAll('.tab'))
  b.onclick = () => {
    for (const o of document.querySelectorAll('.tab')) o.classList.toggle('active', o === b);
    for (const p of document.querySelectorAll('.tab-page')) p.hidden = p.id !== `tab-${b.dataset.tab}`;
    drawTimeline();
  };

// ---- registration ------------------------------------------------------------------------

$('suggest').onclick = () => guarded(async () => {
  $('suggest-info').textContent = 'looking…';
  const s = await api('GET', q('/api/suggest', { n: S.n }));
  S.suggestion = s;
  S.named = {};
  S.pendingBlob = -1;
  S.preview = null;
  $('suggest-info').textContent =
    `${s.blobs.length} blobs in ${s.colours} colours on frame ${s.frame}: click the markers`;
  renderMarkers();
  draw();
});

function canvasPoint(e) {
  const c = $('canvas'), r = c.getBoundingClientRect();
  return { x: ((e.clientX - r.left) / r.width) * c.width, y: ((e.clientY - r.top) / r.height) * c.height };
}

$('canvas').addEventListener('click', (e) => {
  const p = canvasPoint(e);
  if (S.drawingBone) { boneClick(p); return; }
  if (!S.suggestion || S.suggestion.frame !== S.n) return;
  let best = -1, bestD = Infinity;
  S.suggestion.blobs.forEach((b, i) => {
    const d = Math.hypot(b.x - p.x, b.y - p.y);
    if (d < b.radius + 8 * Math.max(1, S.height / 240) && d < bestD) { best = i; bestD = d; }
  });
  if (best < 0) return;
  openNamer(best);
});

function openNamer(i) {
  S.pendingBlob = i;
  const sel = $('name-select');
  sel.innerHTML = '';
  const taken = new Set(Object.keys(S.named).filter((k) => S.named[k] !== i));
  for (const name of S.layout.names) {
    const o = document.createElement('option');
    o.value = name;
    o.textContent = taken.has(name) ? `${name} (named)` : name;
    sel.appendChild(o);
  }
  const current = Object.keys(S.named).find((k) => S.named[k] === i);
  const free = S.layout.names.find((k) => !taken.has(k));
  sel.value = current || free || S.layout.names[0];
  $('namer-blob').textContent = String(i + 1);
  $('namer').hidden = false;
  draw();
}

$('name-ok').onclick = () => {
  const i = S.pendingBlob, name = $('name-select').value;
  if (i < 0 || !name) return;
  for (const k of Object.keys(S.named)) if (S.named[k] === i) delete S.named[k];
  S.named[name] = i;
  S.pendingBlob = -1;
  $('namer').hidden = true;
  renderMarkers();
  draw();
  if ($('live-preview').checked) schedulePreview();
};
$('name-skip').onclick = () => {
  for (const k of Object.keys(S.named)) if (S.named[k] === S.pendingBlob) delete S.named[k];
  S.pendingBlob = -1;
  $('namer').hidden = true;
  renderMarkers();
  draw();
};

function renderMarkers() {
  const tb = $('markers').querySelector('tbody');
  tb.innerHTML = '';
  for (const name of S.layout.names) {
    if (!(name in S.named)) continue;
    const b = S.suggestion.blobs[S.named[name]];
    const tr = document.createElement('tr');
    tr.dataset.marker = name;
    tr.innerHTML = `<td>${name}</td><td>${S.named[name] + 1}</td>` +
      `<td class="swatch"><span style="background:hsl(${b.hue} 90% 50%)"></span> ${Math.round(b.hue)}°</td>` +
      `<td><button title="forget">×</button></td>`;
    tr.querySelector('button').onclick = () => { delete S.named[name]; renderMarkers(); draw(); };
    tb.appendChild(tr);
  }
  const missing = S.layout.names.filter((k) => !(k in S.named));
  $('suggest-info').dataset.named = String(Object.keys(S.named).length);
  if (S.suggestion)
    $('suggest-info').textContent = `${Object.keys(S.named).length} of ${S.layout.names.length} named` +
      (missing.length ? ` (left: ${missing.join(', ')})` : '');
  renderBones();
}

function renderLayout() {
  $('layout-source').textContent = `${S.layout.source}: ${S.layout.names.length} markers, ${S.layout.bones.length} bones`;
}

function renderBones() {
  const ul = $('bones');
  ul.innerHTML = '';
  S.bones = S.bones.filter(([a, b]) => a in S.named && b in S.named);
  for (const [a, b] of S.bones) {
    const li = document.createElement('li');
    li.textContent = `${a} – ${b} `;
    const x = document.createElement('button');
    x.textContent = '×';
    x.onclick = () => { S.bones = S.bones.filter((p) => !(p[0] === a && p[1] === b)); renderBones(); draw(); };
    li.appendChild(x);
    ul.appendChild(li);
  }
}

$('accept-bones').onclick = () => {
  const have = new Set(S.bones.map(([a, b]) => `${a}-${b}`));
  for (const [a, b] of S.layout.bones)
    if (a in S.named && b in S.named && !have.has(`${a}-${b}`)) S.bones.push([a, b]);
  renderBones();
  draw();
};
$('draw-bone').onclick = () => {
  S.drawingBone = S.drawingBone ? null : [];
  $('draw-bone').classList.toggle('on', !!S.drawingBone);
  $('bone-info').textContent = S.drawingBone ? 'click the first marker' : '';
};
function boneClick(p) {
  // The nearest named marker on this frame (suggested blob, preview or track).
  const cands = [];
  if (S.suggestion && S.suggestion.frame === S.n)
    for (const [name, i] of Object.entries(S.named)) cands.push({ name, x: S.suggestion.blobs[i].x, y: S.suggestion.blobs[i].y });
  else cands.push(...positionsAt(S.n));
  let best = null, bestD = 20 * Math.max(1, S.height / 240);
  for (const c of cands) { const d = Math.hypot(c.x - p.x, c.y - p.y); if (d < bestD) { best = c; bestD = d; } }
  if (!best) return;
  S.drawingBone.push(best.name);
  if (S.drawingBone.length === 2) {
    const [a, b] = S.drawingBone;
    if (a !== b && !S.bones.some(([x, y]) => (x === a && y === b) || (x === b && y === a))) S.bones.push([a, b]);
    S.drawingBone = [];
    renderBones();
    draw();
  }
  $('bone-info').textContent = S.drawingBone.length ? `from ${S.drawingBone[0]}: click the second marker` : 'click the first marker (again "Draw a bone" to finish)';
}

$('hue-widen').oninput = () => {
  S.hueWiden = +$('hue-widen').value;
  $('hue-widen-value').textContent = `${S.hueWiden}°`;
  if ($('live-preview').checked) schedulePreview();
};

// The profile the page stands for: the named blobs' colour windows, in layout order.
function currentProfile() {
  if (!S.suggestion) throw new Error('no markers yet: find the blobs and name them (tab 1)');
  const wrap = (h) => ((h % 360) + 360) % 360;
  const markers = [];
  for (const name of S.layout.names) {
    if (!(name in S.named)) continue;
    const b = S.suggestion.blobs[S.named[name]];
    let [lo, hi] = b.h;
    if (S.hueWiden) {
      const width = (hi - lo + 360) % 360;
      const w = Math.max(-width / 2 + 1, S.hueWiden);
      lo = wrap(lo - w); hi = wrap(hi + w);
    }
    markers.push({ name, h: [lo, hi], s: b.s, v: b.v, size: b.size, position: b.position });
  }
  return { markers, bones: S.bones, frame_height: S.suggestion.frame_height };
}

let previewTimer = 0;
function schedulePreview() {
  clearTimeout(previewTimer);
  previewTimer = setTimeout(() => runPreview().catch(showError), 350);
}
async function runPreview() {
  if (!Object.keys(S.named).length) return;
  const n = S.n;
  const r = await api('POST', '/api/preview', { frame: n, profile: currentProfile() });
  S.preview = r;
  $('preview-info').textContent = `frame ${n}: ${r.found} of ${r.markers.length} found` +
    (r.found < r.markers.length ? ` (missing: ${r.markers.filter((m) => !m.visible).map((m) => m.name).join(', ')})` : '');
  $('preview-info').dataset.found = String(r.found);
  if (S.n === n) draw();
}
$('preview').onclick = () => guarded(runPreview);

$('save-profile').onclick = () => guarded(async () => {
  const path = $('profile-path').value.trim();
  const r = await postAsking('/api/save', { kind: 'profile', path, data: currentProfile() });
  if (r) status(`saved ${r.saved}`);
});
$('load-profile').onclick = () => guarded(async () => {
  const r = await api('GET', q('/api/load', { kind: 'profile', path: $('profile-path').value.trim() }));
  adoptProfile(r.profile);
});
// A loaded profile becomes a suggestion whose blobs are its markers (at their rest positions).
function adoptProfile(p) {
  const blobs = p.markers.map((m) => ({
    x: (m.position ? m.position[0] : 0.5) * S.width, y: (m.position ? m.position[1] : 0.5) * S.height,
    radius: m.size * (p.frame_height ? S.height / p.frame_height : 1),
    hue: (m.h[0] + ((m.h[1] - m.h[0] + 360) % 360) / 2) % 360,
    h: m.h, s: m.s, v: m.v, size: m.size, position: m.position || null }));
  S.suggestion = { frame: S.n, blobs, frame_height: p.frame_height, colours: 0 };
  S.named = {};
  p.markers.forEach((m, i) => { S.named[m.name] = i; });
  for (const m of p.markers) if (!S.layout.names.includes(m.name)) S.layout.names.push(m.name);
  S.bones = p.bones || [];
  renderMarkers();
  schedulePreview();
  draw();
}

$('load-layout').onclick = () => guarded(async () => {
  const r = await api('GET', q('/api/load', { kind: 'layout', path: $('layout-path').value.trim() }));
  S.layout = r.layout;
  renderLayout();
  renderMarkers();
});
$('builtin-layout').onclick = () => guarded(async () => {
  S.layout = (await api('POST', '/api/layout/builtin', {})).layout;
  renderLayout();
  renderMarkers();
});

$('track').onclick = () => guarded(async () => {
  await api('POST', '/api/track', { profile: currentProfile() });
  watchJob();
});

async function afterTrack() {
  S.tracks = await api('GET', '/api/tracks');
  S.preview = null;
  const worst = Object.entries(S.tracks.found).sort((a, b) => a[1] - b[1])[0];
  $('track-info').textContent = `${(100 * S.tracks.found_all).toFixed(2)}% of the markers found in ${S.tracks.tracked_frames} frames` +
    (worst ? `; least: ${worst[0]} ${(100 * worst[1]).toFixed(1)}%` : '');
  $('track-info').dataset.found = String(S.tracks.found_all);
  renderCuts();
  draw();
}

// ---- labelling ---------------------------------------------------------------------------

function updateMarks() {
  const s = S.markStart, e = S.markEnd;
  $('mark-info').textContent = s === null && e === null ? '–' :
    `${s === null ? '?' : s} … ${e === null ? '?' : e}` +
    (s !== null && e !== null ? ` (${fmt(S.times[e] + frameDuration(e) - S.times[s])} s)` : '');
}
$('mark-start').onclick = () => { S.markStart = S.n; if (S.markEnd !== null && S.markEnd < S.n) S.markEnd = null; updateMarks(); drawTimeline(); };
$('mark-end').onclick = () => { S.markEnd = S.n; if (S.markStart !== null && S.markStart > S.n) S.markStart = null; updateMarks(); drawTimeline(); };

function overlaps(first, last, except) {
  return S.ranges.find((r) => r !== except && r.first <= last && first <= r.last);
}
$('add-range').onclick = () => guarded(async () => {
  const label = $('label-input').value.trim();
  if (S.markStart === null || S.markEnd === null) throw new Error('mark the start and the end first');
  if (!label) throw new Error('type or pick a label');
  if (label.includes(',')) throw new Error("a label may not contain ','");
  const o = overlaps(S.markStart, S.markEnd);
  if (o) throw new Error(`overlaps the range ${o.first}–${o.last} (${o.label}): ranges may touch, not overlap`);
  S.ranges.push({ first: S.markStart, last: S.markEnd, label });
  S.ranges.sort((a, b) => a.first - b.first);
  S.markStart = S.markEnd = null;
  $('label-input').value = '';
  renderRanges();
  updateMarks();
  drawTimeline();
});

function renderRanges() {
  const tb = $('ranges').querySelector('tbody');
  tb.innerHTML = '';
  S.ranges.forEach((r) => {
    const tr = document.createElement('tr');
    const t = rangeTimes(r);
    tr.innerHTML = `<td><input type="number" min="0" class="first" value="${r.first}"></td>` +
      `<td><input type="number" min="0" class="last" value="${r.last}"></td>` +
      `<td>${fmt(t.start)}–${fmt(t.end)}</td><td><input class="label" value=""></td>` +
      `<td><button class="go" title="show its first frame">⤴</button><button class="del" title="delete">×</button></td>`;
    tr.querySelector('.label').value = r.label;
    const edit = () => guarded(async () => {
      const first = +tr.querySelector('.first').value, last = +tr.querySelector('.last').value;
      const label = tr.querySelector('.label').value.trim();
      if (!(first >= 0 && last >= first && last < N())) throw new Error(`frames ${first}–${last}: the first must not be after the last, both within 0–${N() - 1}`);
      if (!label || label.includes(',')) throw new Error('a label is needed, without commas');
      const o = overlaps(first, last, r);
      if (o) throw new Error(`overlaps the range ${o.first}–${o.last} (${o.label})`);
      Object.assign(r, { first, last, label });
      S.ranges.sort((a, b) => a.first - b.first);
      renderRanges();
      drawTimeline();
    });
    for (const i of tr.querySelectorAll('input')) i.onchange = edit;
    tr.querySelector('.del').onclick = () => { S.ranges = S.ranges.filter((x) => x !== r); renderRanges(); drawTimeline(); };
    tr.querySelector('.go').onclick = () => showFrame(r.first);
    tb.appendChild(tr);
  });
  const labels = new Set([...S.ranges.map((r) => r.label), ...S.modelClasses]);
  $('label-list').innerHTML = [...labels].map((l) => `<option value="${l.replace(/"/g, '&quot;')}">`).join('');
}

function rangesForFile(list) {
  return list.map((r) => Object.assign(rangeTimes(r), { label: r.label }));
}
$('save-ranges').onclick = () => guarded(async () => {
  if (!S.ranges.length) throw new Error('no ranges to save: mark and label some first');
  const r = await postAsking('/api/save', { kind: 'ranges', path: $('ranges-path').value.trim(), data: rangesForFile(S.ranges) });
  if (r) status(`saved ${r.saved}`);
});
$('load-ranges').onclick = () => guarded(async () => {
  const r = await api('GET', q('/api/load', { kind: 'ranges', path: $('ranges-path').value.trim() }));
  adoptRanges(r.ranges);
});
function adoptRanges(list) {
  S.ranges = [];
  for (const x of list) {
    const { first, last } = rangeFrames(x.start, x.end);
    if (last >= first) S.ranges.push({ first, last, label: x.label });
  }
  renderRanges();
  drawTimeline();
}

function renderCuts() {
  const ul = $('cuts');
  ul.innerHTML = '';
  if (!S.tracks || !S.tracks.segments.length) {
    ul.innerHTML = '<li class="hint">No motion segments found (is the figure ever at rest?).</li>';
    return;
  }
  S.tracks.segments.forEach((s, i) => {
    const li = document.createElement('li');
    li.dataset.cut = String(i);
    li.innerHTML = `frames ${s.first}–${s.last} (${fmt(s.end - s.start)} s) <button>use</button>`;
    li.querySelector('button').onclick = () => {
      S.markStart = s.first; S.markEnd = s.last;
      showFrame(s.first);
      for (const t of document.querySelectorAll('.tab')) if (t.dataset.tab === 'label') t.click();
      $('label-input').focus();
    };
    ul.appendChild(li);
  });
}

// ---- train, classify, correct ------------------------------------------------------------

function userLabel(d) {
  // The label of the user's ranges over most of the decision's frames.
  const count = {};
  for (const r of S.ranges) {
    const o = Math.min(r.last, d.last) - Math.max(r.first, d.first) + 1;
    if (o > 0) count[r.label] = (count[r.label] || 0) + o;
  }
  let best = null, bestN = 0;
  for (const [l, c] of Object.entries(count)) if (c > bestN) { best = l; bestN = c; }
  return bestN * 2 > d.last - d.first + 1 ? best : null;
}

$('train').onclick = () => guarded(async () => {
  if (!S.ranges.length) throw new Error('label some ranges first (tab 2)');
  const r = await postAsking('/api/train', { model: $('model-path').value.trim(), profile: currentProfile(), ranges: rangesForFile(S.ranges) });
  if (r) watchJob();
});
$('classify').onclick = () => guarded(async () => {
  await api('POST', '/api/classify', { model: $('model-path').value.trim(), profile: currentProfile() });
  watchJob();
});
$('learn').onclick = () => guarded(async () => {
  const corrections = Object.entries(S.corrections).map(([i, label]) =>
    Object.assign(rangeTimes(S.decisions[+i]), { label }));
  if (!corrections.length) throw new Error('no corrections: pick the right label of a wrong decision first');
  corrections.sort((a, b) => a.start - b.start);
  const model = $('model-path').value.trim();
  if (!confirm(`Learn ${corrections.length} correction(s) into ${model}? The model file is updated.`)) return;
  await api('POST', '/api/learn', { model, profile: currentProfile(), corrections });
  watchJob();
});

function renderDecisions() {
  const tb = $('decisions').querySelector('tbody');
  tb.innerHTML = '';
  S.decisions.forEach((d, i) => {
    const mine = userLabel(d);
    const tr = document.createElement('tr');
    tr.dataset.decision = String(i);
    if (mine && mine !== d.label) tr.classList.add('disagree');
    tr.innerHTML = `<td><a href="#">${d.first}–${d.last}</a></td><td class="ipca">${d.label}${d.unknown ? ' (unknown)' : ''}</td>` +
      `<td>${d.margin.toFixed(2)}</td><td class="mine">${mine || ''}</td><td><input class="fix" list="label-list" size="8" placeholder="(right)"></td>`;
    // Pick a known label, or type a new one: a behaviour ipca does not know yet is taught so.
    const fix = tr.querySelector('.fix');
    fix.value = S.corrections[i] || '';
    fix.onchange = () => {
      const v = fix.value.trim();
      if (v.includes(',')) { showError("a label may not contain ','"); fix.value = ''; return; }
      if (v && v !== d.label) S.corrections[i] = v; else delete S.corrections[i];
      $('learn').disabled = !Object.keys(S.corrections).length;
      drawTimeline();
    };
    tr.querySelector('a').onclick = (e) => { e.preventDefault(); showFrame(d.first); };
    tb.appendChild(tr);
  });
  $('learn').disabled = !Object.keys(S.corrections).length;
  const agree = S.decisions.filter((d) => userLabel(d) === d.label).length;
  const judged = S.decisions.filter((d) => userLabel(d)).length;
  $('learn-info').textContent = judged ? `${agree} of ${judged} decisions agree with your labels` : '';
}

async function refreshModel() {
  const path = $('model-path').value.trim();
  if (!path) return;
  try {
    const r = await api('GET', q('/api/model', { path }));
    S.modelClasses = r.classes.map((c) => c.label);
    $('model-info').textContent = `${r.path}: ` + r.classes.map((c) => `${c.label} (${c.n})`).join(', ');
  } catch (e) {
    if (e.status !== 404) throw e;
    $('model-info').textContent = '';
  }
  renderRanges();
}

// ---- jobs and state ----------------------------------------------------------------------

function renderJob(j) {
  const el = $('job');
  el.classList.toggle('failed', j.state === 'failed');
  $('job-stop').hidden = j.state !== 'running' || j.kind === 'open';
  if (!j.kind) { $('job-text').textContent = ''; return; }
  const pct = j.progress >= 0 ? ` ${Math.round(100 * j.progress)}%` : '';
  $('job-text').textContent = j.state === 'running'
    ? `${j.kind}: running${pct} (${j.elapsed.toFixed(0)} s)…`
    : `${j.kind}: ${j.state === 'done' ? '' : 'FAILED: '}${j.message}`;
  document.body.dataset.job = `${j.kind}:${j.state}:${j.id}`;
}
$('job-stop').onclick = () => guarded(() => api('POST', '/api/stop', {}));

async function watchJob() {
  if (S.watching) return;
  S.watching = true;
  try {
    for (;;) {
      const st = await api('GET', '/api/state');
      S.server = st;
      renderJob(st.job);
      if (st.job.state !== 'running') {
        await jobEnded(st);
        break;
      }
      await new Promise((r) => setTimeout(r, 300));
    }
  } finally { S.watching = false; }
}

async function jobEnded(st) {
  const j = st.job;
  if (j.id === S.jobId) return;
  S.jobId = j.id;
  if (j.state === 'failed') { showError(`${j.kind} failed: ${j.message}`); }
  if (j.kind === 'open') await adoptVideo(st);
  if (j.state !== 'done') return;
  if (j.kind === 'track') await afterTrack();
  if (j.kind === 'train') { await refreshModel(); status(j.message); }
  if (j.kind === 'classify' || j.kind === 'learn') {
    S.decisions = st.decisions || [];
    S.corrections = {};
    if (j.kind === 'learn') await refreshModel();
    renderDecisions();
    drawTimeline();
    status(j.message);
  }
}

function stem(p) { const b = p.split('/').pop(); const i = b.lastIndexOf('.'); return i > 0 ? b.slice(0, i) : b; }

async function adoptVideo(st) {
  // The frame times come only when asked for (a long video has many).
  if (st.video.ready && !st.video.times) st = await api('GET', q('/api/state', { times: 1 }));
  const v = st.video;
  $('video-name').textContent = v.display || '(no video)';
  const err = $('video-error');
  if (!v.ready) {
    if (st.camera && !v.error) { status('camera: record a take'); return; }
    err.hidden = !v.error;
    err.textContent = v.error ? `The video cannot be shown:\n${v.error}` : '';
    document.body.dataset.ready = v.error ? 'error' : '0';
    status(v.error ? 'no video' : 'reading the video…');
    return;
  }
  err.hidden = true;
  liveView(false);
  S.generation = v.generation;
  S.times = v.times; S.width = v.width; S.height = v.height; S.fps = v.fps;
  $('scrub').max = String(N() - 1);
  const video = $('video');
  video.width = v.width; video.height = v.height;
  fitStage();
  if (!video.canPlayType(v.type))
    showError(`This browser cannot play ${v.type}: frames are still shown one by one; restart ` +
              `mimic studio with --codec ${v.type === 'video/mp4' ? 'vp8' : 'h264'} to play the video.`);
  video.src = q('/api/video', { g: v.generation });
  const s = stem(v.path);
  if (!$('profile-path').value) $('profile-path').value = st.files.profile || `${s}.profile.yaml`;
  if (!$('ranges-path').value) $('ranges-path').value = st.files.ranges || `${s}.ranges.csv`;
  if (!$('model-path').value) $('model-path').value = st.files.model || `${s}.mimic`;
  status(`${N()} frames, ${v.width}×${v.height}${v.fps ? `, ${+v.fps.toFixed(3)} fps` : ''}`);
  document.body.dataset.ready = '1';
  showFrame(0);
}

// ---- a camera (--camera): live picture, record a take, then work on it -----------------

let liveTimer = 0;
function liveView(on) {
  clearInterval(liveTimer);
  if (!on) return;
  liveTimer = setInterval(() => {
    const img = new Image();
    img.onload = () => {
      const c = $('canvas');
      if (c.width !== img.width) { c.width = img.width; c.height = img.height; }
      c.getContext('2d').drawImage(img, 0, 0);
      document.body.dataset.live = '1';
    };
    img.src = q('/api/live', { t: Date.now() });
  }, 150);
}
function renderCamera(cam) {
  $('camera-bar').hidden = !cam;
  if (!cam) return;
  $('camera-name').textContent = `camera ${cam.device}`;
  $('record').disabled = cam.recording;
  $('record-stop').disabled = !cam.recording;
  $('camera-info').textContent = cam.error ? cam.error : cam.recording ? `recording ${cam.seconds.toFixed(0)} s` : '';
  if (!$('take-path').value) $('take-path').value = `take-${new Date().toISOString().slice(0, 19).replace(/[-:T]/g, '')}.mp4`;
}
let cameraTimer = 0;
function watchCamera() {
  clearInterval(cameraTimer);
  cameraTimer = setInterval(async () => {
    try { renderCamera((await api('GET', '/api/state')).camera); } catch (_) { /* shown elsewhere */ }
  }, 1000);
}
$('record').onclick = () => guarded(async () => {
  const r = await postAsking('/api/record', { path: $('take-path').value.trim() });
  if (!r) return;
  S.times = []; S.suggestion = null; S.named = {}; S.tracks = null; S.decisions = [];
  liveView(true);
  status(`recording ${r.recording}`);
});
$('record-stop').onclick = () => guarded(async () => {
  const r = await api('POST', '/api/record/stop', {});
  liveView(false);
  $('take-path').value = '';
  status(`recorded ${r.recorded}: reading it…`);
  watchJob();
});

async function start() {
  if (!S.token) { showError('This page needs the URL mimic studio printed (it carries the token).'); return; }
  const st = await api('GET', '/api/state');
  S.server = st;
  S.layout = st.layout;
  renderLayout();
  renderJob(st.job);
  renderCamera(st.camera);
  if (st.camera) { watchCamera(); if (!st.video.ready && st.job.state !== 'running') liveView(true); }
  if (st.job.state === 'running') watchJob();
  else { S.jobId = st.job.id; await adoptVideo(st); }
  // Files named on the command line are loaded when they exist.
  if (st.files.profile) api('GET', q('/api/load', { kind: 'profile', path: st.files.profile })).then((r) => adoptProfile(r.profile), () => {});
  if (st.files.ranges) api('GET', q('/api/load', { kind: 'ranges', path: st.files.ranges })).then((r) => { const go = () => (N() ? adoptRanges(r.ranges) : setTimeout(go, 200)); go(); }, () => {});
  refreshModel().catch(() => {});
}

$('open-video').onclick = () => guarded(async () => {
  await api('POST', '/api/open', { path: $('open-path').value.trim() });
  S.times = []; S.suggestion = null; S.named = {}; S.tracks = null; S.decisions = []; S.ranges = [];
  $('video-name').textContent = $('open-path').value.trim();
  document.body.dataset.ready = '0';
  watchJob();
});
$('error-close').onclick = clearError;
// The frame as large as the viewer allows (small videos are scaled up), at most 62% of the
// window's height.
function fitStage() {
  const room = $('viewer').clientWidth, tall = window.innerHeight * 0.62;
  const w = Math.max(160, Math.min(room, tall * (S.width / S.height)));
  $('video').style.width = `${Math.floor(w)}px`;
}
window.addEventListener('resize', () => { fitStage(); drawTimeline(); });
start().catch(showError);
