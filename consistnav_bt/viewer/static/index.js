/* ConsistNav-BT run index: sort the episode table by a column (click the heading; again to reverse). */
(function () {
  "use strict";
  var table = document.getElementById("episodes");
  if (!table) return;
  var heads = table.tHead.rows[0].cells;
  var state = { col: -1, dir: 1 };
  function key(row, col, type) {
    var v = row.cells[col].getAttribute("data-sort");
    if (type === "num") { var x = parseFloat(v); return isNaN(x) ? -Infinity : x; }
    return (v || "").toLowerCase();
  }
  function sortBy(col) {
    var type = heads[col].getAttribute("data-type");
    state.dir = state.col === col ? -state.dir : 1;
    state.col = col;
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a, col, type), y = key(b, col, type);
      return x < y ? -state.dir : x > y ? state.dir : 0;
    });
    rows.forEach(function (r) { body.appendChild(r); });
    for (var i = 0; i < heads.length; i++) {
      heads[i].setAttribute("aria-sort", i === col ? (state.dir > 0 ? "ascending" : "descending") : "none");
    }
  }
  for (var i = 0; i < heads.length; i++) {
    (function (col) {
      heads[col].tabIndex = 0;
      heads[col].addEventListener("click", function () { sortBy(col); });
      heads[col].addEventListener("keydown", function (ev) { if (ev.key === "Enter") sortBy(col); });
    })(i);
  }
  window.sortEpisodes = sortBy;
})();
