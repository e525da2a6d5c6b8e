// Spins: the procedure's buttons, a box on each spin's first and last frame, the scrubber.
"use strict";

(function () {
  const sel = document.getElementById("spin-select");
  const scrubber = document.getElementById("scrubber");
  let listing = null; // {image_wh, spins: [...]}
  let boxesThrough = null; // {linear: {frame: box}, labelled: {...}}

  // Frame images need the token too: fetched with the header, shown as object URLs.
  async function loadImage(img, frame) {
    const res = await fetch(`/api/spins/frame/${frame}.jpg`, { headers: CS.headers() });
    if (!res.ok) throw new Error(`frame ${frame}: ${res.status}`);
    const url = URL.createObjectURL(await res.blob());
    if (img.dataset.url) URL.revokeObjectURL(img.dataset.url);
    img.dataset.url = url;
    img.src = url;
  }

  const current = () => (listing ? listing.spins[Number(sel.value)] : null);

  // A spin as the server takes it: boxes to a tenth of a pixel, the inner ones inside it.
  const round = (b) => (b ? b.map((x) => Math.round(x * 10) / 10) : null);
  const annotation = (s) => ({
    first_frame: s.first_frame,
    last_frame: s.last_frame,
    first_box_xyxy_px: round(s.first_box_xyxy_px),
    last_box_xyxy_px: round(s.last_box_xyxy_px),
    more_boxes: s.more_boxes
      .filter((m) => s.first_frame < m.frame && m.frame < s.last_frame)
      .sort((a, b) => a.frame - b.frame)
      .map((m) => ({ frame: m.frame, box_xyxy_px: round(m.box_xyxy_px) })),
  });

  // One box editor on one frame: drag on empty ground draws, inside moves, a corner resizes.
  // box.get(spin) and box.set(spin, b) say which box; under(svg) draws what lies beneath.
  function boxEditor(container, box, under = () => {}) {
    const svg = container.querySelector("svg");
    let drag = null;
    const draw = () => {
      svg.replaceChildren();
      const spin = current();
      if (!spin || !listing) return;
      const [w, h] = listing.image_wh;
      svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
      svg.setAttribute("preserveAspectRatio", "none");
      under(svg);
      const b = box.get(spin);
      if (!b) return;
      CS.svg(svg, "rect", { class: "box", x: b[0], y: b[1], width: b[2] - b[0], height: b[3] - b[1], "data-kind": "drawn" });
      const r = Math.max(2, w / 90);
      for (const [u, v] of [[b[0], b[1]], [b[2], b[1]], [b[0], b[3]], [b[2], b[3]]]) {
        CS.svg(svg, "circle", { class: "handle", cx: u, cy: v, r });
      }
    };
    const clamp = (p) => [Math.min(listing.image_wh[0], Math.max(0, p[0])), Math.min(listing.image_wh[1], Math.max(0, p[1]))];
    svg.addEventListener("pointerdown", (ev) => {
      const spin = current();
      if (!spin) return;
      const p = clamp(CS.toImage(svg, ev, listing.image_wh));
      const b = box.get(spin);
      const near = listing.image_wh[0] / 40;
      svg.setPointerCapture(ev.pointerId);
      if (b) {
        const corners = [[0, 1], [2, 1], [0, 3], [2, 3]];
        for (const [iu, iv] of corners) {
          if (Math.abs(p[0] - b[iu]) < near && Math.abs(p[1] - b[iv]) < near) {
            drag = { kind: "resize", iu, iv };
            return;
          }
        }
        if (p[0] > b[0] && p[0] < b[2] && p[1] > b[1] && p[1] < b[3]) {
          drag = { kind: "move", from: p, box: b.slice() };
          return;
        }
      }
      drag = { kind: "new", from: p };
    });
    svg.addEventListener("pointermove", (ev) => {
      const spin = current();
      if (!drag || !spin) return;
      const p = clamp(CS.toImage(svg, ev, listing.image_wh));
      if (drag.kind === "new") {
        box.set(spin, [Math.min(drag.from[0], p[0]), Math.min(drag.from[1], p[1]), Math.max(drag.from[0], p[0]), Math.max(drag.from[1], p[1])]);
      } else if (drag.kind === "move") {
        const [w, h] = listing.image_wh, b = drag.box;
        const du = Math.min(w - b[2], Math.max(-b[0], p[0] - drag.from[0]));
        const dv = Math.min(h - b[3], Math.max(-b[1], p[1] - drag.from[1]));
        box.set(spin, [b[0] + du, b[1] + dv, b[2] + du, b[3] + dv]);
      } else {
        const b = box.get(spin).slice();
        b[drag.iu] = p[0];
        b[drag.iv] = p[1];
        box.set(spin, [Math.min(b[0], b[2]), Math.min(b[1], b[3]), Math.max(b[0], b[2]), Math.max(b[1], b[3])]);
        if (b[0] > b[2]) drag.iu = 2 - drag.iu;
        if (b[1] > b[3]) drag.iv = 4 - drag.iv;
      }
      draw();
    });
    const end = () => {
      const spin = current();
      const b = drag && spin ? box.get(spin) : null;
      if (b) {
        if (b[2] - b[0] < 2 || b[3] - b[1] < 2) box.set(spin, null); // a click, not a box
        draw();
        refreshScrub();
      }
      drag = null;
    };
    svg.addEventListener("pointerup", end);
    svg.addEventListener("pointercancel", end);
    svg.addEventListener("contextmenu", (ev) => {
      ev.preventDefault(); // a right-click removes the box
      const spin = current();
      if (!spin || !box.get(spin)) return;
      box.set(spin, null);
      draw();
      refreshScrub();
    });
    return draw;
  }

  const field = (key) => ({ get: (spin) => spin[key], set: (spin, b) => { spin[key] = b; } });
  const drawFirst = boxEditor(document.getElementById("spin-first"), field("first_box_xyxy_px"));
  const drawLast = boxEditor(document.getElementById("spin-last"), field("last_box_xyxy_px"));

  // The scrubbed frame takes one more box of its own (the spin's more_boxes): the label step
  // asks for one in the middle of a spin whose labels it does not trust.
  const scrubFrame = () => Number(scrubber.value);
  const moreBox = {
    get: (spin) => {
      const drawn = spin.more_boxes.find((m) => m.frame === scrubFrame());
      return drawn ? drawn.box_xyxy_px : null;
    },
    set: (spin, b) => {
      if (!inner(spin)) return; // the first and last frames have their own editors
      const others = spin.more_boxes.filter((m) => m.frame !== scrubFrame());
      spin.more_boxes = b ? [...others, { frame: scrubFrame(), box_xyxy_px: b }] : others;
    },
  };
  const throughBoxes = (svg) => {
    if (!boxesThrough) return;
    for (const [kind, cls] of [["linear", "box interp"], ["labelled", "box"]]) {
      const b = boxesThrough[kind][scrubFrame()];
      if (b) CS.svg(svg, "rect", { class: cls, x: b[0], y: b[1], width: b[2] - b[0], height: b[3] - b[1], "data-kind": kind });
    }
  };
  const drawScrub = boxEditor(document.getElementById("spin-scrub"), moreBox, throughBoxes);
  const inner = (spin) => (spin.first_frame < scrubFrame() && scrubFrame() < spin.last_frame);

  async function showSpin() {
    const spin = current();
    if (!spin) return;
    document.getElementById("spin-first-cap").textContent = `first frame ${spin.first_frame}`;
    document.getElementById("spin-last-cap").textContent = `last frame ${spin.last_frame}`;
    await Promise.all([
      loadImage(document.querySelector("#spin-first img"), spin.first_frame),
      loadImage(document.querySelector("#spin-last img"), spin.last_frame),
    ]);
    drawFirst();
    drawLast();
    scrubber.min = spin.first_frame;
    scrubber.max = spin.last_frame;
    // Where the label step asked for one more box, the scrubber opens on that frame.
    scrubber.value = spin.wanted_frame ?? spin.first_frame;
    await refreshScrub();
  }

  async function refreshScrub() {
    const spin = current();
    boxesThrough = null;
    if (spin && spin.first_box_xyxy_px && spin.last_box_xyxy_px) {
      try {
        boxesThrough = await CS.api("POST", "/api/spins/boxes", annotation(spin));
      } catch (e) {
        CS.say("spin boxes: " + e.message, "error");
      }
    }
    await scrub();
  }

  let scrubbing = Promise.resolve();
  function scrub() {
    scrubbing = scrubbing.then(async () => {
      const spin = current();
      if (!spin) return;
      const frame = scrubFrame();
      await loadImage(document.querySelector("#spin-scrub img"), frame);
      drawScrub();
      const parts = [`frame ${frame}`];
      const shown = (name, b) => parts.push(`${name} [${b.map((x) => x.toFixed(0)).join(", ")}]`);
      if (boxesThrough) {
        for (const kind of ["linear", "labelled"]) {
          if (boxesThrough[kind][frame]) shown(kind, boxesThrough[kind][frame]);
        }
      } else {
        parts.push("draw both boxes to see the interpolated ones");
      }
      const drawn = moreBox.get(spin);
      if (drawn) shown("drawn", drawn);
      else if (frame === spin.wanted_frame) parts.push("the label step asks for one more box on this frame: drag to draw it, Save, then label the spins again");
      else if (inner(spin)) parts.push("drag to draw one more box on this frame");
      document.getElementById("scrub-info").textContent = parts.join(" | ");
    }).catch((e) => CS.say(e.message, "error"));
    return scrubbing;
  }
  scrubber.addEventListener("input", scrub);

  async function loadSpins() {
    try {
      listing = await CS.api("GET", "/api/spins");
    } catch (e) {
      CS.say(e.message, "error");
      return;
    }
    sel.replaceChildren();
    listing.spins.forEach((s) => {
      const o = document.createElement("option");
      o.value = s.index;
      o.textContent = `spin ${s.index + 1} (frames ${s.first_frame}-${s.last_frame})` + (s.first_box_xyxy_px ? " *" : "") +
        (s.wanted_frame != null ? ` - one more box wanted on frame ${s.wanted_frame}` : "");
      sel.appendChild(o);
    });
    if (listing.note) CS.say(listing.note, "error");
    const asking = listing.spins.find((s) => s.wanted_frame != null);
    if (asking) sel.value = asking.index; // the first spin that wants a box opens
    await showSpin();
  }

  sel.addEventListener("change", showSpin);
  document.getElementById("spins-load").addEventListener("click", loadSpins);
  document.getElementById("spins-save").addEventListener("click", async () => {
    if (!listing) { CS.say("load the spins first", "error"); return; }
    const spins = listing.spins.map(annotation);
    try {
      const r = await CS.api("PUT", "/api/spins/annotations", { spins });
      const left = r.left_out.length ? `; spins without both boxes left out: ${r.left_out.map((k) => k + 1).join(", ")}` : "";
      CS.say(`saved ${r.saved.spins.length} spins to ${r.file}${left}`, "ok");
    } catch (e) {
      CS.say("annotations not saved: " + e.message, "error");
    }
  });

  // The spin procedure: start it, then the operator's two buttons.
  const button = async (url, what) => {
    try {
      await CS.api("POST", url, url.startsWith("/api/steps") ? {} : undefined);
    } catch (e) {
      CS.say(`${what}: ${e.message}`, "error");
    }
  };
  document.getElementById("spin-start").addEventListener("click", () => button("/api/steps/spin", "spin"));
  document.getElementById("spin-placed").addEventListener("click", () => button("/api/spin/placed", "robot placed"));
  document.getElementById("spin-done").addEventListener("click", () => button("/api/spin/spin_done", "spin done"));
  // A label step that ends while the spins are shown may ask for boxes: show its asks.
  let labelRun = null;
  CS.onState.push((s) => {
    const step = s.step;
    if (step && step.name === "label_spins") {
      const ended = step.state !== "running" && labelRun === "running";
      labelRun = step.state;
      if (ended && listing) loadSpins();
    }
    const spinning = step && step.name === "spin" && step.state === "running";
    document.getElementById("spin-placed").disabled = !(spinning && step.waiting_for === "placed");
    document.getElementById("spin-done").disabled = !(spinning && step.waiting_for === "spin_done");
    document.getElementById("spin-phase").textContent = step && step.name === "spin" ? `${step.state}: ${step.phase} ${step.message || ""}` : "";
  });
})();
