// The motion viewer's page script (jaxstyle/viewer.py inlines it with the motions). Canvas 2D, no libraries.
// The framing follows jaxstyle/framing.py: positions arrive in body heights, floor at 0; a camera per panel looks
// at a target that follows the root (the smoothed track written by Python) from AZIMUTH and ELEVATION, at the
// distance where the body fills FILL of the panel. URL hash: #frame=N&paused&layout=overlay&azimuth=A
// &elevation=E&zoom=Z&speed=S opens a given frame and view.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("motions").textContent);
  const F = DATA.framing;
  const NEAR = 0.05;  // body heights in front of the eye; nearer parts of a line are cut off
  const canvas = document.getElementById("view");
  const ctx = canvas.getContext("2d");
  const $ = (id) => document.getElementById(id);

  window.addEventListener("error", (e) => { $("error").textContent = "error: " + e.message; });

  function int16s(text) {  // base64 of little-endian int16
    const chars = atob(text), bytes = new Uint8Array(chars.length);
    for (let i = 0; i < chars.length; i++) bytes[i] = chars.charCodeAt(i);
    return new Int16Array(bytes.buffer);
  }

  function rgb(c) { return "rgb(" + c.join(",") + ")"; }

  const clips = DATA.clips.map((c, i) => {
    const raw = int16s(c.positions), track = int16s(c.track);
    const pos = new Float32Array(raw.length), tr = new Float32Array(track.length);
    for (let k = 0; k < raw.length; k++) pos[k] = raw[k] * c.quantum;
    for (let k = 0; k < track.length; k++) tr[k] = track[k] * c.quantum;
    let contact = null;
    if (c.contacts) {
      contact = new Uint8Array(c.frames * c.joints);
      for (const [joint, start, stop] of c.contacts) {
        for (let f = start; f < stop; f++) contact[f * c.joints + joint] = 1;
      }
    }
    const shades = DATA.shades[i % DATA.shades.length].map(rgb);
    return { ...c, pos, track: tr, contact, shades };
  });

  // The timeline runs at the highest frame rate; each clip shows its frame nearest in time (held at its end).
  const fps = Math.max(...clips.map((c) => c.fps));
  const total = Math.max(...clips.map((c) => Math.round((c.frames - 1) / c.fps * fps))) + 1;
  const frameOf = (c, k) => Math.min(c.frames - 1, Math.round(k * c.fps / fps));

  const state = { frame: 0, time: 0, playing: true, speed: 1, layout: clips.length > 1 ? "side" : "overlay",
                  follow: true, azimuth: F.azimuth, elevation: F.elevation, zoom: 1 };
  readHash();

  function readHash() {
    for (const part of location.hash.replace(/^#/, "").split("&")) {
      const [key, value] = part.split("=");
      const number = parseFloat(value);
      if (key === "paused") state.playing = false;
      else if (key === "layout" && (value === "side" || value === "overlay")) state.layout = value;
      else if (!isFinite(number)) continue;
      else if (key === "frame") state.frame = Math.max(0, Math.min(total - 1, Math.round(number)));
      else if (key === "azimuth") state.azimuth = number;
      else if (key === "elevation") state.elevation = clampElevation(number);
      else if (key === "zoom") state.zoom = number > 0 ? number : 1;
      else if (key === "speed" && number > 0) state.speed = number;
    }
    state.time = state.frame / fps;
  }

  function clampElevation(e) { return Math.max(-5, Math.min(85, e)); }

  // -- the scene of a panel: its clips, its camera target and the room their bodies take --------------------
  function trackAt(c, f) { return [c.track[2 * f], c.track[2 * f + 1]]; }

  function wholePath(group) {
    let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
    for (const c of group) {
      for (let f = 0; f < c.frames; f++) {
        const t = trackAt(c, f);
        lo = [Math.min(lo[0], t[0]), Math.min(lo[1], t[1])];
        hi = [Math.max(hi[0], t[0]), Math.max(hi[1], t[1])];
      }
    }
    return { centre: [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2], half: Math.hypot(hi[0] - lo[0], hi[1] - lo[1]) / 2 };
  }

  function spread(group) {  // how far a clip's target gets from the group's mean target over the timeline
    let most = 0;
    for (let k = 0; k < total; k++) {
      const m = meanTarget(group, k);
      for (const c of group) {
        const t = trackAt(c, frameOf(c, k));
        most = Math.max(most, Math.hypot(t[0] - m[0], t[1] - m[1]));
      }
    }
    return most;
  }

  function meanTarget(group, k) {
    let x = 0, z = 0;
    for (const c of group) { const t = trackAt(c, frameOf(c, k)); x += t[0]; z += t[1]; }
    return [x / group.length, z / group.length];
  }

  function makeScene(group) {
    const top = Math.max(...group.map((c) => c.top));
    const halfWidth = Math.max(...group.map((c) => c.halfWidth));
    return { group, top, halfWidth, spread: group.length > 1 ? spread(group) : 0, path: wholePath(group) };
  }

  const scenes = { side: clips.map((c) => makeScene([c])), overlay: [makeScene(clips)] };

  // -- camera ----------------------------------------------------------------------------------------------
  function camera(target, dist, box) {
    const a = state.azimuth * Math.PI / 180, e = state.elevation * Math.PI / 180;
    const back = [Math.sin(a) * Math.cos(e), Math.sin(e), Math.cos(a) * Math.cos(e)];
    const fwd = back.map((v) => -v);
    const rl = Math.hypot(fwd[2], fwd[0]) || 1;
    const right = [-fwd[2] / rl, 0, fwd[0] / rl];
    const up = [right[1] * fwd[2] - right[2] * fwd[1], right[2] * fwd[0] - right[0] * fwd[2],
                right[0] * fwd[1] - right[1] * fwd[0]];
    const eye = target.map((v, i) => v + dist * back[i]);
    const focal = (box.h / 2) / Math.tan(F.fov * Math.PI / 360);
    return { eye, right, up, fwd, focal, cx: box.x + box.w / 2, cy: box.y + box.h / 2 };
  }

  function toView(cam, p) {
    const d = [p[0] - cam.eye[0], p[1] - cam.eye[1], p[2] - cam.eye[2]];
    const dot = (v) => v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
    return [dot(cam.right), dot(cam.up), dot(cam.fwd)];
  }

  function toScreen(cam, v) { return [cam.cx + cam.focal * v[0] / v[2], cam.cy - cam.focal * v[1] / v[2]]; }

  function segment(cam, a, b) {  // adds the part of the 3-D segment a-b in front of the camera to the path
    let va = toView(cam, a), vb = toView(cam, b);
    if (va[2] < NEAR && vb[2] < NEAR) return;
    if (va[2] < NEAR || vb[2] < NEAR) {
      const s = (NEAR - va[2]) / (vb[2] - va[2]);
      const cut = va.map((v, i) => v + s * (vb[i] - v));
      if (va[2] < NEAR) va = cut; else vb = cut;
    }
    const sa = toScreen(cam, va), sb = toScreen(cam, vb);
    ctx.moveTo(sa[0], sa[1]);
    ctx.lineTo(sb[0], sb[1]);
  }

  function joint(c, f, j) { const o = (f * c.joints + j) * 3; return [c.pos[o], c.pos[o + 1], c.pos[o + 2]]; }

  // -- drawing -----------------------------------------------------------------------------------------------
  function drawScene(scene, box, k) {
    const frames = scene.group.map((c) => frameOf(c, k));
    let centre, halfWidth = scene.halfWidth;
    if (state.follow) {
      centre = meanTarget(scene.group, k);
      halfWidth += scene.spread;
    } else {
      centre = scene.path.centre;
      halfWidth += scene.path.half;
    }
    const tan = Math.tan(F.fov * Math.PI / 360);
    const dist = state.zoom * Math.max(scene.top / (2 * F.fill * tan),  // framing.distance, times the zoom
                                       halfWidth / (F.width_fill * tan * box.w / box.h));
    const cam = camera([centre[0], scene.top / 2, centre[1]], dist, box);
    ctx.save();
    ctx.beginPath();
    ctx.rect(box.x, box.y, box.w, box.h);
    ctx.clip();
    ctx.fillStyle = rgb(F.background);
    ctx.fillRect(box.x, box.y, box.w, box.h);
    const radius = Math.min(Math.max(F.grid_radius, halfWidth), 0.6 * dist);  // framing.grid_radius
    drawGrid(cam, centre, radius);
    scene.group.forEach((c, i) => drawPath(cam, c, frames[i], centre, radius));
    drawBodies(cam, scene.group, frames);
    drawLabels(scene.group, frames, box);
    ctx.restore();
  }

  function drawGrid(cam, centre, radius) {
    const cell = F.grid, count = Math.floor(2 * radius / cell) + 1;
    ctx.beginPath();
    for (const [along, across] of [[0, 1], [1, 0]]) {
      const first = Math.ceil((centre[along] - radius) / cell);
      for (let i = 0; i < count; i++) {
        const at = (first + i) * cell, a = [0, 0, 0], b = [0, 0, 0];
        a[2 * along] = b[2 * along] = at;
        a[2 * across] = centre[across] - radius;
        b[2 * across] = centre[across] + radius;
        segment(cam, a, b);
      }
    }
    ctx.strokeStyle = rgb(F.grid_colour);
    ctx.lineWidth = 1;
    ctx.stroke();
  }

  function drawPath(cam, c, f, centre, radius) {  // the root's path on the grid's square; the part walked darker
    const inside = (p) => Math.abs(p[0] - centre[0]) <= radius && Math.abs(p[2] - centre[1]) <= radius;
    for (const [to, width, alpha] of [[c.frames - 1, 1, 0.45], [f, 2, 1]]) {
      ctx.beginPath();
      for (let g = 0; g < to; g++) {
        const a = joint(c, g, 0), b = joint(c, g + 1, 0);
        if (inside(a) && inside(b)) segment(cam, [a[0], 0, a[2]], [b[0], 0, b[2]]);
      }
      ctx.globalAlpha = alpha;
      ctx.strokeStyle = rgb(F.path_colour);
      ctx.lineWidth = width;
      ctx.stroke();
    }
    ctx.globalAlpha = 1;
  }

  function drawBodies(cam, group, frames) {
    const bones = [];
    group.forEach((c, i) => {
      for (let j = 1; j < c.joints; j++) {
        const p = c.parents[j];
        if (p < 0) continue;
        const a = joint(c, frames[i], p), b = joint(c, frames[i], j);
        const depth = toView(cam, a)[2] + toView(cam, b)[2];
        bones.push({ depth, a, b, colour: c.shades[c.sides[j]] });
      }
    });
    bones.sort((x, y) => y.depth - x.depth);
    ctx.lineCap = "round";
    for (const bone of bones) {
      ctx.beginPath();
      segment(cam, bone.a, bone.b);
      ctx.strokeStyle = bone.colour;
      ctx.lineWidth = Math.max(1.5, Math.min(8, 0.015 * cam.focal / Math.max(bone.depth / 2, NEAR)));
      ctx.stroke();
    }
    group.forEach((c, i) => drawJoints(cam, c, frames[i]));
  }

  function drawJoints(cam, c, f) {
    const dot = (p, radius, colour) => {
      const v = toView(cam, p);
      if (v[2] < NEAR) return;
      const s = toScreen(cam, v);
      ctx.beginPath();
      ctx.arc(s[0], s[1], radius, 0, 2 * Math.PI);
      ctx.fillStyle = colour;
      ctx.fill();
    };
    dot(joint(c, f, c.head), Math.max(3, 0.025 * cam.focal / toView(cam, joint(c, f, c.head))[2]), c.shades[0]);
    if (!c.contact) return;
    for (let j = 0; j < c.joints; j++) {
      if (c.contact[f * c.joints + j]) dot(joint(c, f, j), 5, rgb(F.contact_colour));
    }
  }

  function drawLabels(group, frames, box) {
    ctx.font = "13px sans-serif";
    ctx.textBaseline = "top";
    group.forEach((c, i) => {
      const y = box.y + 8 + 18 * i;
      let x = box.x + 10;
      if (group.length > 1) {
        ctx.fillStyle = c.shades[0];
        ctx.fillRect(x, y + 2, 10, 10);
        x += 16;
      }
      ctx.fillStyle = rgb(F.text_colour);
      ctx.fillText(c.name + "   frame " + frames[i] + " / " + (c.frames - 1) +
                   (c.contact ? "" : "   (no foot contacts: skeleton not mapped)"), x, y);
    });
  }

  function panels() {  // side by side: up to three columns, then rows
    const w = canvas.width, h = canvas.height;
    if (state.layout === "overlay") return [{ x: 0, y: 0, w, h }];
    const n = clips.length, cols = Math.min(n, 3), rows = Math.ceil(n / cols);
    return clips.map((c, i) => ({ x: (i % cols) * w / cols, y: Math.floor(i / cols) * h / rows,
                                  w: w / cols, h: h / rows }));
  }

  function draw() {
    const boxes = panels();
    ctx.fillStyle = rgb(F.background);
    ctx.fillRect(0, 0, canvas.width, canvas.height);  // a last row's empty cells too
    scenes[state.layout].forEach((scene, i) => drawScene(scene, boxes[i], state.frame));
    $("frame").value = state.frame;
    $("status").dataset.frame = String(state.frame);  // the frame on the canvas, for a test or a script
    $("clock").textContent = "frame " + state.frame + " / " + (total - 1) + "   " +
                             (state.frame / fps).toFixed(2) + " s";
    $("play").textContent = state.playing ? "pause" : "play";
    $("layout").textContent = state.layout === "side" ? "overlay" : "side by side";
  }

  // -- controls ----------------------------------------------------------------------------------------------
  function resize() {
    canvas.width = Math.max(1, canvas.clientWidth);
    canvas.height = Math.max(1, canvas.clientHeight);
    draw();
  }

  function setFrame(k) {
    state.frame = ((k % total) + total) % total;
    state.time = state.frame / fps;
    draw();
  }

  let last = null;
  function tick(now) {
    if (state.playing && last !== null) {
      state.time = (state.time + (now - last) / 1000 * state.speed) % (total / fps);
      const k = Math.floor(state.time * fps);
      if (k !== state.frame) { state.frame = k; draw(); }
    }
    last = now;
    requestAnimationFrame(tick);
  }

  $("frame").max = total - 1;
  $("speed").value = String(state.speed);
  $("follow").checked = state.follow;
  $("play").onclick = () => { state.playing = !state.playing; draw(); };
  $("frame").oninput = (e) => { state.playing = false; setFrame(parseInt(e.target.value, 10)); };
  $("speed").onchange = (e) => { state.speed = parseFloat(e.target.value); };
  $("layout").onclick = () => { state.layout = state.layout === "side" ? "overlay" : "side"; draw(); };
  $("follow").onchange = (e) => { state.follow = e.target.checked; draw(); };
  $("reset").onclick = () => { state.azimuth = F.azimuth; state.elevation = F.elevation; state.zoom = 1; draw(); };
  let drag = null;
  canvas.onpointerdown = (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); };
  canvas.onpointerup = () => { drag = null; };
  canvas.onpointermove = (e) => {
    if (!drag) return;
    state.azimuth -= 0.4 * (e.clientX - drag[0]);
    state.elevation = clampElevation(state.elevation + 0.3 * (e.clientY - drag[1]));
    drag = [e.clientX, e.clientY];
    draw();
  };
  canvas.onwheel = (e) => {
    e.preventDefault();
    state.zoom = Math.max(0.2, Math.min(20, state.zoom * Math.exp(0.001 * e.deltaY)));
    draw();
  };
  window.onkeydown = (e) => {
    if (e.target.tagName === "SELECT") return;
    if (e.key === " ") { e.preventDefault(); state.playing = !state.playing; draw(); }
    else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      e.preventDefault();
      state.playing = false;
      setFrame(state.frame + (e.key === "ArrowRight" ? 1 : -1));
    }
  };
  window.onresize = resize;
  resize();
  $("status").dataset.drawnMs = performance.now().toFixed(1);  // when the first frame was on the canvas
  requestAnimationFrame(tick);
})();
