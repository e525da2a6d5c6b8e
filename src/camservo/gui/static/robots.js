// Several robots: the path drawn for each, each robot's box and state on the picture,
// and a table of who is who. With one robot none of this shows.
"use strict";

(function () {
  const COLOURS = ["#40c4ff", "#ff9100", "#e040fb", "#76ff03"];
  const select = document.getElementById("draw-robot");
  const table = document.getElementById("robots-table");
  const several = () => CS.robots.length > 1;
  const colour = (name) => COLOURS[Math.max(0, CS.robots.findIndex((r) => r.name === name)) % COLOURS.length];
  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);

  // The robot whose path the draw tab edits; "" (null here): the one-robot path.
  CS.pathRobot = () => (several() && select.value ? select.value : null);

  (CS.onRobots = CS.onRobots || []).push((robots) => {
    const on = robots.length > 1;
    for (const id of ["draw-robot-row", "fleet-row", "robots-panel"]) {
      document.getElementById(id).classList.toggle("hidden", !on);
    }
    const was = select.value;
    select.replaceChildren();
    const one = document.createElement("option");
    one.value = "";
    one.textContent = "one robot (follow/path.json)";
    select.appendChild(one);
    for (const r of robots) {
      const o = document.createElement("option");
      o.value = r.name;
      o.textContent = r.name + (r.model ? ` (${r.model})` : "");
      select.appendChild(o);
    }
    select.value = robots.some((r) => r.name === was) ? was : on ? robots[0].name : "";
  });

  CS.overlayHooks.push((svg, s) => {
    if (!several()) return;
    const pts = (p) => p.map((q) => q.join(",")).join(" ");
    for (const r of CS.robots) {
      const path = CS.saved.robotPaths[r.name];
      if (!path || (CS.editing && CS.editing.robot === r.name)) continue;
      const line = CS.svg(svg, "polyline", { class: "path", id: "path-" + r.name, points: pts(path.corners_px) });
      line.style.stroke = colour(r.name);
      const [u, v] = path.corners_px[0];
      CS.svg(svg, "text", { x: u + 4, y: v - 4 }).textContent = r.name;
    }
    for (const r of (s && s.robots) || []) {
      if (!r.pose) continue;
      const [u1, v1, u2, v2] = r.pose.box_xyxy_px;
      const box = CS.svg(svg, "rect", { class: "box", id: "robot-box-" + r.name, x: u1, y: v1, width: u2 - u1, height: v2 - v1 });
      box.style.stroke = colour(r.name);
      CS.svg(svg, "text", { x: u1, y: v1 - 3 }).textContent = `${r.name} ${r.state}`;
    }
  });

  CS.onState.push((s) => {
    if (!several()) return;
    const live = Object.fromEntries((s.robots || []).map((r) => [r.name, r]));
    const rows = CS.robots.map((r) => {
      const now = live[r.name] || {};
      const path = CS.saved.robotPaths[r.name];
      const state = now.state ? now.state + (now.reason ? ": " + now.reason : "") : "-";
      return `<tr data-robot="${esc(r.name)}"><td style="color:${colour(r.name)}">${esc(r.name)}</td>` +
        `<td>${esc(r.model || "-")}</td><td>${esc(r.key || "-")}</td>` +
        `<td>${path ? path.corners_px.length + " corners" : "no path"}</td>` +
        `<td class="robot-state">${esc(state)}</td></tr>`;
    });
    table.innerHTML = "<tr><th>robot</th><th>model</th><th>key</th><th>path</th><th>state</th></tr>" + rows.join("");
  });
})();
