// Drawing the geofence (a polygon) and the path (a polyline) on the live picture.
"use strict";

(function () {
  const view = document.getElementById("view");
  const svg = document.getElementById("overlay");
  const info = document.getElementById("draw-info");
  const FIELD = { geofence: "polygon_px", path: "corners_px" };

  const shape = () => document.querySelector('input[name="shape"]:checked').value;
  // The robot whose path is drawn, of several; null: the geofence or the one-robot path.
  const robot = () => (shape() === "path" && CS.pathRobot ? CS.pathRobot() : null);
  const savedOf = (which, name) => (name ? CS.saved.robotPaths[name] : CS.saved[which]);

  function startEditing(which, points) {
    const ed = {
      shape: which,
      robot: which === "path" ? robot() : null,
      points: points.map((p) => [p[0], p[1]]),
      drag: null,
      draw(parent) {
        const r = Math.max(3, CS.imageWh[0] / 80);
        const pts = ed.points.map((q) => q.join(",")).join(" ");
        const line = CS.svg(parent, ed.shape === "geofence" ? "polygon" : "polyline", {
          class: (ed.shape === "geofence" ? "fence" : "path") + " edit",
          points: pts,
          id: "editing-shape",
        });
        line.style.pointerEvents = "none";
        ed.points.forEach((p, i) => {
          const h = CS.svg(parent, "circle", { class: "handle", cx: p[0], cy: p[1], r, "data-index": i });
          h.addEventListener("pointerdown", (ev) => {
            ev.stopPropagation();
            if (ev.button === 2) return;
            ed.drag = i;
            svg.setPointerCapture(ev.pointerId);
          });
          h.addEventListener("contextmenu", (ev) => { ev.preventDefault(); ev.stopPropagation(); remove(i); });
          h.addEventListener("dblclick", (ev) => { ev.stopPropagation(); remove(i); });
        });
      },
    };
    CS.editing = ed;
    view.classList.add("editing");
    describe();
    CS.drawOverlay();
  }

  function remove(i) {
    CS.editing.points.splice(i, 1);
    describe();
    CS.drawOverlay();
  }

  function describe() {
    const ed = CS.editing;
    info.textContent = ed
      ? `editing the ${ed.shape}${ed.robot ? " of " + ed.robot : ""}: ` +
        `${ed.points.length} points (not saved yet)`
      : "";
  }

  svg.addEventListener("pointerdown", (ev) => {
    const ed = CS.editing;
    if (!ed || ev.button !== 0 || ed.drag !== null) return;
    ed.points.push(CS.toImage(svg, ev, CS.imageWh));
    describe();
    CS.drawOverlay();
  });
  svg.addEventListener("pointermove", (ev) => {
    const ed = CS.editing;
    if (!ed || ed.drag === null) return;
    const [w, h] = CS.imageWh;
    const [u, v] = CS.toImage(svg, ev, CS.imageWh);
    ed.points[ed.drag] = [Math.min(w, Math.max(0, u)), Math.min(h, Math.max(0, v))];
    CS.drawOverlay();
  });
  const endDrag = () => { if (CS.editing) CS.editing.drag = null; };
  svg.addEventListener("pointerup", endDrag);
  svg.addEventListener("pointercancel", endDrag);
  svg.addEventListener("contextmenu", (ev) => { if (CS.editing) ev.preventDefault(); });

  document.getElementById("draw-edit").addEventListener("click", () => {
    const which = shape();
    const saved = savedOf(which, robot());
    startEditing(which, saved ? saved[FIELD[which]] : []);
  });
  document.getElementById("draw-clear").addEventListener("click", () => startEditing(shape(), []));
  document.getElementById("draw-done").addEventListener("click", () => {
    CS.editing = null;
    view.classList.remove("editing");
    describe();
    CS.drawOverlay();
  });
  document.getElementById("draw-load").addEventListener("click", async () => {
    try {
      await CS.loadSaved();
      const which = shape();
      const saved = savedOf(which, robot());
      startEditing(which, saved ? saved[FIELD[which]] : []);
      CS.say(saved ? `loaded the saved ${which}` : `no ${which} saved yet`, "ok");
    } catch (e) {
      CS.say(e.message, "error");
    }
  });

  async function save(which, body, name) {
    const what = which + (name ? " of " + name : "");
    try {
      const url = name ? `/api/robots/${encodeURIComponent(name)}/path` : "/api/" + which;
      const r = await CS.api("PUT", url, body);
      if (name) CS.saved.robotPaths[name] = r[which];
      else CS.saved[which] = r[which];
      CS.say(`saved the ${what} (${r[which][FIELD[which]].length} points)`, "ok");
      return true;
    } catch (e) {
      CS.say(`${what} not saved: ${e.message}`, "error");
      return false;
    }
  }

  document.getElementById("draw-save").addEventListener("click", async () => {
    const ed = CS.editing;
    if (!ed) { CS.say("press Edit first, then click points on the picture", "error"); return; }
    const round = (p) => [Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10];
    if (await save(ed.shape, { [FIELD[ed.shape]]: ed.points.map(round) }, ed.robot)) {
      CS.editing = null;
      view.classList.remove("editing");
      describe();
    }
    CS.drawOverlay();
  });

  // An uploaded file goes through the same checks as a drawing.
  document.getElementById("draw-import").addEventListener("change", async (ev) => {
    const file = ev.target.files[0];
    ev.target.value = "";
    if (!file) return;
    let body;
    try { body = JSON.parse(await file.text()); } catch (e) {
      CS.say(`${file.name} is not valid JSON`, "error");
      return;
    }
    const which = body && body.corners_px ? "path" : "geofence";
    await save(which, body, which === "path" ? robot() : null);
    CS.drawOverlay();
  });
})();
