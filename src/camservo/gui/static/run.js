// Run: start each step, watch its progress, see its results and plots when it ends.
"use strict";

(function () {
  const current = document.getElementById("step-current");
  const results = document.getElementById("step-results");
  const LABELS = {
    spin: "Spin", label_spins: "Label spins", train_detector: "Train detector", wander: "Wander",
    label_orientation: "Label orientation", train_orientation: "Train orientation", follow: "Follow path",
    follow_fleet: "Follow paths, every robot",
  };

  function options(name) {
    const num = (id) => { const v = document.getElementById(id).value; return v === "" ? null : Number(v); };
    if (name === "wander") return { minutes: num("opt-minutes") };
    if (name === "follow") return { max_seconds: num("opt-max-seconds") };
    if (name === "follow_fleet") return { max_seconds: num("opt-fleet-max-seconds") };
    if (name === "train_detector") return num("opt-det-epochs") ? { epochs: num("opt-det-epochs") } : {};
    if (name === "train_orientation") return num("opt-ori-epochs") ? { epochs: num("opt-ori-epochs") } : {};
    return {};
  }

  document.querySelectorAll("button[data-step]").forEach((b) =>
    b.addEventListener("click", async () => {
      const name = b.dataset.step;
      try {
        await CS.api("POST", "/api/steps/" + name, options(name));
        CS.say(`${LABELS[name]} started`, "ok");
        poll();
      } catch (e) {
        CS.say(`${LABELS[name]}: ${e.message}`, "error");
      }
    })
  );
  document.getElementById("step-cancel").addEventListener("click", async () => {
    try { await CS.api("POST", "/api/steps/cancel"); } catch (e) { CS.say(e.message, "error"); }
  });

  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);

  function value(v) {
    if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(3);
    if (v && typeof v === "object") return esc(JSON.stringify(v));
    return esc(v);
  }

  async function plotImage(rel, stamp) {
    const res = await fetch(`/api/files/${rel}?t=${stamp}`, { headers: CS.headers() });
    return res.ok ? URL.createObjectURL(await res.blob()) : null;
  }

  function progressHtml(run) {
    const pct = run.progress === null ? null : Math.round(100 * run.progress);
    return (
      `<b>${esc(LABELS[run.name])}</b>: ${esc(run.state)}, ${run.elapsed_s.toFixed(0)} s` +
      (pct === null ? "" : `, ${pct} %`) + `\n${esc(run.phase)}` +
      (run.message ? `\n${esc(run.message)}` : "") +
      (pct === null ? "" : `<div class="bar"><div style="width:${pct}%"></div></div>`) +
      (run.log.length ? `<pre class="log">${esc(run.log.slice(-12).join("\n"))}</pre>` : "")
    );
  }

  const shown = {}; // finished step -> its end, so plots load once per run
  async function poll() {
    let status;
    try { status = await CS.api("GET", "/api/steps"); } catch (e) { return; }
    const run = status.current;
    current.innerHTML = run && run.state === "running" ? progressHtml(run) : run ? progressHtml(run) : "no step has run yet";
    for (const [name, done] of Object.entries(status.finished)) {
      const key = `${done.state}-${done.elapsed_s.toFixed(1)}-${(done.plots || []).length}`;
      if (shown[name] === key) continue;
      shown[name] = key;
      let box = document.getElementById("result-" + name);
      if (!box) {
        box = document.createElement("div");
        box.id = "result-" + name;
        box.className = "result";
        results.prepend(box);
      }
      const rows = Object.entries(done.result || {}).map(([k, v]) => `<tr><td>${esc(k)}</td><td>${value(v)}</td></tr>`).join("");
      box.innerHTML = `<b>${esc(LABELS[name])}</b>: ${esc(done.state)} after ${done.elapsed_s.toFixed(0)} s. ${esc(done.message)}` +
        (rows ? `<table>${rows}</table>` : "");
      for (const rel of done.plots || []) {
        const url = await plotImage(rel, Date.now()).catch(() => null);
        if (url) { const img = document.createElement("img"); img.src = url; img.alt = rel; box.appendChild(img); }
        else shown[name] = null; // try again at the next poll
      }
    }
  }
  setInterval(poll, 1000);
  poll();
})();
