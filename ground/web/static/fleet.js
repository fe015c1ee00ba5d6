// The fleet page: one card per pad, live from a websocket; a click opens the pad's page.
"use strict";
(function () {
  const app = window.panodock = { fleet: null };
  const $ = (id) => document.getElementById(id);
  function card(p) {
    const a = document.createElement("a");
    a.className = "pad-card"; a.href = "/pad/" + encodeURIComponent(p.key); a.id = "card-" + p.key;
    const h = document.createElement("h3");
    const name = document.createElement("span"); name.textContent = p.title;
    const badge = document.createElement("span"); badge.className = "badge health-" + p.health; badge.textContent = p.health;
    h.append(name, badge); a.append(h);
    const row = (label, value) => {
      const d = document.createElement("div"); d.className = "row";
      const l = document.createElement("span"); l.textContent = label;
      const v = document.createElement("b"); v.textContent = value; d.append(l, v); a.append(d);
    };
    row("persons", String(p.persons));
    row("nearest", p.nearest_m == null ? "–" : p.nearest_m.toFixed(1) + " m");
    row("mission", p.state || "no landing state");
    row("feed", p.feed_rate_hz.toFixed(1) + " Hz");
    row("last frame", p.age_s == null ? "never" : p.age_s.toFixed(1) + " s ago");
    return a;
  }
  function connect() {
    const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws/fleet");
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type !== "fleet") return;
      app.fleet = msg;
      const pads = msg.pads.slice().sort((a, b) => (Number(a.key) - Number(b.key)) || a.key.localeCompare(b.key));
      $("cards").replaceChildren(...pads.map(card));
      $("fleet-stats").textContent = msg.pads.length + (msg.pads.length === 1 ? " pad" : " pads");
    };
    ws.onclose = () => { $("fleet-stats").textContent = "disconnected: reconnecting…"; setTimeout(connect, 1000); };
  }
  connect();
})();
