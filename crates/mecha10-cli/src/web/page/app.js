// Mecha10's live web view: one WebSocket in, the dashboard out. The protocol and the DOM
// hooks are in ../PROTOCOL.md. Plain ES2020, no dependencies. The CSP forbids inline script
// and style attributes in markup (CSSOM changes from here are allowed), so static styling
// lives in style.css. Text from the server only ever goes into the DOM as textContent.
"use strict";

(() => {
  // ------------------------------------------------------------------ utilities
  const $ = (id) => document.getElementById(id);
  const isObj = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
  const num = (v, d = null) => (typeof v === "number" && Number.isFinite(v) ? v : d);
  const str = (v, d = "") => (typeof v === "string" ? v : d);
  const arr = (v) => (Array.isArray(v) ? v : []);
  const has = (o, k) => Object.prototype.hasOwnProperty.call(o, k);
  const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
  const fixed = (v, digits) => (num(v) === null ? "–" : v.toFixed(digits));
  // Messages a second, compact: one decimal below 10.
  const rate = (v) => (num(v) === null ? "–" : v < 10 ? v.toFixed(1) : String(Math.round(v)));
  const signed = (v) => (v >= 0 ? "+" : "") + v.toFixed(2);
  const shortName = (name) => name.slice(name.lastIndexOf("/") + 1);
  const COLOR_RE = /^#[0-9a-fA-F]{6}$/;
  const PALETTE = ["#58a6ff", "#3fb950", "#d29922", "#bc8cff", "#39c5cf", "#ff7b72", "#e3b341", "#f778ba"];

  function el(tag, cls, text) {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function svgEl(tag, attrs = {}, text) {
    const e = document.createElementNS("http://www.w3.org/2000/svg", tag);
    for (const k in attrs) e.setAttribute(k, String(attrs[k]));
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function setText(node, text) {
    if (node.textContent !== text) node.textContent = text;
  }
  // A stable colour index 0..7 for a name (log prefixes, detection boxes).
  function hue(name) {
    let h = 0;
    for (let i = 0; i < name.length; i++) h = (h * 31 + name.charCodeAt(i)) >>> 0;
    return h % 8;
  }

  // Canvases (and a resized tree) are redrawn at most once per animation frame, when dirty.
  const dirty = { tree: false, arena: false, overlay: false };
  let rafId = 0;
  function invalidate(what) {
    dirty[what] = true;
    if (!rafId) rafId = requestAnimationFrame(onFrame);
  }
  function onFrame() {
    rafId = 0;
    if (dirty.tree) { dirty.tree = false; layoutTree(); }
    if (dirty.arena) { dirty.arena = false; drawArena(); }
    if (dirty.overlay) { dirty.overlay = false; drawOverlay(); }
  }

  // A panel whose source went quiet says since when (data kept on screen is history).
  const STALE_MS = 5000;
  const heard = { tree: 0, arena: 0, camera: 0 }; // panel -> performance.now() of its last message
  const hear = (panel) => { heard[panel] = performance.now(); };
  setInterval(() => {
    const now = performance.now();
    for (const panel in heard) {
      const quiet = heard[panel] && now - heard[panel] > STALE_MS;
      setText($(panel + "-age"), quiet ? `last ${Math.round((now - heard[panel]) / 1000)} s ago` : "");
      $(panel + "-panel").classList.toggle("stale", !!quiet);
    }
  }, 1000);

  // ------------------------------------------------------------------ connection
  const conn = { ws: null, backoff: 500, retryAt: 0, ticker: 0 };
  const connEl = $("conn");

  function showConn(kind, text) {
    connEl.className = "conn " + kind;
    setText(connEl, text);
  }

  function connect() {
    const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws";
    let sock;
    try { sock = new WebSocket(url); } catch (_) { scheduleReconnect(); return; }
    conn.ws = sock;
    showConn("connecting", "connecting…");
    sock.onopen = () => {
      if (conn.ws !== sock) return;
      conn.backoff = 500;
      document.body.dataset.connected = "1";
      showConn("up", "connected");
      if (topics.echo) send({ type: "echo", topic: topics.echo }); // a new connection forgot it
    };
    sock.onmessage = (ev) => { if (conn.ws === sock) receive(ev.data); };
    sock.onerror = () => {}; // a close always follows
    sock.onclose = () => {
      if (conn.ws !== sock) return;
      conn.ws = null;
      document.body.dataset.connected = "0";
      stopDriving(false);
      scheduleReconnect();
    };
  }

  // Reconnects after 0.5 s, doubling up to 5 s, while the pill counts down.
  function scheduleReconnect() {
    const delay = conn.backoff;
    conn.backoff = Math.min(conn.backoff * 2, 5000);
    conn.retryAt = performance.now() + delay;
    setTimeout(connect, delay);
    const tick = () => {
      const left = (conn.retryAt - performance.now()) / 1000;
      if (conn.ws || left <= 0) { clearInterval(conn.ticker); return; }
      showConn("down", `disconnected · retry in ${left.toFixed(1)} s`);
    };
    clearInterval(conn.ticker);
    conn.ticker = setInterval(tick, 200);
    tick();
  }

  function send(obj) {
    if (!conn.ws || conn.ws.readyState !== WebSocket.OPEN) return false;
    conn.ws.send(JSON.stringify(obj));
    return true;
  }

  // Every message comes through here; malformed or unknown ones are dropped silently.
  function receive(data) {
    if (typeof data !== "string") return;
    let m;
    try { m = JSON.parse(data); } catch (_) { return; }
    if (!isObj(m) || typeof m.type !== "string" || !has(HANDLERS, m.type)) return;
    try {
      HANDLERS[m.type](m);
    } catch (_) {
      // A message of an unexpected shape: counted (for debugging), never thrown.
      document.body.dataset.badMessages = String((Number(document.body.dataset.badMessages) || 0) + 1);
    }
  }

  // ------------------------------------------------------------------ header & modes
  const head = { modes: {}, mode: "", defaultMode: "" };
  const modesEl = $("modes");

  function onHello(m) {
    const project = str(m.project, "project");
    setText($("project"), project);
    document.title = `${project} · mecha10`;
    setText($("command"), str(m.command, "–"));
    setText($("environment"), str(m.environment, "–"));
    head.modes = isObj(m.modes) ? m.modes : {};
    head.defaultMode = str(m.default_mode);
    setMode(str(m.mode));
    // A (re)connection resends the backlog and the latest of everything: start over.
    for (const panel in heard) heard[panel] = 0;
    onNodes({ nodes: [] });
    resetLogs();
    resetTree();
    setupArena(m.arena, m.viewport);
    resetCamera();
    teleop.status = null;
    renderTeleopStatus();
  }

  function onMode(m) {
    const mode = str(m.mode);
    if (!mode) return;
    if (Array.isArray(m.nodes)) head.modes[mode] = m.nodes;
    setMode(mode);
  }

  function setMode(mode) {
    head.mode = mode;
    setText($("mode"), mode || "–");
    const names = Object.keys(head.modes);
    if (mode && !names.includes(mode)) names.push(mode);
    const existing = new Map([...modesEl.children].map((b) => [b.dataset.mode, b]));
    names.forEach((name, i) => {
      let b = existing.get(name);
      if (!b) {
        b = el("button", "mode", name);
        b.type = "button";
        b.dataset.mode = name;
      }
      existing.delete(name);
      const isDefault = name === head.defaultMode;
      const nodes = arr(head.modes[name]).filter((n) => typeof n === "string");
      b.title = `switch to ${name}${isDefault ? " (the default mode)" : ""}` +
        (nodes.length ? `\nnodes: ${nodes.join(", ")}` : "");
      b.classList.toggle("default", isDefault);
      b.setAttribute("aria-pressed", name === mode ? "true" : "false");
      if (modesEl.children[i] !== b) modesEl.insertBefore(b, modesEl.children[i] || null);
    });
    for (const b of existing.values()) b.remove();
  }

  modesEl.addEventListener("click", (e) => {
    const b = e.target.closest("button[data-mode]");
    if (b) send({ type: "mode", mode: b.dataset.mode });
  });

  function onNote(m) {
    const note = $("note");
    setText(note, str(m.text));
    note.classList.remove("flash");
    void note.offsetWidth; // restarts the flash animation
    note.classList.add("flash");
  }

  // ------------------------------------------------------------------ nodes
  const nodesBody = document.querySelector("#nodes tbody");
  const nodeRows = new Map(); // name -> { tr, name, state, pid, restarts, rx, tx, err, act } cells
  let nodeNames = [];

  function stateClass(s) {
    if (s === "running") return "ok";
    if (s === "starting" || s === "restarting") return "warn";
    if (s === "failed" || s === "config failed" || s === "gave up") return "bad";
    return s === "exited" ? "off" : "other";
  }

  function makeNodeRow(name) {
    const row = { tr: el("tr") };
    row.tr.dataset.node = name;
    for (const k of ["name", "state", "pid", "restarts", "rx", "tx", "blk", "err", "act"]) {
      row[k] = row.tr.appendChild(el("td", k));
    }
    row.name.textContent = row.name.title = name;
    row.state.appendChild(el("span", "state"));
    for (const k of ["pid", "restarts", "rx", "tx", "blk"]) row[k].classList.add("num");
    row.err.appendChild(el("span"));
    const b = row.act.appendChild(el("button", "restart", "⟳"));
    b.type = "button";
    b.dataset.restart = name;
    b.title = `restart ${name}`;
    b.setAttribute("aria-label", b.title);
    return row;
  }

  function onNodes(m) {
    if (!Array.isArray(m.nodes)) return;
    const seen = new Set();
    for (const n of m.nodes) {
      if (!isObj(n) || typeof n.name !== "string" || !n.name || seen.has(n.name)) continue;
      seen.add(n.name);
      let row = nodeRows.get(n.name);
      if (!row) nodeRows.set(n.name, (row = makeNodeRow(n.name)));
      const st = str(n.state, "unknown");
      row.tr.dataset.state = st;
      row.state.firstChild.className = "state " + stateClass(st);
      setText(row.state.firstChild, st);
      setText(row.pid, num(n.pid) === null ? "–" : String(n.pid));
      setText(row.restarts, num(n.restarts) === null ? "–" : String(n.restarts));
      setText(row.rx, rate(n.rx));
      setText(row.tx, rate(n.tx));
      setText(row.blk, num(n.blocked) === null ? "–" : String(n.blocked));
      const err = str(n.error);
      setText(row.err.firstChild, err);
      row.err.title = err;
      nodesBody.appendChild(row.tr); // re-appending keeps the server's order
    }
    for (const [name, row] of nodeRows) {
      if (!seen.has(name)) { row.tr.remove(); nodeRows.delete(name); }
    }
    nodeNames = [...seen];
    $("nodes-empty").classList.toggle("hidden", nodeNames.length > 0);
    setText($("nodes-count"), nodeNames.length ? String(nodeNames.length) : "");
    updateLogNodeOptions();
    renderTeleopStatus();
  }

  nodesBody.addEventListener("click", (e) => {
    const b = e.target.closest("button[data-restart]");
    if (b) send({ type: "restart", node: b.dataset.restart });
  });

  // ------------------------------------------------------------------ behavior tree
  // Layout in SVG user units: box size, gaps between levels and between siblings, top-down
  // (TD) or left-to-right (LR); the SVG is then scaled to the panel within these bounds.
  const BT = { W: 140, H: 54, LEVEL_TD: 34, SIB_TD: 14, LEVEL_LR: 40, SIB_LR: 10, PAD: 8,
    MIN_SCALE: 0.7, MAX_SCALE: 1.25 };
  const GLYPH = { running: "▶", success: "✓", failure: "✗", idle: "·" };
  const tree = { sig: "", nodes: [], groups: new Map(), edges: new Map() };
  const treeEl = $("tree");

  function onBehavior(d) {
    hear("tree");
    setText($("tree-behavior"), str(d.behavior));
    const st = str(d.state);
    setText($("tree-state"), st);
    $("tree-state").className = "badge " + (st === "running" ? "ok" : st ? "warn" : "");
    const t = isObj(d.tree) ? d.tree : null;
    const tick = num(d.tick, t ? num(t.tick) : null);
    setText($("tree-ticks"), tick === null ? "–" : String(tick));
    // PROTOCOL.md says successes/failures; the executor's Completions has success/failure.
    const c = isObj(d.completions) ? d.completions : {};
    const ok = num(c.successes, num(c.success, 0)), bad = num(c.failures, num(c.failure, 0));
    setText($("tree-completions"), `${ok} ✓ ${bad} ✗`);
    $("tree-completions").title = `the root finished ${ok} time(s) with success, ${bad} with failure`;
    const err = str(d.error);
    setText($("tree-error"), err);
    $("tree-error").title = err;
    $("tree-error").classList.toggle("hidden", !err);

    // Keep well-formed nodes only; a parent must come earlier (pre-order), so no cycles.
    const clean = [];
    const ids = new Set();
    for (const n of t ? arr(t.nodes) : []) {
      const id = isObj(n) ? num(n.id) : null;
      if (id === null || ids.has(id)) continue;
      ids.add(id);
      const p = num(n.parent);
      clean.push({ id, parent: p !== null && ids.has(p) && p !== id ? p : null, kind: str(n.kind),
        name: str(n.name) || str(n.kind) || "?", path: str(n.path), active: n.active === true,
        status: ["running", "success", "failure"].includes(n.status) ? n.status : "idle" });
    }
    tree.nodes = clean;
    const sig = clean.map((r) => `${r.id}<${r.parent}:${r.kind}:${r.name}`).join("|");
    if (sig !== tree.sig) { tree.sig = sig; layoutTree(); } else recolourTree();
  }

  function resetTree() {
    tree.sig = "";
    tree.nodes = [];
    layoutTree();
    for (const id of ["tree-ticks", "tree-completions"]) setText($(id), "–");
    for (const id of ["tree-behavior", "tree-state"]) setText($(id), "");
    $("tree-state").className = "badge";
    $("tree-error").classList.add("hidden");
  }

  // Wraps a name into at most `lines` lines of `max` characters, breaking after spaces,
  // underscores, dashes, dots or slashes, else anywhere; the last line ends in … if cut.
  function wrap(text, max, lines) {
    const out = [];
    let cur = "";
    for (let w of text.match(/[^\s_\-./]+[\s_\-./]*|[\s_\-./]+/g) || [text]) {
      while (w.length > max) { // a word longer than a line: hard-break it
        if (cur) { out.push(cur); cur = ""; }
        out.push(w.slice(0, max));
        w = w.slice(max);
      }
      if ((cur + w).trimEnd().length > max) { out.push(cur); cur = w; } else cur += w;
    }
    out.push(cur);
    const kept = out.map((l) => l.trimEnd()).filter((l) => l);
    if (kept.length > lines) {
      kept.length = lines;
      kept[lines - 1] = kept[lines - 1].slice(0, max - 1) + "…";
    }
    return kept;
  }

  // Lays the tree out tidily (leaves in slots, each parent centred over its children), top-
  // down or left-to-right, whichever fits the panel at the larger scale, and rebuilds the
  // SVG. Too big for both: left-to-right, indented like a file tree, scrolling vertically.
  function layoutTree() {
    const nodes = tree.nodes;
    treeEl.textContent = "";
    tree.groups.clear();
    tree.edges.clear();
    if (!nodes.length) {
      treeEl.appendChild(el("div", "placeholder", "no behavior tree"));
      return;
    }
    const kids = new Map(nodes.map((n) => [n.id, []]));
    const roots = [];
    for (const n of nodes) (n.parent === null ? roots : kids.get(n.parent)).push(n);
    let slot = 0, maxDepth = 0;
    const place = (n, depth, indent) => {
      n.depth = depth;
      maxDepth = Math.max(maxDepth, depth);
      const ch = kids.get(n.id);
      if (!ch.length) { n.slot = slot++; return; }
      for (const c of ch) place(c, depth + 1, indent);
      n.slot = indent ? ch[0].slot : (ch[0].slot + ch[ch.length - 1].slot) / 2;
    };
    for (const r of roots) place(r, 0, false);

    const pw = Math.max(100, treeEl.clientWidth - 4), ph = Math.max(80, treeEl.clientHeight - 4);
    const td = [slot * (BT.W + BT.SIB_TD) - BT.SIB_TD, (maxDepth + 1) * (BT.H + BT.LEVEL_TD) - BT.LEVEL_TD];
    const lr = [(maxDepth + 1) * (BT.W + BT.LEVEL_LR) - BT.LEVEL_LR, slot * (BT.H + BT.SIB_LR) - BT.SIB_LR];
    const fit = ([w, h]) => Math.min(pw / (w + 2 * BT.PAD), ph / (h + 2 * BT.PAD));
    const isLR = fit(lr) > fit(td) || fit(td) < BT.MIN_SCALE;
    const indent = isLR && fit(lr) < BT.MIN_SCALE;
    const [w, h] = (isLR ? lr : td).map((v) => v + 2 * BT.PAD);
    const scale = clamp(fit(isLR ? lr : td), BT.MIN_SCALE, BT.MAX_SCALE);
    if (indent) { slot = 0; for (const r of roots) place(r, 0, true); }
    for (const n of nodes) {
      n.x = BT.PAD + (isLR ? n.depth * (BT.W + BT.LEVEL_LR) : n.slot * (BT.W + BT.SIB_TD));
      n.y = BT.PAD + (isLR ? n.slot * (BT.H + BT.SIB_LR) : n.depth * (BT.H + BT.LEVEL_TD));
    }

    const svg = svgEl("svg", { viewBox: `0 0 ${w} ${h}`, width: Math.round(w * scale),
      height: Math.round(h * scale), class: "bt", role: "img", "aria-label": "behavior tree" });
    const edges = svg.appendChild(svgEl("g", { class: "bt-edges" }));
    const boxes = svg.appendChild(svgEl("g", { class: "bt-nodes" }));
    const byId = new Map(nodes.map((n) => [n.id, n]));
    for (const n of nodes) {
      const p = byId.get(n.parent);
      if (p) {
        let d;
        if (isLR) {
          const x1 = p.x + BT.W, y1 = p.y + BT.H / 2, x2 = n.x, y2 = n.y + BT.H / 2, mx = (x1 + x2) / 2;
          // Indented layouts get elbows: siblings share one trunk.
          d = indent ? `M${x1} ${y1}H${mx}V${y2}H${x2}` : `M${x1} ${y1}C${mx} ${y1} ${mx} ${y2} ${x2} ${y2}`;
        } else {
          const x1 = p.x + BT.W / 2, y1 = p.y + BT.H, x2 = n.x + BT.W / 2, y2 = n.y, my = (y1 + y2) / 2;
          d = `M${x1} ${y1}C${x1} ${my} ${x2} ${my} ${x2} ${y2}`;
        }
        tree.edges.set(n.id, edges.appendChild(svgEl("path", { d, class: "bt-edge" })));
      }
      const g = svgEl("g", { class: "bt-node", transform: `translate(${n.x} ${n.y})`, "data-bt-id": n.id });
      g.appendChild(svgEl("title")); // first child: the tooltip, filled by recolourTree
      g.appendChild(svgEl("rect", { width: BT.W, height: BT.H, rx: 8, ry: 8 }));
      const lines = wrap(n.name, 17, 2);
      const y = lines.length > 1 ? 18 : 26;
      const name = g.appendChild(svgEl("text", { x: BT.W / 2, y, class: "bt-name" }));
      lines.forEach((line, i) => name.appendChild(svgEl("tspan", { x: BT.W / 2, dy: i ? 14 : 0 }, line)));
      // A leaf's kind is `node` in the tree file: it runs an action, which is what it says.
      const shown = n.kind === "node" ? "action" : n.kind;
      const kind = shown.length > 22 ? shown.slice(0, 21) + "…" : shown;
      g.appendChild(svgEl("text", { x: BT.W / 2, y: BT.H - 7, class: "bt-kind" }, kind));
      g.appendChild(svgEl("text", { x: BT.W - 10, y: BT.H - 6, class: "bt-glyph" })); // last: the glyph
      tree.groups.set(n.id, boxes.appendChild(g));
    }
    treeEl.appendChild(svg);
    recolourTree();
  }

  // Only attributes and text change here; the colours come from style.css by data-status.
  function recolourTree() {
    for (const n of tree.nodes) {
      const g = tree.groups.get(n.id);
      if (!g) continue;
      if (g.getAttribute("data-status") !== n.status) {
        g.setAttribute("data-status", n.status);
        g.lastChild.textContent = GLYPH[n.status];
      }
      g.classList.toggle("inactive", !n.active);
      setText(g.firstChild, `${n.name}\n${n.kind} · ${n.status}${n.active ? "" : " (not ticked)"}` +
        (n.path ? `\n${n.path}` : ""));
      const edge = tree.edges.get(n.id);
      if (edge) {
        edge.setAttribute("data-status", n.status);
        edge.classList.toggle("active", n.active);
      }
    }
  }

  // ------------------------------------------------------------------ arena
  const TRAIL_MAX = 2000;
  const TRAIL_STEP = 0.02; // m
  const arenaCanvas = $("arena");
  const arenaCtx = arenaCanvas.getContext("2d");
  const arena = { cfg: null, vw: 320, vh: 320, dpr: 1, pose: null, trail: [], scan: null, contact: false };

  function setupArena(a, viewport) {
    const vp = arr(viewport);
    arena.vw = Math.round(clamp(num(vp[0], 320), 64, 4096));
    arena.vh = Math.round(clamp(num(vp[1], 320), 64, 4096));
    arenaCanvas.style.width = arena.vw + "px"; // the height follows (CSS: height auto)
    sizeArena();
    const half = isObj(a) ? arr(a.half) : [];
    const hx = num(half[0], 0), hy = num(half[1], 0);
    arena.cfg = hx > 0 && hy > 0 ? { hx, hy, objects: arr(a.objects).filter(isObj),
      goals: arr(a.goals).filter(isObj), spawns: arr(a.spawn_points).filter(isObj) } : null;
    arena.pose = arena.scan = null;
    arena.trail = [];
    arenaCanvas.dataset.trail = "0";
    arenaCanvas.classList.toggle("hidden", !arena.cfg);
    $("arena-empty").classList.toggle("hidden", !!arena.cfg);
    invalidate("arena");
  }

  function sizeArena() {
    arena.dpr = window.devicePixelRatio || 1;
    arenaCanvas.width = Math.round(arena.vw * arena.dpr);
    arenaCanvas.height = Math.round(arena.vh * arena.dpr);
  }

  function onSimState(d) {
    hear("arena");
    const p = isObj(d.pose) ? d.pose : {};
    const x = num(p.x), y = num(p.y), th = num(p.theta);
    if (x !== null && y !== null && th !== null) {
      arena.pose = { x, y, th };
      arenaCanvas.dataset.pose = `${x.toFixed(3)},${y.toFixed(3)},${th.toFixed(3)}`;
      const last = arena.trail[arena.trail.length - 1];
      if (!last || Math.hypot(x - last[0], y - last[1]) >= TRAIL_STEP) {
        arena.trail.push([x, y]);
        if (arena.trail.length > TRAIL_MAX) arena.trail.shift();
      }
      arenaCanvas.dataset.trail = String(arena.trail.length);
    }
    if (num(d.timestamp) !== null) setText($("sim-time"), `${d.timestamp.toFixed(1)} s`);
    if (num(d.collisions) !== null) setText($("collisions"), String(d.collisions));
    arena.contact = d.in_contact === true;
    $("collisions").classList.toggle("contact", arena.contact);
    invalidate("arena");
  }

  function onScan(d) {
    const amin = num(d.angle_min), inc = num(d.angle_increment), rmax = num(d.range_max);
    if (!Array.isArray(d.ranges) || amin === null || inc === null || !(rmax > 0)) return;
    arena.scan = { amin, inc, rmax, ranges: d.ranges };
    invalidate("arena");
  }

  // A round length near `target` metres: 1, 2 or 5 × 10^k.
  function niceLength(target) {
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    const near = (a, b) => (Math.abs(b - target) < Math.abs(a - target) ? b : a);
    return [1, 2, 5, 10].map((f) => f * p).reduce(near);
  }

  function drawArena() {
    const c = arenaCtx;
    const { vw, vh, cfg, pose } = arena;
    c.setTransform(arena.dpr, 0, 0, arena.dpr, 0, 0);
    c.clearRect(0, 0, vw, vh);
    if (!cfg) return;
    const margin = 10;
    const s = Math.min((vw - 2 * margin) / (2 * cfg.hx), (vh - 2 * margin) / (2 * cfg.hy)); // px per m
    const X = (x) => vw / 2 + x * s;
    const Y = (y) => vh / 2 - y * s; // world y up, canvas y down
    const pen = (style, width) => { c.strokeStyle = style; c.lineWidth = width; };
    const circle = (x, y, r) => { c.beginPath(); c.arc(X(x), Y(y), Math.max(1, r * s), 0, 2 * Math.PI); };
    c.font = "10px system-ui, sans-serif";
    c.textAlign = "center";
    c.textBaseline = "middle";

    // Floor, a grid of about 30 px, walls.
    c.fillStyle = "#161d27";
    c.fillRect(X(-cfg.hx), Y(cfg.hy), 2 * cfg.hx * s, 2 * cfg.hy * s);
    const step = niceLength(30 / s);
    pen("rgba(255,255,255,0.05)", 1);
    c.beginPath();
    for (let gx = Math.ceil(-cfg.hx / step) * step; gx <= cfg.hx; gx += step) {
      c.moveTo(X(gx), Y(-cfg.hy));
      c.lineTo(X(gx), Y(cfg.hy));
    }
    for (let gy = Math.ceil(-cfg.hy / step) * step; gy <= cfg.hy; gy += step) {
      c.moveTo(X(-cfg.hx), Y(gy));
      c.lineTo(X(cfg.hx), Y(gy));
    }
    c.stroke();
    pen("#8b98a8", 3);
    c.strokeRect(X(-cfg.hx), Y(cfg.hy), 2 * cfg.hx * s, 2 * cfg.hy * s);

    // Goals: translucent dashed discs with their names.
    for (const g of cfg.goals) {
      if (num(g.x) === null || num(g.y) === null || !(num(g.r) > 0)) continue;
      circle(g.x, g.y, g.r);
      c.fillStyle = "rgba(63,185,80,0.16)";
      c.fill();
      c.setLineDash([4, 3]);
      pen("rgba(63,185,80,0.8)", 1.5);
      c.stroke();
      c.setLineDash([]);
      c.fillStyle = "#7ee787";
      c.fillText(str(g.name), X(g.x), Y(g.y));
    }

    // Objects in their colours: boxes rotated by yaw (counter-clockwise, so negated on the
    // flipped canvas), cylinders and spheres as circles.
    for (const o of cfg.objects) {
      if (num(o.x) === null || num(o.y) === null) continue;
      c.fillStyle = COLOR_RE.test(str(o.color)) ? o.color : "#9aa4b2";
      pen("rgba(255,255,255,0.35)", 1);
      if (o.kind === "box") {
        const w = num(o.w, 0) * s, h = num(o.h, 0) * s;
        c.save();
        c.translate(X(o.x), Y(o.y));
        c.rotate(-num(o.yaw, 0));
        c.fillRect(-w / 2, -h / 2, w, h);
        c.strokeRect(-w / 2, -h / 2, w, h);
        c.restore();
      } else {
        circle(o.x, o.y, num(o.r, 0));
        c.fill();
        c.stroke();
      }
    }

    // Spawn points (the server sends them with the arena): small crosses.
    pen("rgba(255,255,255,0.3)", 1);
    c.beginPath();
    for (const p of cfg.spawns) {
      if (num(p.x) === null || num(p.y) === null) continue;
      c.moveTo(X(p.x) - 4, Y(p.y)); c.lineTo(X(p.x) + 4, Y(p.y));
      c.moveTo(X(p.x), Y(p.y) - 4); c.lineTo(X(p.x), Y(p.y) + 4);
    }
    c.stroke();

    if (arena.trail.length > 1) {
      pen("rgba(88,166,255,0.55)", 1.5);
      c.lineJoin = "round";
      c.beginPath();
      arena.trail.forEach(([tx, ty], i) => (i ? c.lineTo(X(tx), Y(ty)) : c.moveTo(X(tx), Y(ty))));
      c.stroke();
    }

    // Lidar rays from the current pose: hits with a dot at the end, the others faint.
    if (pose && arena.scan) {
      const { amin, inc, rmax, ranges } = arena.scan;
      const ox = X(pose.x), oy = Y(pose.y);
      const hits = new Path2D(), misses = new Path2D(), dots = new Path2D();
      for (let i = 0; i < Math.min(ranges.length, 4096); i++) {
        const a = pose.th + amin + i * inc, r = ranges[i];
        const hit = typeof r === "number" && Number.isFinite(r) && r < rmax; // null = NaN/inf in JSON
        const len = (hit ? Math.max(0, r) : rmax) * s;
        const ex = ox + Math.cos(a) * len, ey = oy - Math.sin(a) * len;
        (hit ? hits : misses).moveTo(ox, oy);
        (hit ? hits : misses).lineTo(ex, ey);
        if (hit) { dots.moveTo(ex + 1.6, ey); dots.arc(ex, ey, 1.6, 0, 2 * Math.PI); }
      }
      pen("rgba(255,123,114,0.035)", 1);
      c.stroke(misses);
      pen("rgba(255,123,114,0.13)", 1);
      c.stroke(hits);
      c.fillStyle = "rgba(255,140,130,0.95)";
      c.fill(dots);
    }

    // The rover: an arrowhead along its heading, outlined red while in contact.
    if (pose) {
      const len = Math.max(16, 0.32 * s), wid = len * 0.62;
      c.save();
      c.translate(X(pose.x), Y(pose.y));
      c.rotate(-pose.th);
      c.beginPath();
      c.moveTo(len * 0.6, 0);
      c.lineTo(-len * 0.4, wid / 2);
      c.lineTo(-len * 0.22, 0);
      c.lineTo(-len * 0.4, -wid / 2);
      c.closePath();
      c.fillStyle = "#3fb950";
      c.fill();
      pen(arena.contact ? "#f85149" : "#0b0f14", arena.contact ? 3 : 1.5);
      c.stroke();
      c.restore();
    } else {
      c.fillStyle = "#7d8a99";
      c.fillText("waiting for /sim/state…", vw / 2, vh / 2);
    }

    // Scale bar, bottom left, on a dark backing.
    const m = niceLength(60 / s), px = m * s, bx = margin + 6, by = vh - margin - 8;
    c.fillStyle = "rgba(11,15,20,0.75)";
    c.fillRect(bx - 4, by - 14, px + 8, 20);
    pen("#d6dde6", 2);
    c.beginPath();
    c.moveTo(bx, by - 3); c.lineTo(bx, by); c.lineTo(bx + px, by); c.lineTo(bx + px, by - 3);
    c.stroke();
    c.fillStyle = "#d6dde6";
    c.fillText(m >= 1 ? `${m} m` : `${Math.round(m * 100)} cm`, bx + px / 2, by - 8);
  }

  // ------------------------------------------------------------------ camera & vision
  const B64_RE = /^[A-Za-z0-9+/]+={0,2}$/;
  const DETECTIONS_STALE_MS = 2000; // older detections are not drawn over a newer frame
  const img = $("camera");
  const overlay = $("camera-overlay");
  const overlayCtx = overlay.getContext("2d");
  const cam = { frames: 0, shown: false, det: null, detAt: 0, times: [], size: [0, 0, 0, 0] };

  function onCamera(m) {
    const b64 = m.jpeg;
    // A JPEG's base64 begins "/9j/" (FF D8 FF); anything else would show a broken image.
    if (typeof b64 !== "string" || !b64.startsWith("/9j/") || b64.length % 4 || !B64_RE.test(b64)) return;
    img.src = "data:image/jpeg;base64," + b64;
    hear("camera");
    img.dataset.frames = String(++cam.frames);
    if (!cam.shown) {
      cam.shown = true;
      $("camera-wrap").classList.remove("hidden");
      $("camera-empty").classList.add("hidden");
    }
    const now = performance.now();
    if (cam.det && now - cam.detAt > DETECTIONS_STALE_MS) { cam.det = null; invalidate("overlay"); }
    cam.times.push(now);
    while (now - cam.times[0] > 2000) cam.times.shift();
    const fps = cam.times.length > 1 ? (cam.times.length - 1) / ((now - cam.times[0]) / 1000) : 0;
    const w = num(m.width), h = num(m.height);
    setText($("camera-info"), [str(m.topic), w && h ? `${w}×${h}` : "", fps ? `${fps.toFixed(1)} fps` : ""]
      .filter(Boolean).join(" · "));
  }

  function resetCamera() {
    cam.shown = false;
    cam.det = null;
    cam.size = [0, 0, 0, 0];
    img.removeAttribute("src");
    $("camera-wrap").classList.add("hidden");
    $("camera-empty").classList.remove("hidden");
    setText($("camera-info"), "");
    overlay.dataset.boxes = "0";
  }

  // Fits the image to its box, keeping its aspect (up to 3× its size), and puts the overlay
  // exactly over it, at devicePixelRatio.
  function placeImage() {
    const box = $("camera-box"), nw = img.naturalWidth, nh = img.naturalHeight;
    if (!nw || !nh || !box.clientWidth) return;
    const k = Math.min(box.clientWidth / nw, box.clientHeight / nh, 3);
    const w = Math.floor(nw * k), h = Math.floor(nh * k), dpr = window.devicePixelRatio || 1;
    const place = { left: `${(box.clientWidth - w) / 2}px`, top: `${(box.clientHeight - h) / 2}px`,
      width: `${w}px`, height: `${h}px` };
    Object.assign(img.style, place); // CSSOM, which the CSP allows
    Object.assign(overlay.style, place);
    cam.size = [w, h, nw, nh];
    if (overlay.width !== Math.round(w * dpr)) overlay.width = Math.round(w * dpr);
    if (overlay.height !== Math.round(h * dpr)) overlay.height = Math.round(h * dpr);
    invalidate("overlay");
  }
  img.addEventListener("load", () => {
    if (img.naturalWidth !== cam.size[2] || img.naturalHeight !== cam.size[3]) placeImage();
  });
  if (window.ResizeObserver) new ResizeObserver(placeImage).observe($("camera-box"));

  function onDetections(d) {
    if (!Array.isArray(d.detections)) return;
    cam.det = d;
    cam.detAt = performance.now();
    invalidate("overlay");
  }

  // Boxes scaled from the detector's frame size to the displayed size, labelled.
  function drawOverlay() {
    const dpr = window.devicePixelRatio || 1;
    const [w, h, nw, nh] = cam.size;
    const c = overlayCtx;
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.clearRect(0, 0, w, h);
    let count = 0;
    const d = cam.det;
    if (d && cam.shown && w > 0 && h > 0) {
      const sx = w / (num(d.frame_width) || nw), sy = h / (num(d.frame_height) || nh);
      c.font = "11px system-ui, sans-serif";
      c.textBaseline = "top";
      for (const det of d.detections) {
        const b = isObj(det) && isObj(det.bbox) ? det.bbox : {};
        if ([b.x, b.y, b.width, b.height].some((v) => num(v) === null)) continue;
        const label = str(det.label, "?"), conf = num(det.confidence);
        const x = b.x * sx, y = b.y * sy;
        c.strokeStyle = c.fillStyle = PALETTE[hue(label)];
        c.lineWidth = 2;
        c.strokeRect(x, y, b.width * sx, b.height * sy);
        const text = conf === null ? label : `${label} ${Math.round(conf * 100)}%`;
        // The label above the box (inside it at the top edge), kept within the frame.
        const tw = c.measureText(text).width + 6, ty = y >= 15 ? y - 15 : y;
        const tx = clamp(x - 1, 0, Math.max(0, w - tw));
        c.fillRect(tx, ty, tw, 15);
        c.fillStyle = "#0b0f14";
        c.fillText(text, tx + 3, ty + 2);
        count += 1;
      }
    }
    overlay.dataset.boxes = String(count);
  }

  function onClassification(d) {
    setText($("classification"), str(d.label) || "–");
    const conf = num(d.confidence);
    setText($("classification-conf"), conf === null ? "" : `${(conf * 100).toFixed(1)} %`);
    const list = $("classification-top");
    list.textContent = "";
    for (const k of arr(d.top_k).filter(isObj).slice(0, 3)) {
      const p = clamp(num(k.confidence, 0), 0, 1);
      const li = list.appendChild(el("li"));
      li.append(el("span", "lbl", str(k.label, "?")), el("span", "pct", `${Math.round(p * 100)}%`));
      const fill = li.appendChild(el("span", "bar")).appendChild(el("span", "fill"));
      fill.style.width = `${(p * 100).toFixed(1)}%`; // CSSOM, which the CSP allows
    }
  }

  // ------------------------------------------------------------------ topics & echo
  const ECHO_SHOWN = 4096; // characters of an echo shown
  const topicsBody = document.querySelector("#topics tbody");
  const echoEl = $("echo");
  const topics = { rows: new Map(), echo: null };

  function markEchoed() {
    for (const [name, row] of topics.rows) {
      row.tr.classList.toggle("selected", name === topics.echo);
      row.tr.setAttribute("aria-selected", name === topics.echo ? "true" : "false");
    }
  }

  function onTopics(m) {
    if (!Array.isArray(m.topics)) return;
    const seen = new Set();
    const names = (v) => arr(v).filter((p) => typeof p === "string").join(", ");
    for (const t of m.topics) {
      if (!isObj(t) || typeof t.topic !== "string" || !t.topic || seen.has(t.topic)) continue;
      seen.add(t.topic);
      let row = topics.rows.get(t.topic);
      if (!row) {
        const tr = el("tr");
        tr.dataset.topic = t.topic;
        tr.tabIndex = 0;
        row = { tr, hz: el("td", "num"), pubs: el("td", "who"), subs: el("td", "who") };
        tr.append(el("td", "topic", t.topic), row.hz, row.pubs, row.subs);
        topics.rows.set(t.topic, row);
      }
      setText(row.hz, fixed(t.hz, 1));
      for (const [cell, who] of [[row.pubs, names(t.publishers)], [row.subs, names(t.subscribers)]]) {
        setText(cell, who || "–");
        cell.title = who;
      }
      topicsBody.appendChild(row.tr);
    }
    for (const [name, row] of topics.rows) {
      if (!seen.has(name)) { row.tr.remove(); topics.rows.delete(name); }
    }
    markEchoed();
    $("topics-empty").classList.toggle("hidden", topics.rows.size > 0);
  }

  // A click on the echoed topic stops the echo; on another, switches to it.
  function toggleEcho(topic) {
    topics.echo = topics.echo === topic ? null : topic;
    send({ type: "echo", topic: topics.echo });
    markEchoed();
    setText($("echo-meta"), topics.echo || "");
    setText(echoEl, topics.echo ? `waiting for ${topics.echo}…` : "no topic echoed");
    echoEl.classList.add("idle");
  }

  topicsBody.addEventListener("click", (e) => {
    const tr = e.target.closest("tr[data-topic]");
    if (tr) toggleEcho(tr.dataset.topic);
  });
  topicsBody.addEventListener("keydown", (e) => {
    const tr = e.target.closest("tr[data-topic]");
    if (tr && (e.key === "Enter" || e.key === " ")) { e.preventDefault(); toggleEcho(tr.dataset.topic); }
  });

  function onEcho(m) {
    if (!topics.echo || m.topic !== topics.echo) return;
    let text;
    try { text = JSON.stringify(m.data === undefined ? null : m.data, null, 2); } catch (_) { text = "?"; }
    if (text.length > ECHO_SHOWN) {
      text = text.slice(0, ECHO_SHOWN) + `\n… (${text.length} characters, the first ${ECHO_SHOWN} shown)`;
    }
    const meta = [topics.echo];
    if (str(m.publisher)) meta.push(`from ${m.publisher}`);
    if (num(m.seq) !== null) meta.push(`seq ${m.seq}`);
    setText($("echo-meta"), meta.join(" · "));
    setText(echoEl, text);
    echoEl.classList.remove("idle");
  }

  // ------------------------------------------------------------------ logs
  const LOG_KEEP = 5000; // lines kept in memory, so that the node filter can look back
  const LOG_DOM = 1000; // lines in the DOM at most
  const LEVEL_RE = /\b(ERROR|WARN|WARNING|INFO|DEBUG|TRACE)\b/;
  const logsEl = $("logs");
  const logSelect = $("log-node");
  const logs = { store: [], dropped: 0, follow: true };

  function logLine(rec) {
    const div = el("div", "ln " + rec.level);
    if (rec.level === "drop") {
      div.textContent = rec.text;
    } else {
      const n = el("span", "ln-node n" + hue(rec.node), rec.node);
      n.title = rec.node;
      div.append(n, el("span", "ln-text", rec.text));
    }
    return div;
  }

  const logShown = (rec) => rec.level === "drop" || !logSelect.value || rec.node === logSelect.value;

  // Appends records to the pane, trimming it, and follows the bottom unless scrolled up.
  function appendLogs(recs) {
    const frag = document.createDocumentFragment();
    for (const r of recs) if (logShown(r)) frag.appendChild(logLine(r));
    logsEl.appendChild(frag);
    while (logsEl.childElementCount > LOG_DOM) logsEl.firstElementChild.remove();
    if (logs.follow) logsEl.scrollTop = logsEl.scrollHeight;
  }
  // Judged on scroll events, not at each append: the pane's size changes with the node table.
  logsEl.addEventListener("scroll", () => {
    logs.follow = logsEl.scrollHeight - logsEl.scrollTop - logsEl.clientHeight < 30;
  });

  function onLogs(m) {
    const recs = [];
    const dropped = num(m.dropped, 0);
    if (dropped > 0) { // counted per message (since the last one) by the server
      logs.dropped += dropped;
      recs.push({ node: "", text: `… ${dropped} line${dropped === 1 ? "" : "s"} dropped`, level: "drop" });
      setText($("logs-dropped"), `${logs.dropped} lines dropped`);
    }
    for (const l of arr(m.lines)) {
      if (!Array.isArray(l) || typeof l[1] !== "string") continue;
      const text = l[1].replace(/^\s+/, "");
      const lv = LEVEL_RE.exec(text.slice(0, 80));
      const level = lv ? (lv[1] === "WARNING" ? "warn" : lv[1].toLowerCase()) : "";
      recs.push({ node: str(l[0]), text, level });
    }
    if (!recs.length) return;
    logs.store.push(...recs);
    if (logs.store.length > LOG_KEEP) logs.store.splice(0, logs.store.length - LOG_KEEP);
    appendLogs(recs);
  }

  function resetLogs() {
    logs.store = [];
    logs.dropped = 0;
    setText($("logs-dropped"), "");
    logsEl.textContent = "";
  }

  // One option per node of the table; a selected node that left the table stays selected.
  function updateLogNodeOptions() {
    const selected = logSelect.value;
    const want = nodeNames.includes(selected) || !selected ? nodeNames : [...nodeNames, selected];
    if ([...logSelect.options].slice(1).map((o) => o.value).join("\n") === want.join("\n")) return;
    while (logSelect.options.length > 1) logSelect.remove(1);
    for (const name of want) logSelect.add(new Option(name, name));
    logSelect.value = selected;
  }

  logSelect.addEventListener("change", () => {
    logsEl.textContent = "";
    logs.follow = true;
    appendLogs(logs.store.filter(logShown).slice(-LOG_DOM));
  });

  // ------------------------------------------------------------------ teleop
  const LINEAR = 0.3; // m/s, as the terminal dashboard
  const ANGULAR = 1.0; // rad/s
  const KEYS = { w: "forward", arrowup: "forward", s: "back", arrowdown: "back",
    a: "left", arrowleft: "left", d: "right", arrowright: "right" };
  const CODES = { KeyW: "forward", KeyS: "back", KeyA: "left", KeyD: "right" }; // other layouts
  const pad = $("pad");
  // What is held: keys by code, pad buttons by pointer id ("click" for a keyboard press).
  const drive = { keys: new Map(), pointers: new Map(), timer: 0, pulse: 0 };
  const teleop = { status: null };

  const held = () => new Set([...drive.keys.values(), ...drive.pointers.values()]);

  function driveCommand(dirs) {
    if (dirs.has("stop")) return [0, 0];
    const lin = (dirs.has("forward") ? 1 : 0) - (dirs.has("back") ? 1 : 0);
    const ang = (dirs.has("left") ? 1 : 0) - (dirs.has("right") ? 1 : 0);
    return [lin * LINEAR, ang * ANGULAR];
  }

  function sendDrive() {
    const [linear, angular] = driveCommand(held());
    send({ type: "drive", linear, angular });
  }

  // After every change of what is held: sends at once and then every 100 ms; one zero when
  // the last input is let go.
  function driveChanged() {
    const dirs = held();
    for (const b of pad.querySelectorAll("button[data-drive]")) {
      b.classList.toggle("held", dirs.has(b.dataset.drive));
    }
    if (dirs.size) {
      sendDrive();
      if (!drive.timer) drive.timer = setInterval(sendDrive, 100);
      const [l, a] = driveCommand(dirs);
      setText($("drive-cmd"), `sending ${signed(l)} m/s ${signed(a)} rad/s`);
    } else if (drive.timer) {
      clearInterval(drive.timer);
      drive.timer = 0;
      send({ type: "drive", linear: 0, angular: 0 });
      setText($("drive-cmd"), "");
    }
  }

  // Lets everything go. The zero goes only if something was held: a zero is a live command
  // that would override an autonomous source for teleop's timeout.
  function stopDriving(sendZero = true) {
    drive.keys.clear();
    drive.pointers.clear();
    clearTimeout(drive.pulse);
    if (!sendZero) { clearInterval(drive.timer); drive.timer = 0; }
    driveChanged();
  }

  const typing = (t) => t instanceof Element && !!t.closest("input, select, textarea, [contenteditable]");

  window.addEventListener("keydown", (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || typeof e.key !== "string") return;
    const dir = KEYS[e.key.toLowerCase()] || CODES[e.code];
    if (!dir || typing(e.target) || typing(document.activeElement)) return;
    e.preventDefault(); // arrows would scroll the panels
    if (e.repeat) return;
    drive.keys.set(e.code || e.key.toLowerCase(), dir);
    driveChanged();
  });
  window.addEventListener("keyup", (e) => {
    if (drive.keys.delete(e.code || str(e.key).toLowerCase())) driveChanged();
  });
  window.addEventListener("blur", () => stopDriving());
  document.addEventListener("visibilitychange", () => { if (document.hidden) stopDriving(); });

  // Pointer events, so that a finger holds a button as a mouse does.
  pad.addEventListener("pointerdown", (e) => {
    const b = e.target.closest("button[data-drive]");
    if (!b || e.button !== 0) return;
    e.preventDefault();
    try { b.setPointerCapture(e.pointerId); } catch (_) { /* a synthetic pointer */ }
    drive.pointers.set(e.pointerId, b.dataset.drive);
    driveChanged();
  });
  const letGo = (e) => { if (drive.pointers.delete(e.pointerId)) driveChanged(); };
  for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) pad.addEventListener(type, letGo);
  // A click that no pointer made (detail 0: Enter/Space on a focused button, or
  // element.click()) is a press of 300 ms.
  pad.addEventListener("click", (e) => {
    const b = e.target.closest("button[data-drive]");
    if (!b || e.detail !== 0) return;
    drive.pointers.set("click", b.dataset.drive);
    driveChanged();
    clearTimeout(drive.pulse);
    drive.pulse = setTimeout(() => { drive.pointers.delete("click"); driveChanged(); }, 300);
  });
  pad.addEventListener("contextmenu", (e) => e.preventDefault());

  $("estop").addEventListener("click", () => send({ type: "estop", engaged: true }));
  $("estop-release").addEventListener("click", () => send({ type: "estop", engaged: false }));

  function onTeleopStatus(d) {
    teleop.status = d;
    renderTeleopStatus();
  }

  // Who drives and the e-stop, from /teleop/status; teleop's absence from the node table.
  function renderTeleopStatus() {
    const running = nodeNames.some((n) => shortName(n) === "teleop");
    const s = teleop.status;
    const estop = running && !!s && s.estop === true;
    const st = $("teleop-status");
    setText(st, !running ? "teleop is not running in this mode" : !s ? "waiting for /teleop/status…"
      : `${str(s.active) || "nobody"} drives · e-stop ${estop ? "ENGAGED" : "released"}`);
    st.classList.toggle("estop", estop);
    $("estop").classList.toggle("engaged", estop);
    const out = s && isObj(s.output) ? s.output : {};
    const lines = arr(s && s.sources).filter(isObj)
      .map((x) => `${str(x.name, "?")} (priority ${num(x.priority, 0)})${x.live ? " live" : ""}`);
    if (num(out.linear) !== null) {
      lines.unshift(`teleop sends ${signed(out.linear)} m/s ${signed(num(out.angular, 0))} rad/s`);
    }
    st.title = lines.join("\n");
  }

  function onOdom(d) {
    if (num(d.linear_vel) !== null) setText($("odom-speed"), d.linear_vel.toFixed(3));
  }

  // ------------------------------------------------------------------ dispatch & start
  const TOPIC_HANDLERS = {
    "/behavior/status": onBehavior,
    "/sim/state": onSimState,
    "/scan": onScan,
    "/odom": onOdom,
    "/teleop/status": onTeleopStatus,
    "/vision/classification": onClassification,
    "/vision/object/detections": onDetections,
  };
  function onTopic(m) {
    if (typeof m.topic === "string" && has(TOPIC_HANDLERS, m.topic) && isObj(m.data)) {
      TOPIC_HANDLERS[m.topic](m.data);
    }
  }
  const HANDLERS = { hello: onHello, mode: onMode, nodes: onNodes, logs: onLogs, topic: onTopic,
    camera: onCamera, topics: onTopics, echo: onEcho, note: onNote };

  window.addEventListener("resize", () => {
    if ((window.devicePixelRatio || 1) !== arena.dpr) { sizeArena(); invalidate("arena"); }
    invalidate("tree");
    placeImage();
  });

  document.body.dataset.connected = "0";
  setupArena(null, [320, 320]);
  resetTree();
  connect();
})();
