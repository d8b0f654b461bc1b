// The ground page: the plan (Leaflet, CRS.Simple: one map unit is one metre, lat = y north,
// lng = x east), each drone, its trail and belief, the victims found, the operator's buttons.
// Everything comes from the server's WebSocket (/ws); commands go to POST /api/cmd.
"use strict";

const MATERIALS = {
  concrete: "#4d4d4d", brick: "#b5523b", plasterboard: "#b39b72", glass: "#5fb0d6",
  wood: "#8b5a2b", metal: "#4a6fa5", unknown: "#777777",
};
const UAV_COLOURS = ["#1565c0", "#2e7d32", "#ef6c00", "#6a1b9a", "#00838f", "#ad1457"];
const COMMANDS = [["land", "Land"], ["rtl", "RTL"], ["abort", "Abort"]];

const map = L.map("map", { crs: L.CRS.Simple, minZoom: -4, maxZoom: 5, zoomSnap: 0.25,
                           attributionControl: false });
L.control.scale({ imperial: false, metric: true, maxWidth: 160, position: "bottomleft" })
  .addTo(map);
// Panes, bottom to top: the floor, the belief over it, then walls, trails and markers.
map.createPane("floor").style.zIndex = 350;
map.createPane("belief").style.zIndex = 380;
const planLayer = L.layerGroup().addTo(map);
const beliefLayer = L.layerGroup().addTo(map);
const trailLayer = L.layerGroup().addTo(map);
const markerLayer = L.layerGroup().addTo(map);
let walls = [];       // [{line, thickness}] re-weighted on zoom: walls are drawn in metres
let planDrawn = false;
const uavs = new Map();     // id -> {colour, marker, trail, card, belief, target}
const victims = new Map();  // id -> {marker, circle}

const ll = (x, y) => L.latLng(y, x);
const fmt = (v, d = 1) => (v === null || v === undefined ? "–" : Number(v).toFixed(d));
const clock = (t) => (t ? new Date(t * 1000).toLocaleTimeString() : "–");

function pxPerMetre() {
  const a = map.latLngToContainerPoint(ll(0, 0));
  const b = map.latLngToContainerPoint(ll(1, 0));
  return Math.abs(b.x - a.x);
}

function reweight() {
  const k = pxPerMetre();
  for (const w of walls) w.line.setStyle({ weight: Math.max(1.5, w.thickness * k) });
}
map.on("zoomend", reweight);

function drawPlan(plan) {
  if (planDrawn) return;
  planDrawn = true;
  document.getElementById("mission").textContent = plan.name;
  document.title = `${plan.name}: ground`;
  const [w, h] = plan.size_m;
  L.rectangle([ll(0, 0), ll(w, h)], { color: "#fff", weight: 0, fillColor: "#fff",
                                      fillOpacity: 1, interactive: false, pane: "floor" })
    .addTo(planLayer);
  const used = new Set();
  for (const wall of plan.walls) {
    const colour = MATERIALS[wall.material] || MATERIALS.unknown;
    used.add(wall.material in MATERIALS ? wall.material : "unknown");
    const line = L.polyline([ll(...wall.from), ll(...wall.to)],
                            { color: colour, lineCap: "butt", interactive: false })
      .addTo(planLayer);
    walls.push({ line, thickness: wall.thickness_m });
  }
  for (const o of plan.openings) {
    const line = L.polyline([ll(...o.from), ll(...o.to)], {
      color: o.kind === "door" ? "#ffffff" : "#bfe6f7", lineCap: "butt", interactive: false,
    }).addTo(planLayer);
    walls.push({ line, thickness: 0.6 });
    if (o.kind === "door") {
      L.polyline([ll(...o.from), ll(...o.to)], { color: "#8b5a2b", weight: 3,
                                                dashArray: "3 2", interactive: false })
        .addTo(planLayer);
    }
  }
  L.circleMarker(ll(...plan.start), { radius: 5, color: "#333", weight: 1, fillColor: "#ffd54f",
                                      fillOpacity: 1 })
    .bindTooltip("take-off").addTo(planLayer);
  map.fitBounds([ll(-1, -1), ll(w + 1, h + 1)]);
  reweight();
  legend(used, plan);
}

