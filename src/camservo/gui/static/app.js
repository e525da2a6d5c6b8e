// camservo GUI: the API client, the live view and its overlay, teleop and the stop.
// Plain JavaScript, no build step, nothing fetched from elsewhere.
"use strict";

const CS = (window.CS = {
  token: null,
  client: null,
  imageWh: [640, 480],
  state: null,
  view: { frames: 0, fps: 0 }, // frames of the live view this page received
  saved: { geofence: null, path: null, robotPaths: {} }, // robotPaths: by robot name
  robots: [], // name, model, key of each robot (several: robots.js)
  editing: null, // set by draw.js while a shape is edited
  onState: [], // callbacks with each new state
  overlayHooks: [], // more to draw on the overlay: f(svg, state)
});
window.camservoView = CS.view; // read by the browser tests and the viewer benchmark

(function auth() {
  const params = new URLSearchParams(location.search);
  CS.token = params.get("token") || sessionStorage.getItem("camservo-token");
  if (CS.token) sessionStorage.setItem("camservo-token", CS.token);
  if (params.has("token")) history.replaceState(null, "", location.pathname);
  CS.client = sessionStorage.getItem("camservo-client");
  if (!CS.client) {
    const bytes = crypto.getRandomValues(new Uint8Array(8));
    CS.client = Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
    sessionStorage.setItem("camservo-client", CS.client);
  }
})();

CS.headers = function (extra) {
  const h = { "X-Camservo-Client": CS.client, ...(extra || {}) };
  if (CS.token) h.Authorization = "Bearer " + CS.token;
  return h;
};

// JSON in, JSON out; a refusal becomes an Error carrying the server's one-line message.
CS.api = async function (method, url, body) {
  const init = { method, headers: CS.headers(body !== undefined ? { "Content-Type": "application/json" } : {}) };
  if (body !== undefined) init.body = JSON.stringify(body);
  const res = await fetch(url, init);
  const text = await res.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (e) { data = { error: text }; }
  if (!res.ok) {
    const err = new Error((data && data.error) || text || res.statusText);
    err.status = res.status;
    throw err;
  }
  return data;
};

CS.say = function (text, kind) {
  const el = document.getElementById("message");
  el.textContent = text;
  el.className = "message " + (kind || "");
};

CS.svg = function (parent, tag, attrs) {
  const el = document.createElementNS("http://www.w3.org/2000/svg", tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  parent.appendChild(el);
  return el;
};

// Mouse position on an element as image pixels of a picture of size wh.
CS.toImage = function (el, ev, wh) {
  const r = el.getBoundingClientRect();
  return [((ev.clientX - r.left) * wh[0]) / r.width, ((ev.clientY - r.top) * wh[1]) / r.height];
};

// ---------------------------------------------------------------- live view (MJPEG)

function indexOfCrlfCrlf(buf, from) {
  for (let i = from; i + 3 < buf.length; i++) {
    if (buf[i] === 13 && buf[i + 1] === 10 && buf[i + 2] === 13 && buf[i + 3] === 10) return i;
  }
  return -1;
}

async function liveView() {
  const canvas = document.getElementById("live");
  const ctx = canvas.getContext("2d");
  let decoding = false;
  let pending = null;
  let counted = [];
  const show = (jpeg) => {
    counted.push(performance.now());
    CS.view.frames += 1;
    if (decoding) { pending = jpeg; return; } // a slow page skips frames, never queues them
    decoding = true;
    createImageBitmap(new Blob([jpeg], { type: "image/jpeg" })).then((bmp) => {
      if (canvas.width !== bmp.width || canvas.height !== bmp.height) {
        canvas.width = bmp.width;
        canvas.height = bmp.height;
      }
      ctx.drawImage(bmp, 0, 0);
      bmp.close();
    }).catch(() => {}).finally(() => {
      decoding = false;
      if (pending) { const next = pending; pending = null; show(next); CS.view.frames -= 1; counted.pop(); }
    });
  };
  setInterval(() => {
    const now = performance.now();
    counted = counted.filter((t) => t > now - 2000);
    CS.view.fps = counted.length / 2;
  }, 500);
  for (;;) {
    try {
      const res = await fetch("/api/stream.mjpg", { headers: CS.headers() });
      if (!res.ok) throw new Error("live view: " + res.status + " " + (await res.text()));
      const reader = res.body.getReader();
      let buf = new Uint8Array(0);
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        const merged = new Uint8Array(buf.length + value.length);
        merged.set(buf);
        merged.set(value, buf.length);
        buf = merged;
        for (;;) {
          const end = indexOfCrlfCrlf(buf, 0);
          if (end < 0) break;
          const header = new TextDecoder().decode(buf.subarray(0, end));
          const m = /Content-Length:\s*(\d+)/i.exec(header);
          if (!m) { buf = buf.subarray(end + 4); continue; }
          const start = end + 4, len = Number(m[1]);
          if (buf.length < start + len) break;
          show(buf.slice(start, start + len));
          buf = buf.subarray(start + len);
        }
      }
    } catch (e) {
      CS.say(String(e.message || e), "error");
    }
    await new Promise((r) => setTimeout(r, 1000));
  }
}

