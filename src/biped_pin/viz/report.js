// biped_pin report: interactive time plots linked to the meshcat animation (no library, no
// network). Data: window.BIPED_DATA = {runs: [{name, t0, duration, t}], plots: [{id, title,
// shaded: [[a, b], ...], panels: [{label, unit, note, zero, per_kg, series: [{label, colour,
// dash, width, alpha, run, y}]}]}]}; t and y are base64 little-endian float32 arrays.
// Mouse: wheel zooms the time axis, drag selects a time range, double-click (or the reset
// button) resets, hover shows the values with units, a click seeks the animation there.
(function () {
  "use strict";
  var SVGNS = "http://www.w3.org/2000/svg";
  var D = window.BIPED_DATA;
  var W = 900, PH = 210, ML = 70, MR = 62, MT = 8, MB = 38, GAP = 16;

  function f32(b64) {
    var s = atob(b64), n = s.length, u = new Uint8Array(n);
    for (var i = 0; i < n; i++) u[i] = s.charCodeAt(i);
    return new Float32Array(u.buffer);
  }
  function el(name, attrs, parent) {
    var e = document.createElementNS(SVGNS, name);
    for (var k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function niceTicks(lo, hi, n) {
    if (!(hi > lo)) { hi = lo + 1; lo = lo - 1; }
    var raw = (hi - lo) / n, p = Math.pow(10, Math.floor(Math.log10(raw))), m = raw / p;
    var step = (m < 1.5 ? 1 : m < 3 ? 2 : m < 7 ? 5 : 10) * p, out = [];
    for (var v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
      out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    }
    return {ticks: out, step: step};
  }
  function fmt(v, step) {
    var d = Math.max(0, Math.min(6, -Math.floor(Math.log10(step) + 1e-9)));
    return v.toFixed(d);
  }
  function num(v) {  // a value for the hover: 4 significant digits
    if (v === 0 || !isFinite(v)) return String(v);
    var a = Math.abs(v);
    return a >= 1e4 || a < 1e-3 ? v.toExponential(3) : v.toPrecision(4);
  }
  function nearest(t, x) {  // index of the sample of t (ascending) nearest to x
    var lo = 0, hi = t.length - 1;
    if (x <= t[0]) return 0;
    if (x >= t[hi]) return hi;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (t[mid] < x) lo = mid; else hi = mid; }
    return x - t[lo] < t[hi] - x ? lo : hi;
  }

  var runs = D.runs.map(function (r) {
    return {name: r.name, t0: r.t0, duration: r.duration, t: f32(r.t)};
  });
  var tMin = Math.min.apply(null, runs.map(function (r) { return r.t[0]; }));
  var tMax = Math.max.apply(null, runs.map(function (r) { return r.t[r.t.length - 1]; }));

  // -- the time source: the meshcat animation of the report, else a clock of the page -----
  var clock = {playing: false, time: 0, last: null, duration: tMax - tMin};
  var frame = document.getElementById("animation");
  function animator() {
    var w = frame && frame.contentWindow;
    var a = w && w.viewer && w.viewer.animator;
    return a && a.actions && a.actions.length ? a : null;
  }
  var looped = false;
  function hook(a) {  // loop forever instead of meshcat's one repetition
    if (looped) return;
    looped = true;
    a.actions.forEach(function (act) { act.setLoop(2201, Infinity); act.clampWhenFinished = false; });
    if (!a.playing) { a.reset(); a.play(); }
  }
  var source = {
    duration: function () { var a = animator(); return a ? a.duration : clock.duration; },
    time: function () {  // [s] from the start of the run (the animation's clip time)
      var a = animator();
      return a ? a.actions[0].time : clock.time;
    },
    playing: function () { var a = animator(); return a ? a.playing : clock.playing; },
    play: function () { var a = animator(); if (a) a.play(); else { clock.playing = true; clock.last = null; } },
    pause: function () { var a = animator(); if (a) a.pause(); else clock.playing = false; },
    seek: function (t) {
      t = Math.max(0, Math.min(source.duration(), t));
      var a = animator();
      if (a) { a.seek(t); a.display_progress(t); } else clock.time = t;
    },
  };
  var t0 = runs[0].t0;  // plot time of the animation's time 0

  // -- plots ---------------------------------------------------------------------------
  var plots = [];
  function Plot(spec, host) {
    var self = this;
    self.spec = spec;
    self.x0 = tMin; self.x1 = tMax;
    self.hidden = {};
    self.panels = spec.panels.map(function (p) {
      return {spec: p, series: p.series.map(function (s) { return {spec: s, y: f32(s.y), run: runs[s.run]}; })};
    });
    var H = MT + self.panels.length * (PH + GAP) - GAP + MB;
    var box = document.createElement("div");
    box.className = "plot";
    box.id = "plot-" + spec.id;
    host.appendChild(box);
    var bar = document.createElement("div");
    bar.className = "plotbar";
    var reset = document.createElement("button");
    reset.textContent = "reset zoom";
    reset.onclick = function () { self.zoom(tMin, tMax); };
    bar.appendChild(reset);
    var hint = document.createElement("span");
    hint.textContent = " wheel or drag: zoom time; double-click: reset; click: seek the animation";
    bar.appendChild(hint);
    box.appendChild(bar);
    self.svg = el("svg", {viewBox: "0 0 " + W + " " + H, width: W, height: H, "class": "plotsvg"}, box);
    self.tip = document.createElement("div");
    self.tip.className = "tip";
    box.appendChild(self.tip);
    self.legend = document.createElement("div");
    self.legend.className = "legend";
    box.appendChild(self.legend);
    self.panels.forEach(function (p, k) {
      p.top = MT + k * (PH + GAP);
      p.g = el("g", {"class": "panel"}, self.svg);
      p.series.forEach(function (s, j) {
        var item = document.createElement("span");
        item.className = "item";
        item.innerHTML = '<svg width="22" height="8"><line x1="0" y1="4" x2="22" y2="4" stroke="' +
          s.spec.colour + '" stroke-width="2"' + (s.spec.dash ? ' stroke-dasharray="' + s.spec.dash + '"' : "") + "/></svg> ";
        item.appendChild(document.createTextNode(s.spec.label + (self.panels.length > 1 ? " (" + p.spec.label + ")" : "")));
        item.title = "click: hide or show";
        item.onclick = function () {
          var key = k + ":" + j;
          self.hidden[key] = !self.hidden[key];
          item.classList.toggle("off", !!self.hidden[key]);
          self.draw();
        };
        self.legend.appendChild(item);
      });
    });
    self.overlay = el("rect", {x: ML, y: MT, width: W - ML - MR, height: H - MT - MB, fill: "transparent", "class": "overlay"}, self.svg);
    self.guide = el("line", {"class": "guide", stroke: "#888", "stroke-dasharray": "2,2", visibility: "hidden"}, self.svg);
    self.cursor = el("line", {"class": "cursor", stroke: "#e0115f", "stroke-width": 1.5}, self.svg);
    self.brush = el("rect", {"class": "brush", fill: "rgba(30,120,220,.15)", visibility: "hidden", y: MT, height: H - MT - MB}, self.svg);
    self.H = H;
    var down = null;
    function dataX(ev) {
      var r = self.svg.getBoundingClientRect();
      var px = (ev.clientX - r.left) * W / r.width;
      return {px: px, x: self.x0 + (px - ML) / (W - ML - MR) * (self.x1 - self.x0)};
    }
    self.overlay.addEventListener("mousedown", function (ev) { down = dataX(ev); ev.preventDefault(); });
    self.overlay.addEventListener("mousemove", function (ev) {
      var p = dataX(ev);
      if (down && Math.abs(p.px - down.px) > 3) {
        self.brush.setAttribute("x", Math.min(p.px, down.px));
        self.brush.setAttribute("width", Math.abs(p.px - down.px));
        self.brush.setAttribute("visibility", "visible");
      }
      self.hover(p.x, ev);
    });
    window.addEventListener("mouseup", function (ev) {
      if (!down) return;
      var p = dataX(ev), start = down;
      down = null;
      self.brush.setAttribute("visibility", "hidden");
      if (Math.abs(p.px - start.px) > 3) self.zoom(Math.min(p.x, start.x), Math.max(p.x, start.x));
      else if (ev.target === self.overlay) source.seek(p.x - t0);
    });
    self.overlay.addEventListener("mouseleave", function () {
      self.tip.style.display = "none";
      self.guide.setAttribute("visibility", "hidden");
    });
    self.overlay.addEventListener("dblclick", function () { self.zoom(tMin, tMax); });
    self.overlay.addEventListener("wheel", function (ev) {
      ev.preventDefault();
      var p = dataX(ev), f = Math.pow(1.0015, ev.deltaY);
      self.zoom(p.x - (p.x - self.x0) * f, p.x + (self.x1 - p.x) * f);
    }, {passive: false});
    self.draw();
  }
  Plot.prototype.sx = function (x) { return ML + (x - this.x0) / (this.x1 - this.x0) * (W - ML - MR); };
  Plot.prototype.zoom = function (a, b) {
    a = Math.max(tMin, a); b = Math.min(tMax, b);
    if (!(b - a > 1e-4)) return;
    this.x0 = a; this.x1 = b;
    this.draw();
  };
  Plot.prototype.draw = function () {
    var self = this, x0 = self.x0, x1 = self.x1, iw = W - ML - MR;
    var xt = niceTicks(x0, x1, 9);
    self.panels.forEach(function (p, k) {
      while (p.g.firstChild) p.g.removeChild(p.g.firstChild);
      var lo = Infinity, hi = -Infinity, vis = [];
      p.series.forEach(function (s, j) {
        if (self.hidden[k + ":" + j]) return;
        var t = s.run.t, a = Math.max(0, nearest(t, x0) - 1), b = Math.min(t.length - 1, nearest(t, x1) + 1);
        for (var i = a; i <= b; i++) { var v = s.y[i]; if (v < lo) lo = v; if (v > hi) hi = v; }
        vis.push({s: s, a: a, b: b});
      });
      if (p.spec.zero) { lo = Math.min(lo, 0); hi = Math.max(hi, 0); }
      if (!isFinite(lo)) { lo = -1; hi = 1; }
      var pad = (hi - lo) * 0.05 || Math.abs(hi) * 0.05 || 1;
      lo -= pad; hi += pad;
      p.y0 = lo; p.y1 = hi;
      var top = p.top;
      function sy(v) { return top + PH - (v - lo) / (hi - lo) * PH; }
      el("rect", {x: ML, y: top, width: iw, height: PH, fill: "#fff", stroke: "#bbb"}, p.g);
      (self.spec.shaded || []).forEach(function (ab) {
        var a = Math.max(ab[0], x0), b = Math.min(ab[1], x1);
        if (b > a) el("rect", {x: self.sx(a), y: top, width: self.sx(b) - self.sx(a), height: PH, fill: "rgba(128,128,128,.14)"}, p.g);
      });
      xt.ticks.forEach(function (v) {
        var x = self.sx(v);
        el("line", {x1: x, x2: x, y1: top, y2: top + PH, stroke: "#eee"}, p.g);
        if (k === self.panels.length - 1) {
          var lab = el("text", {x: x, y: top + PH + 15, "text-anchor": "middle", "class": "xtick", "data-value": v}, p.g);
          lab.textContent = fmt(v, xt.step);
        }
      });
      var yt = niceTicks(lo, hi, 5);
      yt.ticks.forEach(function (v) {
        var y = sy(v);
        el("line", {x1: ML, x2: ML + iw, y1: y, y2: y, stroke: v === 0 && p.spec.zero ? "#888" : "#eee"}, p.g);
        var lab = el("text", {x: ML - 5, y: y + 4, "text-anchor": "end", "class": "ytick"}, p.g);
        lab.textContent = fmt(v, yt.step);
      });
      if (p.spec.per_kg) {
        var m = p.spec.per_kg, kt = niceTicks(lo / m, hi / m, 5);
        kt.ticks.forEach(function (v) {
          var lab = el("text", {x: ML + iw + 5, y: sy(v * m) + 4, "class": "ytick"}, p.g);
          lab.textContent = fmt(v, kt.step);
        });
        var rl = el("text", {transform: "translate(" + (W - 8) + "," + (top + PH / 2) + ") rotate(90)", "text-anchor": "middle", "class": "ylabel"}, p.g);
        rl.textContent = "[" + p.spec.unit + "/kg]";
      }
      var yl = el("text", {transform: "translate(14," + (top + PH / 2) + ") rotate(-90)", "text-anchor": "middle", "class": "ylabel"}, p.g);
      yl.textContent = p.spec.label + " [" + p.spec.unit + "]";
      var clip = "clip-" + self.spec.id + "-" + k;
      var cp = el("clipPath", {id: clip}, p.g);
      el("rect", {x: ML, y: top, width: iw, height: PH}, cp);
      vis.forEach(function (o) {
        var s = o.s, t = s.run.t, pts = [], step = Math.max(1, Math.floor((o.b - o.a) / (4 * iw)));
        for (var i = o.a; i <= o.b; i += step) pts.push(self.sx(t[i]).toFixed(1) + "," + sy(s.y[i]).toFixed(1));
        var attrs = {points: pts.join(" "), fill: "none", stroke: s.spec.colour, "stroke-width": s.spec.width,
          "stroke-opacity": s.spec.alpha, "clip-path": "url(#" + clip + ")", "class": "curve",
          "data-label": s.spec.label, "data-run": s.run.name};
        if (s.spec.dash) attrs["stroke-dasharray"] = s.spec.dash;
        el("polyline", attrs, p.g);
      });
    });
    var xl = self.svg.querySelector("text.xlabel") || el("text", {"class": "xlabel", "text-anchor": "end"}, self.svg);
    xl.setAttribute("x", ML + (W - ML - MR) / 2); xl.setAttribute("y", self.H - 4);
    xl.setAttribute("text-anchor", "middle");
    xl.textContent = "time [s]";
    self.svg.appendChild(self.overlay);
    self.svg.appendChild(self.guide);
    self.svg.appendChild(self.cursor);
    self.svg.appendChild(self.brush);
    self.setCursor(source.time() + t0);
  };
  Plot.prototype.setCursor = function (x) {
    var c = this.cursor, px = this.sx(x), inside = x >= this.x0 && x <= this.x1;
    c.setAttribute("x1", px); c.setAttribute("x2", px);
    c.setAttribute("y1", MT); c.setAttribute("y2", this.H - MB);
    c.setAttribute("visibility", inside ? "visible" : "hidden");
    c.setAttribute("data-time", x);
  };
  Plot.prototype.hover = function (x, ev) {
    var self = this, rows = ["<b>t = " + x.toFixed(3) + " s</b>"];
    self.panels.forEach(function (p, k) {
      p.series.forEach(function (s, j) {
        if (self.hidden[k + ":" + j]) return;
        var t = s.run.t;
        if (x < t[0] || x > t[t.length - 1]) return;
        var i = nearest(t, x), name = s.spec.label + (self.panels.length > 1 ? " (" + p.spec.label + ")" : "");
        rows.push('<span style="color:' + s.spec.colour + '">&#9632;</span> ' + name + ": " +
          '<span class="val">' + num(s.y[i]) + " " + p.spec.unit + "</span>");
      });
    });
    self.tip.innerHTML = rows.join("<br>");
    var r = self.svg.getBoundingClientRect(), px = self.sx(x);
    self.tip.style.display = "block";
    self.tip.style.left = ((px * r.width / W) + (px > W / 2 ? -self.tip.offsetWidth - 12 : 12)) + "px";
    self.tip.style.top = (ev.clientY - r.top + 10) + "px";
    self.guide.setAttribute("x1", px); self.guide.setAttribute("x2", px);
    self.guide.setAttribute("y1", MT); self.guide.setAttribute("y2", self.H - MB);
    self.guide.setAttribute("visibility", "visible");
  };

  D.plots.forEach(function (spec) {
    var host = document.getElementById("host-" + spec.id);
    if (host) plots.push(new Plot(spec, host));
  });

  // -- controls: play / pause, time slider, readout --------------------------------------
  var playBtn = document.getElementById("play"), slider = document.getElementById("time");
  var readout = document.getElementById("readout");
  if (playBtn) playBtn.onclick = function () { if (source.playing()) source.pause(); else source.play(); };
  if (slider) slider.addEventListener("input", function () { source.seek(parseFloat(slider.value)); });
  var shown = null;
  function tick(now) {
    var a = animator();
    if (a) hook(a);
    else if (clock.playing) {
      if (clock.last !== null) clock.time = (clock.time + (now - clock.last) / 1000) % clock.duration;
      clock.last = now;
    }
    var t = source.time(), d = source.duration();
    if (slider) { slider.max = d; if (document.activeElement !== slider) slider.value = t; }
    if (readout) readout.textContent = t.toFixed(3) + " s / " + d.toFixed(3) + " s";
    if (playBtn) playBtn.textContent = source.playing() ? "\u275a\u275a pause" : "\u25b6 play";
    if (t !== shown) { plots.forEach(function (p) { p.setCursor(t + t0); }); shown = t; }
    requestAnimationFrame(tick);
  }
  requestAnimationFrame(tick);
  window.bipedReport = {plots: plots, source: source, ready: function () { return !frame || looped; }};
})();