function legend(used, plan) {
  // In the panel, not on the map: nothing covers the plan.
  const rows = [...used].sort().map((m) => `<li><i style="background:${MATERIALS[m]}"></i>${m} wall</li>`);
  rows.push('<li><i style="background:#fff;border:1px dashed #8b5a2b"></i>door</li>');
  if (plan.openings.some((o) => o.kind === "window")) {
    rows.push('<li><i style="background:#bfe6f7"></i>window</li>');
  }
  rows.push('<li><span class="ramp"></span>belief: where the victim probably is</li>');
  rows.push('<li><span class="sym" style="color:#6a1b9a">⊕</span>the drone\'s target</li>');
  rows.push('<li><span class="sym" style="color:#c0142b">●</span>victim found, confidence circle</li>');
  rows.push('<li><span class="sym" style="color:#ffd54f;text-shadow:0 0 1px #333">●</span>take-off</li>');
  rows.push(`<li>plan ${plan.size_m[0]} m × ${plan.size_m[1]} m, north up</li>`);
  document.getElementById("legend").innerHTML = rows.join("");
}

function arrowSvg(colour) {
  return `<svg viewBox="-15 -15 30 30"><circle r="13" fill="${colour}" fill-opacity=".25" ` +
         `stroke="${colour}" stroke-width="1.5"/><path d="M0,-12 L7,8 L0,4 L-7,8 Z" ` +
         `fill="${colour}" stroke="#fff" stroke-width="1"/></svg>`;
}

function drone(id) {
  let d = uavs.get(id);
  if (d) return d;
  const colour = UAV_COLOURS[uavs.size % UAV_COLOURS.length];
  const icon = L.divIcon({
    className: "uav-icon", iconSize: [30, 30], iconAnchor: [15, 15],
    html: `<div class="uav" data-testid="uav-${id}" data-x="" data-y="">${arrowSvg(colour)}` +
          `<span>${id}</span></div>`,
  });
  const marker = L.marker(ll(0, 0), { icon, keyboard: false, zIndexOffset: 1000 });
  const trail = L.polyline([], { color: colour, weight: 2, opacity: 0.75 }).addTo(trailLayer);
  const none = document.querySelector("#uavs .none");
  if (none) none.remove();
  const card = document.createElement("div");
  card.className = "card";
  card.style.setProperty("--c", colour);
  card.dataset.testid = `card-${id}`;
  card.innerHTML = `<div class="head"><span>${id}</span><span class="state" data-testid="state-${id}">–</span></div>
    <dl><dt>position</dt><dd data-f="pos">–</dd><dt>heading</dt><dd data-f="heading">–</dd>
    <dt>last reading</dt><dd data-f="rss" data-testid="rss-${id}">–</dd><dt>steps</dt><dd data-f="steps">–</dd>
    <dt>belief peak</dt><dd data-f="belief">–</dd><dt>seen</dt><dd data-f="seen">–</dd></dl>
    <div class="buttons">${COMMANDS.map(([c, label]) =>
      `<button data-testid="cmd-${c}-${id}" data-uav="${id}" data-cmd="${c}"` +
      `${c === "abort" ? ' class="abort"' : ""}>${label}</button>`).join("")}</div>`;
  document.getElementById("uavs").appendChild(card);
  d = { colour, marker, trail, card, placed: false, beliefImage: null, target: null };
  uavs.set(id, d);
  return d;
}

function setField(d, name, text) {
  d.card.querySelector(`[data-f=${name}]`).textContent = text;
}

