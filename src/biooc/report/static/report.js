/* biooc report: draws the 3D view of a result page from its JSON (plotly.min.js, offline). */
"use strict";
(function () {
  function draw() {
    var div = document.getElementById("view3d");
    var src = document.getElementById("view3d-data");
    if (!div || !src) {
      return;
    }
    var fig = JSON.parse(src.textContent);
    Plotly.newPlot(div, fig.data, fig.layout, { responsive: true, displaylogo: false })
      .then(function (gd) {
        return Plotly.addFrames(gd, fig.frames);
      })
      .then(function () {
        document.body.setAttribute("data-view3d", "drawn");
      })
      .catch(function (err) {
        console.error("biooc 3D view: " + err);
      });
  }
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", draw);
  } else {
    draw();
  }
})();
