/* ConsistNav-BT snapshot viewer: the top-down map and the camera frame (docs/viewer.md).
 * Methods of the Viewer defined in viewer.js, which must come first in the page. */
(function () {
  "use strict";
  var NS = window.ConsistNavViewer, Viewer = NS.Viewer, U = NS.util;
  var el = U.el, isListSummary = U.isListSummary, b64bytes = U.b64bytes, TIER_COLOURS = U.TIER_COLOURS, MAP_COLOURS = U.MAP_COLOURS, KEYFRAME_EVERY = U.KEYFRAME_EVERY;

  /** The map cells after tick n (Uint8Array, grid.shape row-major), or null. */
  Viewer.prototype.mapAt = function (n) {
    var gi = this.viewTracks.grid.indexAt(n);
    if (gi < 0) return null;
    var g = this.viewTracks.grid.values[gi], start = this.viewTracks.grid.ticks[gi];
    var size = g.shape[0] * g.shape[1], K = KEYFRAME_EVERY;
    // keyframe q holds the cells after tick start + q*K; start from the last one made
    var j = Math.floor((n - start) / K), q = j;
    while (q >= 0 && !this.mapKeys[start + q * K]) q--;
    var cells, from;
    if (q >= 0) { cells = this.mapKeys[start + q * K].slice(); from = start + q * K + 1; }
    else { cells = new Uint8Array(size); from = start; }
    for (q = q + 1; q <= j; q++) {
      var kt = start + q * K;
      for (var t = from; t <= kt; t++) this._applyMap(cells, g, this.mapDeltas[t]);
      this.mapKeys[kt] = cells.slice();
      from = kt + 1;
    }
    for (var t2 = from; t2 <= n; t2++) this._applyMap(cells, g, this.mapDeltas[t2]);
    return cells;
  };

  Viewer.prototype._applyMap = function (cells, g, d) {
    if (!d) return;
    var r0 = d[0], c0 = d[1], h = d[2], w = d[3], bytes = b64bytes(d[4]), W = g.shape[1];
    for (var r = 0; r < h; r++) {
      var rowBase = (r0 + r) * W + c0, k = r * w;
      for (var c = 0; c < w; c++, k++) cells[rowBase + c] = (bytes[k >> 2] >> ((k & 3) << 1)) & 3;
    }
  };

  Viewer.prototype._frontiersAt = function (n) {
    var vt = this.viewTracks.frontiers, i = vt.indexAt(n);
    if (i >= 0) return { rows: vt.values[i], full: true };
    var v = this.valueAt("/map/frontiers", n), items = null, total = 0;
    if (Array.isArray(v)) { items = v; total = v.length; }
    else if (isListSummary(v)) { items = (v.head || []).concat(v.tail || []); total = v.len; }
    if (!items) return { rows: [], full: true };
    var rows = [];
    items.forEach(function (f) {
      var wp = f && f.waypoint;
      if (Array.isArray(wp)) rows.push([wp[0], wp[1], f.size, f.value, f.distance]);
      else if (Array.isArray(f) && f.length >= 2) rows.push([f[0], f[1]]);
    });
    return { rows: rows, full: rows.length >= total, total: total };
  };

  Viewer.prototype._renderMap = function (n) {
    var cv = this.canvas, ctx = cv.getContext("2d"), W = cv.width, H = cv.height;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    var bg = MAP_COLOURS[0];
    ctx.fillStyle = "rgb(" + bg.join(",") + ")";
    ctx.fillRect(0, 0, W, H);
    var b = this.bounds;
    if (!b) { this.mapNote.textContent = "Nothing to place on a map (no pose recorded)."; return; }
    var pad = 1.0, x0 = b[0] - pad, y0 = b[1] - pad, x1 = b[2] + pad, y1 = b[3] + pad;
    var s = Math.min(W / (x1 - x0), H / (y1 - y0));
    var ox = (W - s * (x1 - x0)) / 2, oy = (H - s * (y1 - y0)) / 2;
    function px(x) { return ox + (x - x0) * s; }
    function py(y) { return H - (oy + (y - y0) * s); }
    var notes = [];
    // the occupancy map
    var gi = this.viewTracks.grid.indexAt(n);
    if (gi >= 0 && this.mapBox) {
      var g = this.viewTracks.grid.values[gi], cells = this.mapAt(n), mb = this.mapBox;
      var bw = mb[3] - mb[1], bh = mb[2] - mb[0];
      if (!this._mapCanvas) this._mapCanvas = document.createElement("canvas");
      var mc = this._mapCanvas;
      if (mc.width !== bw || mc.height !== bh) { mc.width = bw; mc.height = bh; }
      var mctx = mc.getContext("2d"), img = mctx.createImageData(bw, bh), px4 = img.data, Wg = g.shape[1];
      for (var r = 0; r < bh; r++) {
        // image row 0 is the top: the highest map row (y grows up)
        var src = (mb[0] + (bh - 1 - r)) * Wg + mb[1], dst = r * bw * 4;
        for (var c = 0; c < bw; c++, dst += 4) {
          var col = MAP_COLOURS[cells[src + c]] || MAP_COLOURS[0];
          px4[dst] = col[0]; px4[dst + 1] = col[1]; px4[dst + 2] = col[2]; px4[dst + 3] = 255;
        }
      }
      mctx.putImageData(img, 0, 0);
      ctx.imageSmoothingEnabled = false;
      var wx0 = g.origin[0] + mb[1] * g.cell, wy1 = g.origin[1] + mb[2] * g.cell;
      ctx.drawImage(mc, px(wx0), py(wy1), bw * g.cell * s, bh * g.cell * s);
    } else if (this.recording.frames) {
      notes.push("no occupancy map on the blackboard (this stack publishes none)");
    } else {
      notes.push("the occupancy map was not recorded (record with --frames)");
    }
    // the trajectory up to the tick
    ctx.strokeStyle = "#2f6fdf"; ctx.lineWidth = 2; ctx.beginPath();
    var started = false;
    for (var t = 0; t <= n; t++) {
      var p = this.poses[t];
      if (!p) continue;
      if (!started) { ctx.moveTo(px(p[0]), py(p[1])); started = true; } else ctx.lineTo(px(p[0]), py(p[1]));
    }
    ctx.stroke();
    // frontiers
    var fr = this._frontiersAt(n);
    ctx.fillStyle = "#8e44ad";
    fr.rows.forEach(function (f) { if (typeof f[0] === "number") ctx.fillRect(px(f[0]) - 3, py(f[1]) - 3, 6, 6); });
    if (!fr.full) notes.push(fr.rows.length + " of " + fr.total + " frontiers shown (record with --frames for all)");
    // candidates
    var got = this.candidatesAt(n), active = this.valueAt("/exec/active", n), dock = null;
    if (got) {
      var cols = got.table.columns || [], ix = cols.indexOf("x"), iy = cols.indexOf("y"), it = cols.indexOf("tier"),
        iff = cols.indexOf("f"), idx = cols.indexOf("dock_x"), idy = cols.indexOf("dock_y");
      (got.table.rows || []).forEach(function (row) {
        var x = row[ix], y = row[iy];
        if (typeof x !== "number" || typeof y !== "number") return;
        var cx = px(x), cy = py(y);
        ctx.beginPath(); ctx.arc(cx, cy, 4.5, 0, 2 * Math.PI);
        ctx.fillStyle = TIER_COLOURS[row[it]] || TIER_COLOURS.low; ctx.fill();
        if (iff >= 0 && row[iff] > 0) {
          ctx.strokeStyle = "#b3261e"; ctx.lineWidth = 1.5; ctx.beginPath();
          ctx.moveTo(cx - 4, cy - 4); ctx.lineTo(cx + 4, cy + 4); ctx.moveTo(cx + 4, cy - 4); ctx.lineTo(cx - 4, cy + 4); ctx.stroke();
        }
        if (row[0] === active) {
          ctx.strokeStyle = "#111"; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(cx, cy, 8, 0, 2 * Math.PI); ctx.stroke();
          if (idx >= 0 && typeof row[idx] === "number") dock = [row[idx], row[idy]];
        }
      });
      if (!got.full) notes.push("only the top candidates were recorded (record with --frames for all)");
    }
    // subgoal and docking point
    var sub = this.valueAt("/plan/subgoal", n), kind = this.valueAt("/plan/subgoal_kind", n);
    if (!dock && kind === "dock" && Array.isArray(sub)) dock = sub;
    if (dock) {
      ctx.strokeStyle = "#0b7285"; ctx.lineWidth = 2;
      ctx.strokeRect(px(dock[0]) - 5, py(dock[1]) - 5, 10, 10);
    }
    if (Array.isArray(sub) && typeof sub[0] === "number") {
      var sx = px(sub[0]), sy = py(sub[1]);
      ctx.strokeStyle = "#d6336c"; ctx.lineWidth = 2; ctx.beginPath();
      ctx.moveTo(sx - 7, sy); ctx.lineTo(sx + 7, sy); ctx.moveTo(sx, sy - 7); ctx.lineTo(sx, sy + 7); ctx.stroke();
    }
    // the agent
    var pose = this.poses[n];
    if (pose) {
      var ax = px(pose[0]), ay = py(pose[1]), th = pose[2] || 0;
      ctx.save(); ctx.translate(ax, ay); ctx.rotate(-th);
      ctx.fillStyle = "#2f6fdf"; ctx.strokeStyle = "#fff"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(10, 0); ctx.lineTo(-6, 6); ctx.lineTo(-3, 0); ctx.lineTo(-6, -6); ctx.closePath();
      ctx.fill(); ctx.stroke(); ctx.restore();
    }
    this.mapNote.textContent = (typeof kind === "string" && kind !== "none" ? "subgoal: " + kind + ". " : "") + notes.join("; ");
  };

  Viewer.prototype._renderFrame = function (n) {
    if (!this.recording.frames) {
      this.frameImg.hidden = true; this.boxLayer.textContent = "";
      this.frameNote.textContent = "Camera frames were not recorded in this snapshot (record them with `consistnav-bt trial ... --snapshots all --frames`).";
      return;
    }
    var vt = this.viewTracks.frame, i = vt.indexAt(n);
    if (i < 0) { this.frameImg.hidden = true; this.boxLayer.textContent = ""; this.frameNote.textContent = "No camera frame up to this tick."; return; }
    var f = vt.values[i];
    if (this._frameShown !== f) {
      this._frameShown = f;
      this.frameImg.src = "data:image/jpeg;base64," + f.frame;
      this.frameImg.hidden = false;
      var layer = this.boxLayer, img = this.frameImg;
      layer.textContent = "";
      var place = function () {  // boxes are in frame pixels: placed in percent of the image
        var ww = img.naturalWidth || 160, hh = img.naturalHeight || 120;
        layer.textContent = "";
        f.boxes.forEach(function (bx) {
          layer.appendChild(el("div", { className: "box", title: bx[4] + " " + bx[5],
            style: "left:" + (bx[0] / ww * 100) + "%;top:" + (bx[1] / hh * 100) + "%;width:" + ((bx[2] - bx[0]) / ww * 100) +
              "%;height:" + ((bx[3] - bx[1]) / hh * 100) + "%" }, [el("span", { text: bx[4] + " " + (bx[5] === null ? "" : bx[5]) })]));
        });
      };
      if (img.complete && img.naturalHeight) place(); else img.onload = place;
    }
    var at = vt.ticks[i];
    this.frameNote.textContent = (at === n ? "frame of this tick" : "frame of tick " + at) + ", " + f.boxes.length + " detection" + (f.boxes.length === 1 ? "" : "s");
  };
})();