function updateUav(u, point) {
  const d = drone(u.uav);
  if (u.x !== null && u.y !== null) {
    d.marker.setLatLng(ll(u.x, u.y));
    if (!d.placed) { d.marker.addTo(markerLayer); d.placed = true; }
    const el = d.marker.getElement();
    const box = el && el.querySelector(".uav");
    if (box) {
      box.dataset.x = u.x.toFixed(2);
      box.dataset.y = u.y.toFixed(2);
      box.querySelector("svg").style.transform = `rotate(${u.heading_deg || 0}deg)`;
    }
  }
  if (point) d.trail.addLatLng(ll(point[0], point[1]));
  const state = d.card.querySelector(".state");
  state.textContent = u.state || "–";
  state.className = `state ${u.state || ""}`;
  setField(d, "pos", u.x === null ? "–" : `(${fmt(u.x, 2)}, ${fmt(u.y, 2)}) m`);
  setField(d, "heading", u.heading_deg === null ? "–" : `${fmt(u.heading_deg, 0)}°`);
  setField(d, "rss", u.rss_dbm === null ? "no signal" : `${fmt(u.rss_dbm, 1)} dBm`);
  setField(d, "steps", u.steps === null ? "–" : String(u.steps));
  setField(d, "seen", clock(u.t));
}

function beliefCanvas(b) {
  const [ny, nx] = b.shape;
  const raw = atob(b.data);
  const canvas = document.createElement("canvas");
  canvas.width = nx;
  canvas.height = ny;
  const ctx = canvas.getContext("2d");
  const img = ctx.createImageData(nx, ny);
  for (let iy = 0; iy < ny; iy++) {
    const row = ny - 1 - iy;  // the grid's first row is the south; the canvas's is the top
    for (let ix = 0; ix < nx; ix++) {
      const v = raw.charCodeAt(iy * nx + ix) / 255;
      const o = (row * nx + ix) * 4;
      img.data[o] = 255;
      img.data[o + 1] = Math.round(230 - 190 * v);
      img.data[o + 2] = Math.round(80 - 60 * v);
      img.data[o + 3] = v <= 0 ? 0 : Math.round(255 * (0.12 + 0.78 * Math.sqrt(v)));
    }
  }
  ctx.putImageData(img, 0, 0);
  return canvas.toDataURL();
}

function updateBelief(id, b) {
  const d = drone(id);
  const [ny, nx] = b.shape;
  const s = b.spacing_m;
  const [ox, oy] = b.origin;
  const bounds = L.latLngBounds(ll(ox - s / 2, oy - s / 2), ll(ox + (nx - 0.5) * s, oy + (ny - 0.5) * s));
  const url = beliefCanvas(b);
  if (d.beliefImage) {
    d.beliefImage.setUrl(url);
    d.beliefImage.setBounds(bounds);
  } else {
    d.beliefImage = L.imageOverlay(url, bounds, { opacity: 0.75, className: "belief",
                                                  interactive: false, pane: "belief" })
      .addTo(beliefLayer);
    d.beliefImage.getElement().dataset.testid = `belief-${id}`;
  }
  if (b.target) {
    if (!d.target) {
      d.target = L.marker(ll(...b.target), { keyboard: false, icon: L.divIcon({
        className: "target-icon", iconSize: [22, 22], iconAnchor: [11, 11],
        html: `<div class="target" data-testid="target-${id}">⊕</div>` }) })
        .bindTooltip(`${id}'s target`).addTo(markerLayer);
    } else {
      d.target.setLatLng(ll(...b.target));
    }
  }
  setField(d, "belief", `${(100 * b.p_max).toFixed(1)} % in one cell`);
}

