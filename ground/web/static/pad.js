// The pad page: the camera picture with boxes, the top view, the timeline and the parameters.
// State arrives on a websocket; a parameter change is a POST with the token in a header.
"use strict";
(function () {
  const parts = location.pathname.split("/");
  const key = parts[1] === "pad" && parts[2] ? decodeURIComponent(parts[2]) : "_";
  const api = "/api/pad/" + encodeURIComponent(key);
  const app = window.panodock = { state: null, camera: null, frames: 0, token: null, results: {} };
  const $ = (id) => document.getElementById(id);
  const STATE_COLOURS = { INIT: "#6b7785", TAKEOFF: "#4ea1ff", MISSION: "#3d7fd1", PRELANDING: "#8b6cff",
    RETREAT: "#f0b429", HOVER: "#f59e0b", EMERGENCY_LANDING: "#e5484d", LANDING: "#2fbf71", LANDED: "#1f8a50",
    HOLD: "#d9480f", PILOT: "#a3a3a3", ABORTED: "#7f1d1d" };
  const HEALTH_COLOURS = { HEALTHY: "#2fbf71", DEGRADED: "#f0b429", UNHEALTHY: "#e5484d", OFFLINE: "#e5484d",
    UNKNOWN: "#555" };

  // -- the token (from #token=... once, then kept for this tab only) -----------------------------
  const fromHash = new URLSearchParams(location.hash.slice(1)).get("token");
  if (fromHash) {
    sessionStorage.setItem("panodock-token", fromHash);
    history.replaceState(null, "", location.pathname + location.search);
  }
  app.token = sessionStorage.getItem("panodock-token");
  function showAccess() {
    const can = !!app.token;
    $("access").textContent = can ? "token given: changes allowed" : "read-only";
    $("access").classList.toggle("can-change", can);
    $("token-box").classList.toggle("can-change", can);
    $("token-state").textContent = can ? "Token given: parameter changes are sent with it."
      : "Read-only. Changes need the token printed when the unit started.";
  }
  $("token-use").addEventListener("click", () => {
    const t = $("token-input").value.trim();
    if (t) { sessionStorage.setItem("panodock-token", t); } else { sessionStorage.removeItem("panodock-token"); }
    app.token = t || null;
    $("token-input").value = "";
    showAccess();
  });
  showAccess();

  // -- the websocket ---------------------------------------------------------------------------
  let pendingCamera = null;
  function connect() {
    const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws/pad/" + encodeURIComponent(key));
    ws.binaryType = "blob";
    ws.onmessage = (ev) => {
      if (typeof ev.data !== "string") { if (pendingCamera) { drawCamera(pendingCamera, ev.data); pendingCamera = null; } return; }
      const msg = JSON.parse(ev.data);
      if (msg.type === "state") { app.state = msg; render(msg); }
      else if (msg.type === "camera") { pendingCamera = msg; }
    };
    ws.onclose = () => { $("stats").textContent = "disconnected: reconnecting…"; setTimeout(connect, 1000); };
    app.ws = ws;
  }

  // -- the camera --------------------------------------------------------------------------------
  async function drawCamera(meta, blob) {
    const bitmap = await createImageBitmap(blob);
    const c = $("camera");
    if (c.width !== meta.width || c.height !== meta.height) { c.width = meta.width; c.height = meta.height; }
    const g = c.getContext("2d");
    g.drawImage(bitmap, 0, 0);
    if (meta.circle) {
      g.strokeStyle = "rgba(160,170,180,0.5)"; g.lineWidth = 1;
      g.beginPath(); g.arc(meta.circle[0], meta.circle[1], meta.circle[2], 0, 2 * Math.PI); g.stroke();
    }
    const rScan = (app.state && app.state.zones && app.state.zones.r_scan) || 3.0;
    g.font = "12px sans-serif";
    for (const b of meta.boxes || []) {
      const near = b.distance <= rScan;
      g.strokeStyle = near ? "#ff4d4f" : "#3ddc84"; g.lineWidth = 2;
      g.strokeRect(b.x1, b.y1, b.x2 - b.x1, b.y2 - b.y1);
      const label = (b.track_id ? "#" + b.track_id + " " : "") + b.distance.toFixed(1) + " m";
      const w = g.measureText(label).width + 6;
      g.fillStyle = near ? "rgba(160,20,24,0.85)" : "rgba(10,90,45,0.85)";
      g.fillRect(b.x1, Math.max(0, b.y1 - 16), w, 15);
      g.fillStyle = "#fff"; g.fillText(label, b.x1 + 3, Math.max(11, b.y1 - 4));
    }
    app.camera = meta; app.frames += 1;
    $("camera-note").textContent = "frame " + meta.seq + " · " + (meta.boxes || []).length + " boxes · " +
      (meta.latency_ms != null ? meta.latency_ms.toFixed(0) + " ms capture to result" : "");
  }

  // -- the top view ------------------------------------------------------------------------------
  function drawMap(s) {
    const c = $("map"), g = c.getContext("2d"), W = c.width, H = c.height, cx = W / 2, cy = H / 2;
    const z = s.zones || {};
    let extent = Math.max(z.r_scan || 3, z.range || 0, 2);
    for (const p of s.persons) extent = Math.max(extent, Math.hypot(p.north, p.east) + 0.5);
    const k = (Math.min(W, H) / 2 - 14) / extent;
    const X = (east) => cx + east * k, Y = (north) => cy - north * k;
    g.fillStyle = "#0b0f13"; g.fillRect(0, 0, W, H);
    g.strokeStyle = "#1c2631"; g.lineWidth = 1;
    for (let m = 1; m <= Math.ceil(extent); m++) { g.beginPath(); g.arc(cx, cy, m * k, 0, 2 * Math.PI); g.stroke(); }
    g.beginPath(); g.moveTo(cx, 0); g.lineTo(cx, H); g.moveTo(0, cy); g.lineTo(W, cy); g.stroke();
    g.fillStyle = "#8a99a8"; g.font = "12px sans-serif"; g.fillText("N", cx + 4, 12); g.fillText("E", W - 12, cy - 4);
    const ring = (r, colour, dash, label) => {
      if (!r) return;
      g.setLineDash(dash); g.strokeStyle = colour; g.lineWidth = 1.5;
      g.beginPath(); g.arc(cx, cy, r * k, 0, 2 * Math.PI); g.stroke(); g.setLineDash([]);
      g.fillStyle = colour; g.fillText(label + " " + r.toFixed(1) + " m", cx + r * k * 0.71 + 3, cy - r * k * 0.71 - 3);
    };
    if (!z.r_scan) {
      g.fillStyle = "#8a99a8";
      g.fillText("r_s, r_l, r_d not known here (panodock ground [--air-params FILE] draws them)", 8, H - 8);
    }
    ring(z.range, "#4b5a6a", [2, 4], "range");
    ring(z.r_scan, "#f0b429", [6, 4], "r_s");
    ring(z.r_search, "#4ea1ff", [], "r_l");
    g.fillStyle = "#3b4a5c"; g.fillRect(cx - 8, cy - 8, 16, 16);
    g.strokeStyle = "#8a99a8"; g.strokeRect(cx - 8, cy - 8, 16, 16);
    const L = s.landing;
    if (L && L.spot) {
      const x = X(L.spot[1]), y = Y(L.spot[0]);
      g.strokeStyle = "#e5484d"; g.lineWidth = 2.5;
      g.beginPath(); g.moveTo(x - 7, y - 7); g.lineTo(x + 7, y + 7); g.moveTo(x + 7, y - 7); g.lineTo(x - 7, y + 7); g.stroke();
      g.fillStyle = "#e5484d"; g.fillText("spot", x - 36, y + 4);
    }
    for (const p of s.persons) {
      if (p.trail && p.trail.length > 1) {
        g.strokeStyle = "rgba(200,210,220,0.45)"; g.lineWidth = 2; g.beginPath();
        p.trail.forEach((q, i) => (i ? g.lineTo(X(q[1]), Y(q[0])) : g.moveTo(X(q[1]), Y(q[0])))); g.stroke();
      }
      const x = X(p.east), y = Y(p.north), inside = z.r_scan && p.distance <= z.r_scan;
      if (z.r_danger) {
        g.strokeStyle = "rgba(229,72,77,0.55)"; g.lineWidth = 1;
        g.beginPath(); g.arc(x, y, z.r_danger * k, 0, 2 * Math.PI); g.stroke();
      }
      g.fillStyle = inside ? "#ff4d4f" : "#3ddc84";
      g.beginPath(); g.arc(x, y, 6, 0, 2 * Math.PI); g.fill();
      g.fillStyle = "#dfe6ee"; g.fillText("#" + p.track_id + " " + p.distance.toFixed(1) + " m", x + 9, y - 6);
    }
    if (L && L.vehicle) {
      const x = X(L.vehicle[1]), y = Y(L.vehicle[0]);
      g.strokeStyle = "#c084fc"; g.lineWidth = 2;
      g.beginPath(); g.moveTo(x, y - 9); g.lineTo(x + 8, y + 6); g.lineTo(x - 8, y + 6); g.closePath(); g.stroke();
      g.fillStyle = "#c084fc"; g.fillText("drone (PX4) " + (-L.vehicle[2]).toFixed(1) + " m up", x - 40, y + 22);
    }
    const F = s.drone_fix;
    if (F) {
      const x = X(F.east), y = Y(F.north);
      g.fillStyle = "#22d3ee"; g.beginPath(); g.moveTo(x, y - 8); g.lineTo(x + 8, y); g.lineTo(x, y + 8); g.lineTo(x - 8, y); g.fill();
      g.fillText("drone (pad fix)", x + 10, y - 8);
    }
  }

  function mission(s) {
    const L = s.landing, rows = [];
    const fmt = (v, d = 2) => (v == null ? "–" : v.toFixed(d));
    if (!L) rows.push(["mission", "no PANODOCK_LANDING_STATE received"]);
    else {
      rows.push(["state", L.state]);
      rows.push(["meaning", L.meaning || "–"]);
      rows.push(["reason", L.reason || "not carried by PANODOCK_LANDING_STATE"]);
      rows.push(["spot", L.spot ? "N " + fmt(L.spot[0]) + " m, E " + fmt(L.spot[1]) + " m" : "none chosen"]);
      rows.push(["drone (PX4)", L.vehicle ? "N " + fmt(L.vehicle[0]) + ", E " + fmt(L.vehicle[1]) + ", up " + fmt(-L.vehicle[2]) + " m" : "–"]);
      rows.push(["nearest person", L.nearest_person_m == null ? "none / unknown" : fmt(L.nearest_person_m, 1) + " m from the target"]);
      rows.push(["age", fmt(L.age_s, 1) + " s"]);
    }
    rows.push(["drone (pad fix)", s.drone_fix ? "N " + fmt(s.drone_fix.north) + ", E " + fmt(s.drone_fix.east) : "no fix (slot for the pad-relative fix message)"]);
    const dl = $("mission"); dl.replaceChildren();
    for (const [k, v] of rows) { const dt = document.createElement("dt"); dt.textContent = k; const dd = document.createElement("dd"); dd.textContent = v; dl.append(dt, dd); }
  }

  function drawBands(s) {
    const c = $("bands"), g = c.getContext("2d");
    c.width = c.clientWidth || 980;
    const W = c.width, t1 = Math.max(s.now, 1), t0 = Math.max(0, t1 - 180), sx = (t) => 70 + (W - 76) * (t - t0) / (t1 - t0);
    g.fillStyle = "#0b0f13"; g.fillRect(0, 0, W, c.height); g.font = "11px sans-serif";
    const row = (band, y, colours, label) => {
      g.fillStyle = "#8a99a8"; g.fillText(label, 4, y + 13);
      band.forEach((b, i) => {
        const a = Math.max(b[0], t0), e = i + 1 < band.length ? band[i + 1][0] : t1;
        if (e < t0) return;
        g.fillStyle = colours[b[1]] || "#555"; g.fillRect(sx(a), y, Math.max(1, sx(e) - sx(a)), 18);
        if (sx(e) - sx(a) > 50) { g.fillStyle = "#0b0f13"; g.fillText(b[1], sx(a) + 3, y + 13); }
      });
    };
    row(s.bands.state, 4, STATE_COLOURS, "state");
    row(s.bands.health, 26, HEALTH_COLOURS, "health");
    g.fillStyle = "#8a99a8"; g.fillText(t0.toFixed(0) + " s", 70, 60); g.fillText(t1.toFixed(0) + " s", W - 40, 60);
  }

  function events(s) {
    const ol = $("events"), items = s.timeline.slice().reverse();
    const sig = items.length ? items[0].t + items[0].text + items.length : "";
    if (ol.dataset.sig === sig) return;
    ol.dataset.sig = sig; ol.replaceChildren();
    for (const e of items) {
      const li = document.createElement("li");
      const t = document.createElement("span"); t.className = "t"; t.textContent = e.t.toFixed(1) + " s";
      const k = document.createElement("span"); k.className = "kind kind-" + e.kind; k.textContent = e.kind;
      li.append(t, k, document.createTextNode(e.text)); ol.append(li);
    }
  }

  function render(s) {
    $("pad-title").textContent = s.title;
    const st = s.status, health = st ? (st.online === false ? "OFFLINE" : st.health) : "UNKNOWN";
    $("health").textContent = health; $("health").className = "badge health-" + health;
    $("mission-state").textContent = s.landing ? s.landing.state : "no landing state";
    const f = s.feed, bits = [];
    if (st && st.detector_rate_hz != null) bits.push("detector " + st.detector_rate_hz.toFixed(1) + " Hz");
    if (st && st.persons_rate_hz != null) bits.push("sent " + st.persons_rate_hz.toFixed(0) + " Hz");
    if (st && st.latency_ms != null) bits.push("latency " + st.latency_ms + " ms");
    if (st && st.link_budget_bytes_per_s) {
      const used = st.link_bytes_per_s || 0, budget = st.link_budget_bytes_per_s;
      bits.push("link " + (used / 1000).toFixed(1) + " of " + (budget / 1000).toFixed(1) + " kB/s (" + Math.round(100 * used / budget) + " %)");
    }
    bits.push("feed here " + f.rate_hz.toFixed(1) + " Hz");
    if (f.latency_ms != null) bits.push("frame latency " + f.latency_ms.toFixed(0) + " ms");
    bits.push(s.persons.length + " persons");
    if (f.age_s == null) bits.push("no persons messages");
    else if (f.stale) bits.push("STALE (" + f.age_s.toFixed(1) + " s)");
    if (st && st.faults && st.faults.length) bits.push("faults: " + st.faults.join(", "));
    $("stats").textContent = bits.join(" · ");
    drawMap(s); mission(s); drawBands(s); events(s);
    if (!s.camera.available && !app.camera) $("camera-note").textContent = "no picture from this source";
  }

  // -- parameters ------------------------------------------------------------------------------
  async function loadParams() {
    const r = await fetch(api + "/params");
    const body = await r.json();
    const tbody = document.querySelector("#params tbody");
    if (!body.ok) { $("params-card").hidden = true; return; }
    $("params-note").textContent = body.unit + " unit · the same rules as the MAVLink parameter server";
    tbody.replaceChildren();
    for (const p of body.params) {
      const tr = document.createElement("tr");
      const cell = (text, cls) => { const td = document.createElement("td"); if (cls) td.className = cls; td.textContent = text; tr.append(td); return td; };
      cell(p.name, "name");
      const vtd = cell("");
      const input = document.createElement("input"); input.id = "param-" + p.name; input.type = "number";
      input.step = p.type === "int32" ? "1" : "any"; input.value = p.value; vtd.append(input);
      const btd = cell("");
      const button = document.createElement("button"); button.id = "set-" + p.name; button.type = "button"; button.textContent = "Set";
      btd.append(button);
      cell(p.range); cell(p.applies);
      cell(p.description + (p.values.length ? " Values: " + p.values.map((v) => v[0] + " = " + v[1]).join(", ") + "." : ""), "desc");
      const result = cell("", "result"); result.id = "result-" + p.name;
      button.addEventListener("click", () => setParam(p.name, input, result));
      tbody.append(tr);
    }
  }

  async function setParam(name, input, result) {
    const headers = { "Content-Type": "application/json" };
    if (app.token) headers.Authorization = "Bearer " + app.token;
    const value = input.value.trim() === "" ? null : Number(input.value);
    let answer;
    try {
      const r = await fetch(api + "/params/" + encodeURIComponent(name), { method: "POST", headers, body: JSON.stringify({ value }) });
      answer = await r.json();
    } catch (err) { answer = { ok: false, reason: "no answer: " + err }; }
    result.textContent = answer.ok ? "set: " + answer.reason : "refused: " + answer.reason;
    result.className = "result " + (answer.ok ? "ok" : "refused");
    app.results[name] = answer;
    if (answer.ok) input.value = answer.value;
  }

  connect();
  loadParams();
})();
