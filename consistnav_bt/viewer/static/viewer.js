/* ConsistNav-BT snapshot viewer (docs/viewer.md).
 *
 * Plain JavaScript, no library, no build step: this file is inlined into every page that
 * `consistnav-bt view` writes. The data model is two functions:
 *
 *   viewer.appendTick(record)   fold one tick record in (a snapshot tick line: tick, step,
 *                               state, action, status, changed, removed, view); returns its index
 *   viewer.renderTick(n)        show tick n: the tree's statuses, the state, the blackboard,
 *                               the candidates, the map and the camera frame
 *
 * so a page built from a file and a live feed (which pushes the same records as they
 * happen) share everything. Derived indexes (each key's changes, poses, markers, map deltas)
 * are built in appendTick, so renderTick costs the same at any tick.
 *
 * This file holds the data model, the page's frame, the timeline and the keys; panels.js
 * (tree, blackboard, candidates, node details) and map.js (map, camera) add their methods to
 * the same Viewer. The page inlines the three in that order.
 */
(function () {
  "use strict";

  var STATUS_NAMES = { S: "SUCCESS", F: "FAILURE", R: "RUNNING", I: "INVALID", ".": "NOT_TICKED" };
  var STATUS_MARKS = { S: "\u2713", F: "\u2715", R: "*", I: "-", ".": "" };
  var KIND_SYMBOLS = {
    sequence_with_memory: "{-}", sequence_without_memory: "[-]",
    selector_with_memory: "{o}", selector_without_memory: "[o]",
    parallel: "/_/", decorator: "-^-", behaviour: "-->"
  };
  var KNOWN_STATES = ["SEARCH", "SUSPECT", "APPROACH", "VERIFY", "FINAL_APPROACH", "SUCCESS", "FAILOVER"];
  var MARKER_KINDS = [
    ["state", "state change"], ["failover", "failover"], ["guard", "guard event"],
    ["collision", "collision"], ["stop", "STOP"], ["when", "--when match"]
  ];
  var TIER_COLOURS = { low: "#8a94a6", medium: "#e39b2d", high: "#2e9d4f" };
  var MAP_COLOURS = [[214, 218, 224], [255, 255, 255], [52, 58, 70]]; // unknown, free, occupied
  var KEYFRAME_EVERY = 32;
  var REMOVED = { removed: true };

  // -- small helpers ------------------------------------------------------------------------
  function el(tag, attrs, children) {
    var e = document.createElement(tag);
    if (attrs) {
      for (var k in attrs) {
        if (!Object.prototype.hasOwnProperty.call(attrs, k)) continue;
        var v = attrs[k];
        if (v === null || v === undefined || v === false) continue;
        if (k === "text") e.textContent = v;
        else if (k === "className") e.className = v;
        else if (k.slice(0, 2) === "on") e.addEventListener(k.slice(2), v);
        else e.setAttribute(k, v === true ? "" : String(v));
      }
    }
    (children || []).forEach(function (c) {
      if (c === null || c === undefined) return;
      e.appendChild(typeof c === "string" ? document.createTextNode(c) : c);
    });
    return e;
  }
  function stateClass(state) {
    if (state === null || state === undefined) return "state-none";
    var s = String(state);
    if (KNOWN_STATES.indexOf(s) >= 0) return "state-" + s;
    return "state-other";
  }
  function json(v) {
    try { return JSON.stringify(v); } catch (e) { return String(v); }
  }
  function isArraySummary(v) { return v && typeof v === "object" && !Array.isArray(v) && v.$type === "ndarray"; }
  function isListSummary(v) { return v && typeof v === "object" && !Array.isArray(v) && v.$type === "list"; }
  /** A summary on one line, as `replay` prints it. */
  function formatValue(v) {
    if (v === REMOVED) return "(removed)";
    if (v === undefined) return "(unset)";
    if (isArraySummary(v)) {
      var t = (v.dtype || "?") + "[" + (v.shape || []).join(", ") + "]";
      ["min", "max", "mean"].forEach(function (s) { if (s in v) t += " " + s + " " + v[s]; });
      var notes = [];
      if (v.sampled) notes.push("sampled");
      if (v.nonfinite) notes.push(v.nonfinite + " non-finite");
      return notes.length ? t + " (" + notes.join(", ") + ")" : t;
    }
    if (isListSummary(v)) {
      return "list of " + v.len + ": [" + (v.head || []).map(json).join(", ") + ", ..., " +
        (v.tail || []).map(json).join(", ") + "]";
    }
    if (v && typeof v === "object" && !Array.isArray(v)) {
      var keys = Object.keys(v);
      if (keys.length === 1 && keys[0] === "$type") return "<" + v.$type + ">";
      if (v.snapshot && typeof v.snapshot === "object" && Array.isArray(v.snapshot.rows)) {
        return "<" + v.$type + "> " + (v.snapshot.size !== undefined ? v.snapshot.size + " rows" : "") +
          " (see Candidates)";
      }
    }
    return json(v);
  }
  function clip(text, n) { return text.length > n ? text.slice(0, n - 3) + "..." : text; }
  /** Index of the last entry of the sorted array `ticks` that is <= n, or -1. */
  function lastAtOrBefore(ticks, n) {
    var lo = 0, hi = ticks.length - 1, ans = -1;
    while (lo <= hi) {
      var mid = (lo + hi) >> 1;
      if (ticks[mid] <= n) { ans = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return ans;
  }
  function b64bytes(text) {
    var bin = atob(text), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  /** A change list: the ticks at which something changed, and the values. */
  function Track() { this.ticks = []; this.values = []; }
  Track.prototype.push = function (tick, value) {
    var n = this.ticks.length;
    if (n && this.ticks[n - 1] === tick) { this.values[n - 1] = value; return; }
    this.ticks.push(tick); this.values.push(value);
  };
  Track.prototype.at = function (n) {
    var i = lastAtOrBefore(this.ticks, n);
    return i < 0 ? undefined : this.values[i];
  };
  Track.prototype.indexAt = function (n) { return lastAtOrBefore(this.ticks, n); };
  // -- the viewer -----------------------------------------------------------------------------
  /**
   * new Viewer(root, data): build the page's frame for `data` (the page data without ticks:
   * header, title, file, warning, when); then appendTick each record, then renderTick.
   */
  function Viewer(root, data) {
    this.root = root;
    this.data = data;
    this.header = data.header || {};
    this.nodes = (this.header.tree && this.header.tree.nodes) || [];
    this.recording = this.header.recording || { frames: false };
    this.ticks = [];
    this.current = -1;
    this.lastRenderMs = 0;
    this.tracks = Object.create(null);      // blackboard key -> Track of summaries
    this.viewTracks = {                      // view part -> Track
      frame: new Track(), frontiers: new Track(), candidates: new Track(), grid: new Track()
    };
    this.mapDeltas = [];                     // per tick: a view.map rectangle or null
    this.mapKeys = Object.create(null);      // keyframe tick -> Uint8Array
    this.mapBox = null;                      // [r0, c0, r1, c1] over every delta
    this.poses = [];                         // per tick: [x, y, theta] or null
    this.markers = [];                       // {tick, kind, label}
    this.whenTicks = (data.when && data.when.ticks) || [];
    this.hiddenKinds = Object.create(null);
    this.runs = [];                          // [state, first, last]
    this.bounds = null;                      // world [x0, y0, x1, y1]
    this.ranCount = new Int32Array(this.nodes.length);
    this.selected = null;
    this.sort = { key: "pi", dir: -1 };
    this._collided = false;
    this._pose = null;
    this._timelineDirty = true;
    this._candKey = null;
    this._bbRows = Object.create(null);
    this._bbKeys = [];
    this._build();
  }
  Viewer.prototype._build = function () {
    var self = this, root = this.root;
    root.textContent = "";
    var meta = this.header.meta || {};
    var metaText = Object.keys(meta).map(function (k) { return k + " " + formatValue(meta[k]); }).join("  \u00b7  ");
    this.tickInput = el("input", { type: "number", id: "tick-input", min: 0, value: 0, "aria-label": "tick",
      oninput: function () { var v = parseInt(self.tickInput.value, 10); if (!isNaN(v)) self.renderTick(v); } });
    this.tickTotal = el("span", { id: "tick-total", text: "/ 0" });
    this.stepOut = el("span", { id: "now-step", className: "mono" });
    this.stateOut = el("span", { id: "now-state", className: "chip state-none" });
    this.actionOut = el("span", { id: "now-action", className: "mono" });
    this.ranOut = el("span", { id: "now-ran", className: "muted" });
    root.appendChild(el("header", { className: "top" }, [
      el("h1", { text: this.data.title || "snapshot" }),
      el("div", { className: "meta muted", text: metaText + (this.data.file ? "  \u00b7  " + this.data.file : "") })
    ]));
    this.banner = el("div", { id: "banner", className: "banner", role: "alert", hidden: true });
    if (this.data.warning) this.setBanner(this.data.warning);
    root.appendChild(this.banner);

    // the timeline
    this.markerLayer = el("div", { id: "markers", className: "markers" });
    this.band = el("div", { id: "band", className: "band", title: "executive state per tick" });
    this.cursor = el("div", { id: "cursor", className: "cursor" });
    this.scrub = el("input", { type: "range", id: "scrub", min: 0, max: 0, value: 0, step: 1, "aria-label": "tick",
      oninput: function () { self.renderTick(parseInt(self.scrub.value, 10)); } });
    var bandWrap = el("div", { className: "band-wrap", onclick: function (ev) {
      if (ev.target.classList.contains("marker")) return;
      var r = self.band.getBoundingClientRect();
      var n = self.ticks.length;
      if (!n) return;
      self.renderTick(Math.min(n - 1, Math.max(0, Math.floor((ev.clientX - r.left) / r.width * n))));
    } }, [this.markerLayer, this.band, this.cursor]);
    var legend = el("div", { className: "legend" });
    MARKER_KINDS.forEach(function (k) {
      if (k[0] === "when" && !self.data.when) return;
      var box = el("input", { type: "checkbox", checked: true, "data-kind": k[0], onchange: function () {
        self.hiddenKinds[k[0]] = !box.checked; self._timelineDirty = true; self._drawTimeline();
      } });
      legend.appendChild(el("label", { className: "legend-item" }, [box, el("span", { className: "mk kind-" + k[0] }),
        k[1] + (k[0] === "when" ? " " + self.data.when.expr : "")]));
    });
    var stateLegend = el("div", { className: "legend" });
    KNOWN_STATES.forEach(function (s) {
      stateLegend.appendChild(el("span", { className: "legend-item" }, [el("span", { className: "sw " + stateClass(s) }), s]));
    });
    root.appendChild(el("section", { className: "timeline", "aria-label": "timeline" }, [
      el("div", { className: "now" }, [
        el("label", {}, ["tick ", this.tickInput]), this.tickTotal,
        el("span", {}, ["step ", this.stepOut]), el("span", {}, ["state ", this.stateOut]),
        el("span", {}, ["action ", this.actionOut]), this.ranOut
      ]),
      bandWrap, this.scrub, legend, stateLegend,
      el("div", { className: "keys muted", text: "keys: \u2190 \u2192 one tick \u00b7 shift+\u2190 \u2192 or PgUp/PgDn ten \u00b7 n / p next / previous marker \u00b7 Home / End first / last tick" })
    ]));

    // the tree and the panels
    this.treeBox = el("ul", { id: "tree", className: "tree", role: "tree" });
    this.rows = [];
    this.items = [];
    if (this.nodes.length) this.treeBox.appendChild(this._node(0, 0));
    var treeTools = el("div", { className: "tools" }, [
      el("button", { type: "button", text: "expand all", onclick: function () { self.foldAll(false); } }),
      el("button", { type: "button", text: "collapse all", onclick: function () { self.foldAll(true); } }),
      el("button", { type: "button", text: "fold what did not run", onclick: function () { self.foldNotTicked(); } })
    ]);
    this.details = el("div", { id: "details", className: "details" }, [el("p", { className: "muted", text: "Click a node to see its params and blackboard keys." })]);
    var left = el("section", { className: "panel tree-panel", "aria-label": "tree" }, [
      el("h2", { text: "Tree" }), treeTools, this.treeBox, el("h2", { text: "Node" }), this.details]);

    this.canvas = el("canvas", { id: "map", width: 440, height: 440, "aria-label": "top-down map" });
    this.mapNote = el("p", { id: "map-note", className: "muted" });
    var mapLegend = el("div", { className: "legend small" }, [
      el("span", { className: "legend-item" }, [el("span", { className: "dot", style: "background:" + TIER_COLOURS.low }), "low"]),
      el("span", { className: "legend-item" }, [el("span", { className: "dot", style: "background:" + TIER_COLOURS.medium }), "medium"]),
      el("span", { className: "legend-item" }, [el("span", { className: "dot", style: "background:" + TIER_COLOURS.high }), "high tier"]),
      el("span", { className: "legend-item" }, [el("span", { className: "sq frontier" }), "frontier"]),
      el("span", { className: "legend-item" }, [el("span", { className: "sq subgoal" }), "subgoal"]),
      el("span", { className: "legend-item" }, [el("span", { className: "sq dock" }), "docking point"]),
      el("span", { className: "legend-item" }, [el("span", { className: "sq path" }), "trajectory"])
    ]);
    this.frameImg = el("img", { id: "frame", alt: "camera frame", hidden: true });
    this.boxLayer = el("div", { id: "boxes", className: "boxes" });
    this.frameNote = el("p", { id: "frame-note", className: "muted" });
    var cam = el("div", { className: "camera" }, [this.frameImg, this.boxLayer]);
    var views = el("section", { className: "panel views" }, [
      el("div", { className: "mapbox" }, [el("h2", { text: "Map" }), this.canvas, mapLegend, this.mapNote]),
      el("div", { className: "cambox" }, [el("h2", { text: "Camera" }), cam, this.frameNote])
    ]);
    this.bbFilter = el("input", { type: "search", id: "bb-filter", placeholder: "filter keys", "aria-label": "filter keys",
      oninput: function () { self._renderBlackboard(self.current, true); } });
    this.bbBody = el("tbody", { id: "bb-body" });
    var bb = el("section", { className: "panel", "aria-label": "blackboard" }, [
      el("h2", {}, ["Blackboard ", el("span", { className: "muted small", text: "(highlighted: changed at this tick)" })]),
      this.bbFilter,
      el("table", { id: "blackboard", className: "kv" }, [
        el("thead", {}, [el("tr", {}, [el("th", { text: "key" }), el("th", { text: "value" }), el("th", { text: "before" })])]),
        this.bbBody])
    ]);
    this.candCaption = el("p", { id: "cand-caption", className: "muted" });
    this.candTable = el("table", { id: "candidates", className: "grid" });
    var cands = el("section", { className: "panel", "aria-label": "candidates" }, [
      el("h2", { text: "Candidate memory" }), this.candCaption, el("div", { className: "scroll" }, [this.candTable])]);
    root.appendChild(el("main", { className: "body" }, [left, el("div", { className: "right" }, [views, cands, bb])]));
    this._keys();
  };
  Viewer.prototype.setBanner = function (text) {
    this.banner.hidden = !text;
    this.banner.textContent = text ? "Damaged or incomplete snapshot: " + text + ". The page shows the ticks it holds." : "";
  };
  // -- appendTick: fold one record into the indexes ----------------------------------------------
  Viewer.prototype.appendTick = function (rec) {
    var t = this.ticks.length;
    this.ticks.push(rec);
    var prev = t ? this.ticks[t - 1] : null;
    var changed = rec.changed || {};
    for (var key in changed) {
      if (!Object.prototype.hasOwnProperty.call(changed, key)) continue;
      (this.tracks[key] || (this.tracks[key] = new Track())).push(t, changed[key]);
    }
    (rec.removed || []).forEach(function (key) {
      (this.tracks[key] || (this.tracks[key] = new Track())).push(t, REMOVED);
    }, this);
    var status = rec.status || "";
    for (var i = 0; i < status.length && i < this.ranCount.length; i++) if (status.charCodeAt(i) !== 46) this.ranCount[i]++;
    // the pose (for the trajectory)
    if ("/obs/pose" in changed && Array.isArray(changed["/obs/pose"])) this._pose = changed["/obs/pose"];
    this.poses.push(this._pose);
    if (this._pose) this._grow(this._pose[0], this._pose[1]);
    // the view
    var view = rec.view || {};
    if (view.frame) this.viewTracks.frame.push(t, { frame: view.frame, boxes: view.boxes || [], tick: t });
    if (view.frontiers) { this.viewTracks.frontiers.push(t, view.frontiers); this._growRows(view.frontiers, 0, 1); }
    if (view.candidates) {
      // the whole table ("full"), then the rows that changed: fold them into a table per change
      // (rows are kept at the index of their id, so the next change can replace them)
      var part = view.candidates, before = t ? this.viewTracks.candidates.at(t - 1) : undefined;
      var fresh = part.full || !before;
      var table = { size: part.size, columns: fresh ? part.columns || [] : before.columns,
        rows: fresh ? [] : before.rows.slice() };
      (part.rows || []).forEach(function (r) { if (Array.isArray(r) && r[0] >= 0) table.rows[r[0]] = r; });
      this.viewTracks.candidates.push(t, table);
      this._growRows(part.rows || [], 1, 2);
    }
    if (view.grid) { this.viewTracks.grid.push(t, view.grid); this.mapKeys = Object.create(null); this.mapBox = null; }
    this.mapDeltas.push(view.map || null);
    if (view.map) this._growMap(view.map);
    if (!view.candidates && changed["/memory/pcm"] && changed["/memory/pcm"].snapshot) {
      var snap = changed["/memory/pcm"].snapshot, cols = snap.columns || [];
      this._growRows(snap.rows || [], cols.indexOf("x"), cols.indexOf("y"));
    }
    // the state band and the markers
    var runs = this.runs, last = runs[runs.length - 1];
    if (last && last[0] === rec.state) last[2] = t; else runs.push([rec.state, t, t]);
    if (prev && prev.state !== rec.state) {
      this.markers.push({ tick: t, kind: rec.state === "FAILOVER" ? "failover" : "state",
        label: prev.state + " \u2192 " + rec.state });
    }
    if (t > 0 && "/guard/events" in changed) {
      var ev = lastItem(changed["/guard/events"]);
      this.markers.push({ tick: t, kind: "guard", label: ev ? "guard " + (ev.guard || "") + " " + (ev.event || "") : "guard event" });
    }
    if ("/obs/collided" in changed) this._collided = changed["/obs/collided"] === true;
    if (this._collided) this.markers.push({ tick: t, kind: "collision", label: "collision (the last FORWARD did not move)" });
    if (rec.action === "STOP") this.markers.push({ tick: t, kind: "stop", label: "STOP" });
    if (this.whenTicks.indexOf(t) >= 0) this.markers.push({ tick: t, kind: "when", label: "--when " + this.data.when.expr });
    this._timelineDirty = true;
    return t;
  };
  function lastItem(summary) {
    if (Array.isArray(summary)) return summary.length ? summary[summary.length - 1] : null;
    if (isListSummary(summary)) { var tail = summary.tail || []; return tail.length ? tail[tail.length - 1] : null; }
    return null;
  }
  Viewer.prototype._grow = function (x, y) {
    if (typeof x !== "number" || typeof y !== "number" || !isFinite(x) || !isFinite(y)) return;
    var b = this.bounds;
    if (!b) this.bounds = [x, y, x, y];
    else { if (x < b[0]) b[0] = x; if (y < b[1]) b[1] = y; if (x > b[2]) b[2] = x; if (y > b[3]) b[3] = y; }
  };
  Viewer.prototype._growRows = function (rows, ix, iy) {
    if (ix < 0 || iy < 0) return;
    for (var i = 0; i < rows.length; i++) this._grow(rows[i][ix], rows[i][iy]);
  };
  Viewer.prototype._growMap = function (d) {
    var b = this.mapBox, r1 = d[0] + d[2], c1 = d[1] + d[3];
    if (!b) this.mapBox = [d[0], d[1], r1, c1];
    else { b[0] = Math.min(b[0], d[0]); b[1] = Math.min(b[1], d[1]); b[2] = Math.max(b[2], r1); b[3] = Math.max(b[3], c1); }
    var g = this.viewTracks.grid.at(this.ticks.length - 1);
    if (g) {
      this._grow(g.origin[0] + d[1] * g.cell, g.origin[1] + d[0] * g.cell);
      this._grow(g.origin[0] + c1 * g.cell, g.origin[1] + r1 * g.cell);
    }
  };
  // -- lookups (the map's, mapAt, is in map.js; the candidates', candidatesAt, in panels.js) --------
  /** The summary of `key` after tick n (undefined if never written, REMOVED if removed). */
  Viewer.prototype.valueAt = function (key, n) {
    var tr = this.tracks[key];
    return tr ? tr.at(n) : undefined;
  };
  /** The blackboard after tick n: {key: summary}. */
  Viewer.prototype.blackboardAt = function (n) {
    var out = {};
    for (var key in this.tracks) {
      var v = this.tracks[key].at(n);
      if (v !== undefined && v !== REMOVED) out[key] = v;
    }
    return out;
  };
  // -- renderTick -----------------------------------------------------------------------------------
  Viewer.prototype.renderTick = function (n) {
    var t0 = performance.now();
    var count = this.ticks.length;
    if (this._timelineDirty) this._drawTimeline();
    if (!count) { this.current = -1; this._renderEmpty(); return; }
    n = Math.max(0, Math.min(count - 1, n | 0));
    this.current = n;
    var rec = this.ticks[n];
    this._renderNow(rec, n);
    this._renderTree(rec);
    this._renderBlackboard(n, false);
    this._renderCandidates(n);
    this._renderMap(n);
    this._renderFrame(n);
    if (this.selected !== null) this._renderDetails();
    this.lastRenderMs = performance.now() - t0;
    return n;
  };
  Viewer.prototype._renderEmpty = function () {
    this.tickTotal.textContent = "/ no ticks";
    this.stateOut.textContent = "-";
    this.mapNote.textContent = "No ticks: nothing to draw.";
    this.frameNote.textContent = "No ticks.";
  };
  Viewer.prototype._renderNow = function (rec, n) {
    var count = this.ticks.length;
    if (String(this.tickInput.value) !== String(n)) this.tickInput.value = n;
    this.tickInput.max = count - 1;
    this.scrub.max = count - 1;
    this.scrub.value = n;
    this.tickTotal.textContent = "/ " + (count - 1);
    this.stepOut.textContent = rec.step === undefined ? "-" : String(rec.step);
    this.stateOut.textContent = rec.state === null || rec.state === undefined ? "none" : String(rec.state);
    this.stateOut.className = "chip " + stateClass(rec.state);
    this.stateOut.setAttribute("data-state", String(rec.state));
    this.actionOut.textContent = rec.action === null || rec.action === undefined ? "none" : String(rec.action);
    var ran = 0, s = rec.status || "";
    for (var i = 0; i < s.length; i++) if (s.charCodeAt(i) !== 46) ran++;
    this.ranOut.textContent = ran + " of " + this.nodes.length + " nodes ran";
    this.cursor.style.left = ((n + 0.5) / count * 100) + "%";
    var ms = this.markerLayer.children;
    for (var j = 0; j < ms.length; j++) ms[j].classList.toggle("at", +ms[j].getAttribute("data-tick") === n);
  };
  // -- the timeline ---------------------------------------------------------------------------------
  Viewer.prototype._drawTimeline = function () {
    var self = this, n = this.ticks.length;
    this._timelineDirty = false;
    this.band.textContent = "";
    this.markerLayer.textContent = "";
    if (!n) return;
    this.runs.forEach(function (r) {
      self.band.appendChild(el("div", { className: "seg " + stateClass(r[0]), "data-state": String(r[0]), "data-from": r[1], "data-to": r[2],
        title: r[0] + ": ticks " + r[1] + "-" + r[2], style: "left:" + (r[1] / n * 100) + "%;width:" + ((r[2] - r[1] + 1) / n * 100) + "%" }));
    });
    this.visibleMarkers().forEach(function (m) {
      self.markerLayer.appendChild(el("button", { type: "button", className: "marker kind-" + m.kind + (m.tick === self.current ? " at" : ""),
        "data-tick": m.tick, "data-kind": m.kind, title: "tick " + m.tick + ": " + m.label, "aria-label": "tick " + m.tick + ": " + m.label,
        style: "left:" + ((m.tick + 0.5) / n * 100) + "%",
        onclick: function (ev) { ev.stopPropagation(); self.renderTick(m.tick); } }));
    });
  };
  /** The markers whose kind is shown, by tick. */
  Viewer.prototype.visibleMarkers = function () {
    var hidden = this.hiddenKinds;
    return this.markers.filter(function (m) { return !hidden[m.kind]; }).sort(function (a, b) { return a.tick - b.tick; });
  };
  /** Go to the next (dir 1) or previous (dir -1) marker's tick. */
  Viewer.prototype.jumpMarker = function (dir) {
    var ms = this.visibleMarkers(), cur = this.current, target = null;
    for (var i = 0; i < ms.length; i++) {
      var t = ms[dir > 0 ? i : ms.length - 1 - i].tick;
      if (dir > 0 ? t > cur : t < cur) { target = t; break; }
    }
    if (target !== null) this.renderTick(target);
    return target;
  };
  Viewer.prototype._keys = function () {
    var self = this;
    this._onKey = function (ev) {
      var tgt = ev.target, tag = tgt && tgt.tagName;
      if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
      if (tag === "TEXTAREA" || (tag === "INPUT" && tgt.type !== "range" && tgt.type !== "checkbox")) return;
      var n = self.ticks.length, cur = self.current, step = ev.shiftKey ? 10 : 1, handled = true;
      switch (ev.key) {
        case "ArrowRight": self.renderTick(cur + step); break;
        case "ArrowLeft": self.renderTick(cur - step); break;
        case "PageDown": self.renderTick(cur + 10); break;
        case "PageUp": self.renderTick(cur - 10); break;
        case "Home": self.renderTick(0); break;
        case "End": self.renderTick(n - 1); break;
        case "n": case "N": self.jumpMarker(1); break;
        case "p": case "P": self.jumpMarker(-1); break;
        default: handled = false;
      }
      if (handled) ev.preventDefault();
    };
    document.addEventListener("keydown", this._onKey);
  };
  /** Take the viewer off the page (its keys too), e.g. before a live page shows another episode. */
  Viewer.prototype.destroy = function () {
    document.removeEventListener("keydown", this._onKey);
    this.root.textContent = "";
  };
  /** Build the page from the page data: a viewer, every tick appended, the first one shown. */
  function boot(root, data) {
    var viewer = new Viewer(root, data);
    (data.ticks || []).forEach(function (t) { viewer.appendTick(t); });
    viewer.renderTick(0);
    window.viewer = viewer;
    window.viewerReadyMs = performance.now();  // since navigation start (the benchmark reads it)
    document.body.setAttribute("data-ready", "1");
    return viewer;
  }
  window.ConsistNavViewer = {
    Viewer: Viewer, boot: boot, formatValue: formatValue, STATUS_NAMES: STATUS_NAMES,
    // shared with panels.js and map.js, which add the panels' and the map's methods to Viewer
    util: {
      el: el, stateClass: stateClass, json: json, isArraySummary: isArraySummary, isListSummary: isListSummary,
      formatValue: formatValue, clip: clip, lastAtOrBefore: lastAtOrBefore, b64bytes: b64bytes, Track: Track,
      REMOVED: REMOVED, STATUS_NAMES: STATUS_NAMES, STATUS_MARKS: STATUS_MARKS, KIND_SYMBOLS: KIND_SYMBOLS,
      TIER_COLOURS: TIER_COLOURS, MAP_COLOURS: MAP_COLOURS, KEYFRAME_EVERY: KEYFRAME_EVERY
    }
  };
})();