// ---------------------------------------------------------------- overlay

CS.drawOverlay = function () {
  const svg = document.getElementById("overlay");
  const [w, h] = CS.imageWh;
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  svg.replaceChildren();
  svg.style.fontSize = Math.max(5, w / 64) + "px";
  const s = CS.state;
  const pts = (p) => p.map((q) => q.join(",")).join(" ");
  if (CS.saved.geofence && !(CS.editing && CS.editing.shape === "geofence")) {
    CS.svg(svg, "polygon", { class: "fence", points: pts(CS.saved.geofence.polygon_px) });
  }
  if (CS.saved.path && !(CS.editing && CS.editing.shape === "path")) {
    CS.svg(svg, "polyline", { class: "path", points: pts(CS.saved.path.corners_px) });
  }
  if (s && s.pose) {
    const [u1, v1, u2, v2] = s.pose.box_xyxy_px;
    CS.svg(svg, "rect", { class: "box", id: "robot-box", x: u1, y: v1, width: u2 - u1, height: v2 - v1 });
    if (s.pose.phi_rad !== undefined) {
      const u = s.pose.u_px, v = s.pose.v_px, len = Math.max(u2 - u1, v2 - v1);
      const a = s.pose.phi_rad; // counter-clockwise on screen from +u, v down
      CS.svg(svg, "line", { class: "arrow", x1: u, y1: v, x2: u + len * Math.cos(a), y2: v - len * Math.sin(a) });
      const t = CS.svg(svg, "text", { x: u2 + 3, y: v1 + 10 });
      t.textContent = "conf " + s.pose.heading_confidence.toFixed(2);
    }
  }
  if (s && s.target_px) {
    CS.svg(svg, "circle", { class: "target", cx: s.target_px[0], cy: s.target_px[1], r: Math.max(4, w / 60) });
  }
  if (s) {
    const t = CS.svg(svg, "text", { x: 4, y: h - 6 });
    t.textContent = s.mode + (s.reason ? ": " + s.reason : "");
  }
  for (const f of CS.overlayHooks) f(svg, s);
  if (CS.editing) CS.editing.draw(svg);
};

function fmt(x, digits, unit) {
  return x === null || x === undefined ? "-" : x.toFixed(digits) + (unit || "");
}

async function pollState() {
  for (;;) {
    try {
      const s = await CS.api("GET", "/api/state");
      CS.state = s;
      if (s.image_wh) CS.imageWh = s.image_wh;
      document.getElementById("deployment").textContent = s.deployment;
      document.getElementById("stats").textContent =
        `camera ${fmt(s.camera_fps, 1)} fps | view ${fmt(CS.view.fps, 1)} fps | loop ` +
        `${fmt(s.loop_hz, 1)} Hz | latency ${fmt(s.latency_ms, 0, " ms")} | ` +
        `v ${fmt(s.command.v_mps, 2)} m/s w ${fmt(s.command.omega_radps, 2)} rad/s`;
      document.getElementById("control").textContent =
        s.control === "other" ? "another client has control" : s.control === "you" ? "you have control" : "";
      document.getElementById("viewinfo").textContent =
        `mode ${s.mode}` + (s.target_px ? ` | target corner (${s.target_px.map((x) => x.toFixed(0)).join(", ")})` : "") +
        (s.pose ? ` | heading confidence ${fmt(s.pose.heading_confidence, 2)}` : "") +
        (s.camera_error ? ` | camera: ${s.camera_error}` : "");
      CS.drawOverlay();
      for (const f of CS.onState) f(s);
    } catch (e) {
      CS.say(String(e.message || e), "error");
      if (e.status === 401) await new Promise((r) => setTimeout(r, 2000));
    }
    await new Promise((r) => setTimeout(r, 100));
  }
}

CS.loadSaved = async function () {
  const [g, p, r] = await Promise.all(
    ["/api/geofence", "/api/path", "/api/robots"].map((url) => CS.api("GET", url))
  );
  CS.saved.geofence = g.geofence;
  CS.saved.path = p.path;
  CS.robots = r.robots;
  CS.saved.robotPaths = Object.fromEntries(r.robots.map((x) => [x.name, x.path]));
  for (const f of CS.onRobots || []) f(CS.robots);
  CS.drawOverlay();
};

