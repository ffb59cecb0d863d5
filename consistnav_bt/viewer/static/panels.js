/* ConsistNav-BT snapshot viewer: the tree, blackboard, candidate and node panels (docs/viewer.md).
 * Methods of the Viewer defined in viewer.js, which must come first in the page. */
(function () {
  "use strict";
  var NS = window.ConsistNavViewer, Viewer = NS.Viewer, U = NS.util;
  var el = U.el, formatValue = U.formatValue, clip = U.clip, lastAtOrBefore = U.lastAtOrBefore, REMOVED = U.REMOVED, STATUS_NAMES = U.STATUS_NAMES, STATUS_MARKS = U.STATUS_MARKS, KIND_SYMBOLS = U.KIND_SYMBOLS;

  Viewer.prototype._node = function (id, depth) {
    var self = this, n = this.nodes[id];
    var kids = n.children || [];
    var tog = kids.length ? el("button", { type: "button", className: "tog", "aria-label": "fold", text: "\u25be",
      onclick: function (ev) { ev.stopPropagation(); self.fold(id, !self.items[id].classList.contains("collapsed")); } }) : el("span", { className: "tog-space" });
    var title = n.type + (n.source ? "  " + n.source[0] + ":" + n.source[1] + ":" + n.source[2] : "");
    var row = el("div", { className: "row st-NOT_TICKED", id: "node-" + id, "data-id": id, "data-status": ".", title: title,
      tabindex: -1, onclick: function () { self.select(id); } }, [
      tog, el("span", { className: "kind mono", text: KIND_SYMBOLS[n.kind] || "-->" }), " ",
      el("span", { className: "name", text: n.name }), " ",
      el("span", { className: "type muted", text: n.type && n.type !== n.name ? n.type : "" }),
      el("span", { className: "mark" })
    ]);
    var li = el("li", { className: "tn", role: "treeitem", "aria-expanded": kids.length ? "true" : null }, [row]);
    this.rows[id] = row;
    this.items[id] = li;
    if (kids.length) {
      var ul = el("ul", { role: "group" });
      kids.forEach(function (c) { ul.appendChild(self._node(c, depth + 1)); });
      li.appendChild(ul);
    }
    return li;
  };

  Viewer.prototype.fold = function (id, collapsed) {
    var li = this.items[id];
    if (!li || !(this.nodes[id].children || []).length) return;
    li.classList.toggle("collapsed", collapsed);
    li.setAttribute("aria-expanded", collapsed ? "false" : "true");
  };

  Viewer.prototype.foldAll = function (collapsed) {
    for (var i = 0; i < this.nodes.length; i++) this.fold(i, collapsed && i !== 0);
  };

  Viewer.prototype.foldNotTicked = function () {
    var t = this.ticks[this.current];
    for (var i = 0; i < this.nodes.length; i++) this.fold(i, !!t && t.status.charAt(i) === ".");
  };

  Viewer.prototype._renderTree = function (rec) {
    var s = rec.status || "";
    for (var i = 0; i < this.rows.length; i++) {
      var code = s.charAt(i) || ".";
      var row = this.rows[i];
      var old = row.getAttribute("data-status");
      if (old === code) continue;
      row.setAttribute("data-status", code);
      row.classList.remove("st-" + (STATUS_NAMES[old] || "INVALID"));
      row.classList.add("st-" + (STATUS_NAMES[code] || "INVALID"));
      row.classList.toggle("ticked", code !== ".");
      row.lastChild.textContent = STATUS_MARKS[code] || "";
      this.items[i].classList.toggle("ticked", code !== ".");
    }
  };

  Viewer.prototype._renderBlackboard = function (n, force) {
    var self = this, rec = this.ticks[n];
    if (!rec) return;
    var filter = (this.bbFilter.value || "").trim().toLowerCase();
    var keys = Object.keys(this.tracks).sort();
    var changed = rec.changed || {}, removed = rec.removed || [];
    var body = this.bbBody;
    keys.forEach(function (key) {
      var v = self.tracks[key].at(n);
      var row = self._bbRows[key];
      var visible = (v !== undefined && (v !== REMOVED || removed.indexOf(key) >= 0)) && (!filter || key.toLowerCase().indexOf(filter) >= 0);
      if (!row) {
        if (!visible) return;
        row = self._bbRows[key] = { tr: el("tr", { "data-key": key }), value: undefined, prev: undefined };
        row.k = el("td", { className: "mono key", text: key });
        row.v = el("td", { className: "mono val" });
        row.p = el("td", { className: "mono was muted" });
        row.tr.appendChild(row.k); row.tr.appendChild(row.v); row.tr.appendChild(row.p);
        var at = lastAtOrBefore(self._bbKeys, key) + 1;  // keep the rows in key order
        var next = at < self._bbKeys.length ? self._bbRows[self._bbKeys[at]].tr : null;
        self._bbKeys.splice(at, 0, key);
        body.insertBefore(row.tr, next);
      }
      row.tr.hidden = !visible;
      if (!visible) return;
      var isChanged = n > 0 && (Object.prototype.hasOwnProperty.call(changed, key) || removed.indexOf(key) >= 0);
      row.tr.classList.toggle("changed", isChanged);
      if (row.value !== v || force) {
        row.value = v;
        var text = formatValue(v);
        row.v.textContent = clip(text, 240);
        row.v.title = text.length > 240 ? clip(text, 4000) : "";
      }
      var before = isChanged ? self.tracks[key].at(n - 1) : undefined;
      var beforeText = isChanged ? (before === undefined ? "(new)" : clip(formatValue(before), 120)) : "";
      if (row.prev !== beforeText) { row.prev = beforeText; row.p.textContent = beforeText; }
    });
  };

  /** The candidate table at tick n: {table, full, tick} or null. */
  Viewer.prototype.candidatesAt = function (n) {
    var vt = this.viewTracks.candidates, i = vt.indexAt(n);
    if (i >= 0) return { table: vt.values[i], full: true, tick: vt.ticks[i] };
    var tr = this.tracks["/memory/pcm"], j = tr ? tr.indexAt(n) : -1, pcm = j >= 0 ? tr.values[j] : undefined;
    if (pcm && pcm.snapshot && Array.isArray(pcm.snapshot.rows)) return { table: pcm.snapshot, full: false, tick: tr.ticks[j] };
    return null;
  };

  Viewer.prototype._renderCandidates = function (n) {
    var self = this, got = this.candidatesAt(n);
    var active = this.valueAt("/exec/active", n);
    var key = got ? got.tick + ":" + (got.full ? 1 : 0) + ":" + this.sort.key + ":" + this.sort.dir : "none";
    if (key === this._candKey) { this._markActive(active); return; }
    this._candKey = key;
    var table = this.candTable;
    table.textContent = "";
    if (!got) { this.candCaption.textContent = "No candidate memory (/memory/pcm) at this tick."; return; }
    var cols = got.table.columns || [], rows = (got.table.rows || []).slice();
    var size = got.table.size !== undefined ? got.table.size : rows.length;
    this.candCaption.textContent = got.full ? size + " candidates (every one; click a column to sort)"
      : "top " + rows.length + " of " + size + " candidates by priority (recorded without --frames: only the top rows are stored)";
    var si = cols.indexOf(this.sort.key);
    if (si < 0) { si = cols.indexOf("pi"); }
    if (si >= 0) {
      var dir = this.sort.dir;
      rows.sort(function (a, b) {
        var x = a[si], y = b[si];
        if (x === y) return a[0] - b[0];
        if (x === null || x === undefined) return 1;
        if (y === null || y === undefined) return -1;
        return (x < y ? -1 : 1) * dir;
      });
    }
    var head = el("tr");
    cols.forEach(function (c) {
      var mark = c === cols[si] ? (self.sort.dir > 0 ? " \u25b2" : " \u25bc") : "";
      head.appendChild(el("th", { text: c + mark, "data-col": c, tabindex: 0, role: "columnheader",
        onclick: function () { self.sortCandidates(c); },
        onkeydown: function (ev) { if (ev.key === "Enter") self.sortCandidates(c); } }));
    });
    table.appendChild(el("thead", {}, [head]));
    var body = el("tbody");
    var ti = cols.indexOf("tier");
    rows.forEach(function (r) {
      var tr = el("tr", { "data-id": r[0] });
      for (var c = 0; c < cols.length; c++) {
        var v = r[c];
        tr.appendChild(el("td", { text: v === null || v === undefined ? "-" : String(v), className: c === ti ? "tier tier-" + v : null }));
      }
      body.appendChild(tr);
    });
    table.appendChild(body);
    this._markActive(active);
  };

  Viewer.prototype._markActive = function (active) {
    var trs = this.candTable.querySelectorAll("tbody tr");
    for (var i = 0; i < trs.length; i++) trs[i].classList.toggle("active", +trs[i].getAttribute("data-id") === active);
  };

  /** Sort the candidate table by column `col` (again: reverse). */
  Viewer.prototype.sortCandidates = function (col) {
    if (this.sort.key === col) this.sort.dir = -this.sort.dir; else { this.sort.key = col; this.sort.dir = col === "id" ? 1 : -1; }
    this._candKey = null;
    this._renderCandidates(this.current);
  };

  // -- node details -------------------------------------------------------------------------------

  Viewer.prototype.select = function (id) {
    if (this.selected !== null && this.rows[this.selected]) this.rows[this.selected].classList.remove("selected");
    this.selected = id;
    this.rows[id].classList.add("selected");
    this._renderDetails();
  };

  /** Scroll the tree (only the tree) so node `id` is in the middle of it. */
  Viewer.prototype.reveal = function (id) {
    var row = this.rows[id], box = this.treeBox;
    if (!row) return;
    for (var li = this.items[id].parentNode; li && li !== box; li = li.parentNode) {
      if (li.classList && li.classList.contains("tn")) li.classList.remove("collapsed");
    }
    box.scrollTop = row.offsetTop - box.offsetTop - box.clientHeight / 2;
  };

  Viewer.prototype._renderDetails = function () {
    var self = this, id = this.selected, n = this.nodes[id], box = this.details;
    if (!n) return;
    var rec = this.ticks[this.current];
    var code = rec ? (rec.status || "").charAt(id) || "." : ".";
    box.textContent = "";
    box.appendChild(el("h3", {}, [el("span", { className: "kind mono", text: (KIND_SYMBOLS[n.kind] || "") + " " }), n.name]));
    var dl = el("dl");
    function item(k, v) { dl.appendChild(el("dt", { text: k })); dl.appendChild(el("dd", {}, [v])); }
    item("type", n.type || "-");
    item("class", n.class || "-");
    item("status at this tick", el("span", { className: "chip st-" + STATUS_NAMES[code], text: STATUS_NAMES[code] }));
    item("ran", this.ranCount[id] + " of " + this.ticks.length + " ticks");
    item("source", n.source ? n.source[0] + ":" + n.source[1] + ":" + n.source[2] : "(built in Python)");
    box.appendChild(dl);
    var version = this.header.version || 1;
    if (n.params && Object.keys(n.params).length) {
      var pt = el("table", { className: "kv" });
      Object.keys(n.params).forEach(function (k) { pt.appendChild(el("tr", {}, [el("td", { className: "mono", text: k }), el("td", { className: "mono", text: formatValue(n.params[k]) })])); });
      box.appendChild(el("h4", { text: "params" })); box.appendChild(pt);
    } else if (version < 2) {
      box.appendChild(el("p", { className: "muted", text: "Params and keys are not stored in a version 1 snapshot." }));
    }
    [["reads", n.reads], ["writes", n.writes]].forEach(function (pair) {
      if (!pair[1] || !pair[1].length) return;
      var ul = el("ul", { className: "keys-list" });
      pair[1].forEach(function (k) {
        ul.appendChild(el("li", {}, [el("a", { href: "#", className: "mono", text: k, onclick: function (ev) { ev.preventDefault(); self.showKey(k); } }),
          el("span", { className: "muted", text: " = " + clip(formatValue(self.valueAt(k, self.current)), 80) })]));
      });
      box.appendChild(el("h4", { text: pair[0] })); box.appendChild(ul);
    });
    var src = n.source && this.header.sources && this.header.sources[n.source[0]];
    if (src) {
      var lines = src.split("\n"), L = n.source[1], pre = el("pre", { className: "src" });
      for (var i = Math.max(1, L - 3); i <= Math.min(lines.length, L + 3); i++) {
        pre.appendChild(el("span", { className: i === L ? "hl" : null, text: String(i).padStart(4) + "  " + lines[i - 1] + "\n" }));
      }
      box.appendChild(el("h4", { text: "in " + n.source[0] })); box.appendChild(pre);
    }
  };

  /** Scroll the blackboard to `key` and flash its row. */
  Viewer.prototype.showKey = function (key) {
    this.bbFilter.value = "";
    this._renderBlackboard(this.current, true);
    var row = this._bbRows[key];
    if (!row) return;
    row.tr.scrollIntoView({ block: "center" });
    row.tr.classList.add("flash");
    setTimeout(function () { row.tr.classList.remove("flash"); }, 1200);
  };
})();