function addVictim(v) {
  const old = victims.get(v.id);
  if (old) { old.marker.remove(); old.circle.remove(); }
  const circle = L.circle(ll(v.x, v.y), { radius: v.radius_m, color: "#c0142b", weight: 2,
                                          fillOpacity: 0.12, interactive: false })
    .addTo(markerLayer);
  const marker = L.marker(ll(v.x, v.y), { keyboard: false, icon: L.divIcon({
    className: "victim-icon", iconSize: [22, 22], iconAnchor: [11, 11],
    html: `<div class="victim" data-testid="victim-${v.id}" data-x="${v.x.toFixed(2)}" ` +
          `data-y="${v.y.toFixed(2)}" data-uav="${v.uav}">+<span>${v.id}</span></div>` }) })
    .bindTooltip(`${v.id}: found by ${v.uav} at ${clock(v.t)}`).addTo(markerLayer);
  victims.set(v.id, { marker, circle });
  const list = document.getElementById("victims");
  let li = list.querySelector(`[data-id="${CSS.escape(v.id)}"]`);
  if (!li) {
    li = document.createElement("li");
    li.dataset.id = v.id;
    list.appendChild(li);
  }
  li.textContent = `${v.id}: (${fmt(v.x, 1)}, ${fmt(v.y, 1)}) m ± ${fmt(v.radius_m, 1)} m, ` +
                   `${clock(v.t)}, by ${v.uav}` + (v.reason ? ` (${v.reason})` : "");
}

function addEvent(e) {
  const list = document.getElementById("events");
  const li = document.createElement("li");
  li.textContent = `${clock(e.t)} ${e.uav} ${e.event}${e.detail ? ": " + e.detail : ""}`;
  list.prepend(li);
  while (list.children.length > 50) list.lastChild.remove();
}

function broker(connected, url) {
  const el = document.getElementById("broker");
  el.className = connected ? "up" : "down";
  el.textContent = connected ? "broker connected" : "broker unreachable";
  if (url) el.title = url;
}

function reset() {
  for (const d of uavs.values()) {
    d.marker.remove(); d.trail.remove();
    if (d.beliefImage) d.beliefImage.remove();
    if (d.target) d.target.remove();
    d.card.remove();
  }
  uavs.clear();
  for (const v of victims.values()) { v.marker.remove(); v.circle.remove(); }
  victims.clear();
  document.getElementById("victims").innerHTML = "";
  document.getElementById("events").innerHTML = "";
}

function onMessage(msg) {
  switch (msg.type) {
    case "hello": drawPlan(msg.plan); broker(msg.broker.connected, msg.broker.url); break;
    case "snapshot":
      reset();
      for (const u of msg.uavs) {
        updateUav(u, null);
        for (const p of u.trail) uavs.get(u.uav).trail.addLatLng(ll(p[0], p[1]));
      }
      for (const [id, b] of Object.entries(msg.beliefs)) updateBelief(id, b);
      for (const v of msg.victims) addVictim(v);
      for (const e of msg.events) addEvent(e);
      break;
    case "uav": updateUav(msg.uav, msg.point); break;
    case "belief": updateBelief(msg.uav, msg.belief); break;
    case "victim": addVictim(msg.victim); break;
    case "event": addEvent(msg.event); break;
    case "broker": broker(msg.connected); break;
    default: break;
  }
}

let retryMs = 500;
function connect() {
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  ws.onopen = () => { retryMs = 500; };
  ws.onmessage = (ev) => onMessage(JSON.parse(ev.data));
  ws.onclose = () => {
    broker(false);
    document.getElementById("broker").textContent = "ground unreachable: reconnecting";
    setTimeout(connect, retryMs);
    retryMs = Math.min(retryMs * 2, 5000);
  };
}

document.addEventListener("click", async (ev) => {
  const button = ev.target.closest("button[data-cmd]");
  if (!button) return;
  const { uav, cmd } = button.dataset;
  const out = document.getElementById("cmd-result");
  out.textContent = `sending ${cmd} to ${uav}…`;
  try {
    const res = await fetch("/api/cmd", { method: "POST", headers: { "Content-Type": "application/json" },
                                          body: JSON.stringify({ uav, cmd }) });
    const text = res.ok ? `${cmd} sent to ${(await res.json()).sent.join(", ") || "no drone"}`
                        : `${cmd} to ${uav} refused: ${await res.text()}`;
    out.textContent = text;
  } catch (err) {
    out.textContent = `${cmd} to ${uav} not sent: ${err}`;
  }
});

connect();
