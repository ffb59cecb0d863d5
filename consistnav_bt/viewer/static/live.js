/* ConsistNav-BT live viewer: the page `consistnav-bt trial --live` serves (docs/viewer.md, "Live").
 *
 * The static viewer (viewer.js, panels.js, map.js) draws one episode from its header and its
 * tick records; this file feeds it from the trial's server with Server-Sent Events:
 *
 *   GET events?episode=KEY   "episodes" (the picker's list, when an episode starts or ends),
 *                            then for KEY: "header", one "tick" per tick (a snapshot tick
 *                            line: viewer.appendTick(record)), "end" or "gone"; "bye" when
 *                            the trial ends (the page keeps what it received)
 *
 * The viewer is built from the header, every tick is appended as it comes, and the last one
 * is drawn (at most every RENDER_MS) while the reader follows it: scrubbing back stops
 * following, End (or the scrubber's end) follows again. The episode shown is in the URL's
 * hash (#episode=KEY), so a reload shows it again, from its first tick (the server holds
 * the lines). The EventSource reconnects by itself; the server resumes after the last tick
 * it sent (Last-Event-ID).
 */
(function () {
  "use strict";

  var V = window.ConsistNavViewer, el = V.util.el;
  var RENDER_MS = 50;

  function keyFromHash() {
    var m = /^#episode=(.+)$/.exec(window.location.hash || "");
    return m ? decodeURIComponent(m[1]) : null;
  }

  /** How an episode ended, in words: "SUCCESS in 87 steps", "timeout after 120 steps", "error: ...". */
  function outcome(s) {
    if (!s || !s.finished) return "running";
    if (s.error) return "error: " + s.error;
    return (s.success ? "SUCCESS" : String(s.failure_cause)) + (s.success ? " in " : " after ") + s.steps + " steps";
  }

  function Live(bar, root, data) {
    this.bar = bar;
    this.root = root;
    this.data = data || {};
    this.key = null;          // the episode shown
    this.summary = null;      // its summary (from the header, then the end)
    this.watched = false;     // it ran while shown, or the page went to it by itself (its end is news)
    this.viewer = null;
    this.source = null;
    this.episodes = [];
    this.following = true;    // draw each new tick (the reader is at the last one)
    this.received = 0;        // tick events of the episode shown (the tests read it)
    this.ends = [];           // the keys whose end this page showed, in order
    this.ended = false;       // the trial ended ("bye")
    this._timer = null;
    this._auto = false;
    this._build();
  }

  Live.prototype._build = function () {
    var self = this;
    this.statusOut = el("span", { id: "live-status", className: "muted", text: "connecting..." });
    this.followNext = el("input", { type: "checkbox", id: "follow-next" });
    this.runningList = el("ul", { id: "running", className: "episodes", "aria-label": "episodes running now" });
    this.finishedList = el("ul", { id: "finished", className: "episodes", "aria-label": "episodes finished" });
    this.endBox = el("div", { id: "live-end", className: "live-end", role: "status", hidden: true });
    this.bar.textContent = "";
    this.bar.appendChild(el("div", { className: "live-head" }, [
      el("h1", { text: this.data.title || "consistnav-bt live" }), el("span", { className: "chip live-chip", text: "live" }),
      this.statusOut,
      el("label", { className: "follow" }, [this.followNext, " show the next episode when this one ends"])
    ]));
    this.bar.appendChild(el("div", { className: "picker" }, [
      el("div", {}, [el("h2", { text: "Running now" }), this.runningList]),
      el("div", {}, [el("h2", { text: "Finished" }), this.finishedList])
    ]));
    this.bar.appendChild(this.endBox);
    window.addEventListener("hashchange", function () {
      var k = keyFromHash();
      if (k && k !== self.key) self.show(k);
    });
  };

  Live.prototype.start = function () { this.show(keyFromHash()); };

  Live.prototype.setStatus = function (text) { this.statusOut.textContent = text; };

  /** Show episode `key` (null: none yet, follow the list): a fresh stream and viewer.
   *  `auto`: the page follows the trial (the next episode), so this one's end is news too. */
  Live.prototype.show = function (key, auto) {
    var self = this;
    if (this.source) this.source.close();
    if (this.viewer) this.viewer.destroy();
    if (this._timer) { clearTimeout(this._timer); this._timer = null; }
    this.viewer = window.viewer = null;
    this.key = key;
    this.summary = null;
    this.watched = !!auto;
    this.received = 0;
    this.following = true;
    this.endBox.hidden = true;
    document.body.removeAttribute("data-ready");
    if (key) {
      if (keyFromHash() !== key) history.replaceState(null, "", "#episode=" + encodeURIComponent(key));
      document.body.setAttribute("data-episode", key);
    }
    this.root.textContent = "";
    this.root.appendChild(el("p", { className: "loading", text: key ? "Waiting for " + key + "..." : "Waiting for the first episode..." }));
    this._drawList();
    if (this.ended) return;  // the server is gone: nothing more to ask
    var es = this.source = new EventSource("events" + (key ? "?episode=" + encodeURIComponent(key) : ""));
    function on(name, fn) {
      es.addEventListener(name, function (e) { if (self.source === es) fn.call(self, e); });
    }
    on("open", function () { this._counts(); });
    on("error", function () { if (!this.ended) this.setStatus("reconnecting..."); });
    on("episodes", function (e) { this._onList(JSON.parse(e.data).episodes); });
    on("header", function (e) { this._onHeader(JSON.parse(e.data)); });
    on("tick", function (e) { this._onTick(e.data); });
    on("end", function (e) { this._onEnd(JSON.parse(e.data)); });
    on("gone", function (e) { this._onGone(JSON.parse(e.data)); });
    on("bye", function () { this._onBye(); });
  };

  Live.prototype._onList = function (episodes) {
    this.episodes = episodes;
    this._drawList();
    this._counts();
    if (!this.key && episodes.length) { this.show(this._pick() || episodes[0].key, true); return; }
    if (this.key && this.watched && this.summary && this.summary.finished && this.followNext.checked) this._next();
  };

  /** The running episode that started first, but the one shown (null: none is running). */
  Live.prototype._pick = function () {
    var key = this.key;
    var running = this.episodes.filter(function (e) { return !e.finished && e.key !== key; });
    return running.length ? running[0].key : null;
  };

  /** "show the next episode when this one ends": another running one, or the next to start. */
  Live.prototype._next = function () {
    var k = this._pick();
    if (k) this.show(k, true);
  };

  Live.prototype._onHeader = function (d) {
    var self = this, header = d.header || {}, meta = header.meta || {};
    this.summary = d.summary;
    this.watched = this.watched || !d.summary.finished;
    this.root.textContent = "";
    var viewer = new V.Viewer(this.root, {
      viewer: 1, title: (meta.tree || "tree") + " - " + (meta.episode || d.key), file: null,
      header: header, ticks: [], complete: false, warning: null, when: null
    });
    var render = viewer.renderTick;
    viewer.renderTick = function (n) {  // a reader's move: follow again only at the last tick
      var r = render.call(viewer, n);
      if (!self._auto) self.following = viewer.current >= viewer.ticks.length - 1;
      return r;
    };
    this.viewer = window.viewer = viewer;
    this._auto = true;
    viewer.renderTick(0);
    this._auto = false;
    document.body.setAttribute("data-ready", "1");
  };

  Live.prototype._onTick = function (text) {
    if (!this.viewer) return;
    this.viewer.appendTick(JSON.parse(text));
    this.received++;
    if (this.following) this._schedule();
  };

  Live.prototype._schedule = function () {
    var self = this;
    if (this._timer) return;
    this._timer = setTimeout(function () {
      self._timer = null;
      if (!self.viewer) return;
      self._auto = true;
      try { self.viewer.renderTick(self.viewer.ticks.length - 1); } finally { self._auto = false; }
    }, RENDER_MS);
  };

  Live.prototype._onEnd = function (d) {
    var s = this.summary = d.summary, end = d.end || {};
    var text = "Episode " + s.episode + " ended: " + outcome(s) + (s.final_state ? " (final state " + s.final_state + ")" : "") + ".";
    if (s.dropped) text += " The live feed dropped its last " + s.dropped + " ticks (the worker's queue was full); record snapshots (--snapshots all) to see them all.";
    else if (end.ticks !== undefined && this.viewer && end.ticks !== this.viewer.ticks.length) text += " " + this.viewer.ticks.length + " of its " + end.ticks + " ticks arrived.";
    this.endBox.textContent = text;
    this.endBox.className = "live-end " + (s.error ? "error" : s.success ? "success" : "failure");
    this.endBox.hidden = false;
    document.body.setAttribute("data-ended", s.key);
    if (this.ends.indexOf(s.key) < 0) this.ends.push(s.key);
    if (this.following) this._schedule();
    this._drawList();
    if (this.followNext.checked && this.watched) this._next();
  };

  Live.prototype._onGone = function (d) {
    this.summary = d.summary;
    this.root.textContent = "";
    var why = d.reason === "never"
      ? "No tick of " + d.key + " reached the live server (its worker died before it started, or could not reach the feed)"
      : "The live server no longer holds the ticks of " + d.key + ": it keeps the running episodes and the last finished ones";
    this.root.appendChild(el("p", { className: "banner", text: why + " (" + outcome(d.summary) + "). " +
      "Record snapshots (--snapshots all) and draw them with consistnav-bt view." }));
  };

  Live.prototype._onBye = function () {
    this.ended = true;
    if (this.source) this.source.close();
    this.setStatus("the trial has ended and its server stopped; this page keeps what it received");
    document.body.setAttribute("data-trial-ended", "1");
  };

  Live.prototype._counts = function () {
    if (this.ended) return;
    var running = this.episodes.filter(function (e) { return !e.finished; }).length;
    this.setStatus("connected \u00b7 " + running + " running \u00b7 " + (this.episodes.length - running) + " finished");
  };

  Live.prototype._drawList = function () {
    var self = this;
    this.runningList.textContent = "";
    this.finishedList.textContent = "";
    var runs = Object.create(null);
    this.episodes.forEach(function (e) { runs[e.run] = true; });
    var many = Object.keys(runs).length > 1;  // an ablation: say which variant
    this.episodes.forEach(function (e) {
      var s = e.key === self.key && self.summary && self.summary.finished ? self.summary : e;
      var done = s.finished;
      var mark = !done ? "\u25b6" : s.error ? "!" : s.success ? "\u2713" : "\u2715";
      var what = !done ? (e.target ? e.target + " \u00b7 " : "") + (e.pid ? "pid " + e.pid : "starting")
        : outcome(s);
      var button = el("button", {
        type: "button", className: "ep" + (done ? (s.error ? " error" : s.success ? " success" : " failure") : " running") +
          (e.key === self.key ? " selected" : ""),
        "data-key": e.key, "aria-current": e.key === self.key ? "true" : null,
        onclick: function () { self.show(e.key); }
      }, [el("span", { className: "mark", text: mark }), el("span", { className: "name", text: (many ? e.run + " \u00b7 " : "") + e.episode }),
          el("span", { className: "what muted", text: what })]);
      (done ? self.finishedList : self.runningList).appendChild(el("li", {}, [button]));
    });
    if (!this.runningList.children.length) this.runningList.appendChild(el("li", { className: "muted", text: this.ended ? "none (the trial has ended)" : "none" }));
    if (!this.finishedList.children.length) this.finishedList.appendChild(el("li", { className: "muted", text: "none yet" }));
  };

  function start(bar, root, data) {
    var live = new Live(bar, root, data);
    window.live = live;
    live.start();
    return live;
  }

  window.ConsistNavLive = { Live: Live, start: start, outcome: outcome };
})();