// ---------------------------------------------------------------- stop and teleop

CS.stop = async function () {
  keys.clear();
  try {
    await CS.api("POST", "/api/stop");
    CS.say("stopped: zero velocity sent", "ok");
  } catch (e) {
    CS.say("stop: " + e.message, "error");
  }
};

const keys = new Map(); // held direction -> [v, w] in -1..1
const KEYMAP = { ArrowUp: [1, 0], ArrowDown: [-1, 0], ArrowLeft: [0, 1], ArrowRight: [0, -1] };
let teleopTimer = null;

function teleopCommand() {
  const t = CS.state ? CS.state.teleop : { max_v_mps: 0.3, max_omega_radps: 1.0 };
  const speed = Number(document.getElementById("speed").value);
  let v = 0, w = 0;
  for (const [dv, dw] of keys.values()) { v += dv; w += dw; }
  v = Math.max(-1, Math.min(1, v)) * speed * t.max_v_mps;
  w = Math.max(-1, Math.min(1, w)) * speed * t.max_omega_radps;
  return { v_mps: v, omega_radps: w };
}

async function sendTeleop() {
  try {
    await CS.api("POST", "/api/teleop", teleopCommand());
  } catch (e) {
    CS.say("teleop: " + e.message, "error");
  }
}

// Held keys are re-sent every 100 ms; the server stops the robot when they stop coming.
function teleopChanged() {
  document.querySelectorAll(".pad .key").forEach((b) => b.classList.toggle("held", keys.has(b)));
  if (keys.size && !teleopTimer) teleopTimer = setInterval(sendTeleop, 100);
  if (!keys.size && teleopTimer) { clearInterval(teleopTimer); teleopTimer = null; }
  sendTeleop();
}

function releaseAll() {
  if (keys.size) { keys.clear(); teleopChanged(); }
}

function typing(ev) {
  const t = ev.target;
  return t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA");
}

document.addEventListener("keydown", (ev) => {
  if (ev.key === "Escape") { ev.preventDefault(); CS.stop(); return; }
  if (KEYMAP[ev.key] && !typing(ev)) {
    ev.preventDefault();
    if (!keys.has(ev.key)) { keys.set(ev.key, KEYMAP[ev.key]); teleopChanged(); }
  }
});
document.addEventListener("keyup", (ev) => {
  if (keys.has(ev.key)) { keys.delete(ev.key); teleopChanged(); }
});
window.addEventListener("blur", releaseAll);
document.addEventListener("visibilitychange", () => { if (document.hidden) releaseAll(); });

document.querySelectorAll(".pad .key").forEach((b) => {
  const dir = [Number(b.dataset.v), Number(b.dataset.w)];
  b.addEventListener("pointerdown", (ev) => { b.setPointerCapture(ev.pointerId); keys.set(b, dir); teleopChanged(); });
  const up = () => { if (keys.has(b)) { keys.delete(b); teleopChanged(); } };
  b.addEventListener("pointerup", up);
  b.addEventListener("pointercancel", up);
  b.addEventListener("lostpointercapture", up);
});

document.getElementById("stop").addEventListener("click", CS.stop);
document.getElementById("release").addEventListener("click", async () => {
  const r = await CS.api("POST", "/api/control/release");
  CS.say(r.released ? "control released" : "you did not hold control", "ok");
});

CS.onState.push((s) => {
  const speed = Number(document.getElementById("speed").value);
  document.getElementById("speedtext").textContent =
    `${(speed * s.teleop.max_v_mps).toFixed(2)} m/s, ${(speed * s.teleop.max_omega_radps).toFixed(2)} rad/s`;
  document.getElementById("teleopinfo").textContent =
    (s.teleop.allowed ? "teleop available" : "a step is driving: teleop refused") +
    ` | dead-man ${s.teleop.deadman_s} s | limits ${s.teleop.max_v_mps} m/s, ${s.teleop.max_omega_radps} rad/s`;
});

document.querySelectorAll(".tabs button").forEach((b) =>
  b.addEventListener("click", () => {
    document.querySelectorAll(".tabs button").forEach((x) => x.classList.toggle("active", x === b));
    document.querySelectorAll(".tab").forEach((t) => t.classList.toggle("hidden", t.id !== "tab-" + b.dataset.tab));
  })
);

liveView();
pollState();
CS.loadSaved().catch((e) => CS.say(e.message, "error"));
