// The report page's behaviour: a click on a block or a wire of the drawing, or on a signal's
// button, plots the recorded signals it stands for with plotly.js (embedded in the page).
// The signals are float64 arrays in base64, decoded when first plotted.
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("report-data").textContent);
  const signals = data.signals;
  const names = Object.keys(signals);
  const cache = new Map();
  const plot = document.getElementById("plot");
  const title = document.getElementById("plot-title");
  const svg = document.querySelector("#drawing svg");

  function decode(text) {
    if (cache.has(text)) return cache.get(text);
    const bytes = atob(text);
    const buffer = new Uint8Array(bytes.length);
    for (let i = 0; i < bytes.length; i++) buffer[i] = bytes.charCodeAt(i);
    const values = new Float64Array(buffer.buffer);
    cache.set(text, values);
    return values;
  }

  function signalsOfBlock(block) {
    return names.filter((n) => signals[n].block === block);
  }

  function signalsOfPort(port) {
    const dot = port.lastIndexOf(".");
    const block = port.slice(0, dot);
    const name = port.slice(dot + 1);
    return names.filter((n) => signals[n].block === block && signals[n].port === name);
  }

  function label(name) {
    const unit = signals[name].unit;
    return unit ? name + " (" + unit + ")" : name;
  }

  function traces(name, axis) {
    const s = signals[name];
    const t = decode(data.times[s.time]);
    const out = [];
    s.components.forEach(function (member, m) {
      member.forEach(function (component, i) {
        const tag = s.width > 1 ? "[" + i + "]" : "";
        const who = s.members ? " member " + m : "";
        out.push({
          type: "scatter",
          mode: "lines",
          x: t,
          y: decode(component),
          name: name + tag + who,
          yaxis: axis,
          xaxis: "x",
          line: { width: 1.4 },
          legendgroup: name,
          legendgrouptitle: { text: label(name) },
          hovertemplate: "%{y:.6g}" + (s.unit ? " " + s.unit : "") + "<extra>" + name + tag + who + "</extra>",
        });
      });
    });
    return out;
  }

  function show(shown, heading) {
    document.querySelectorAll("#signal-list button").forEach(function (b) {
      b.classList.toggle("selected", shown.includes(b.dataset.signal));
    });
    if (!shown.length) {
      Plotly.purge(plot);
      title.textContent = heading + ": nothing of it is recorded (add its ports to `record:` in the diagram).";
      return;
    }
    const notes = [];
    const all = [];
    const layout = {
      height: 90 + 240 * shown.length,
      margin: { l: 80, r: 30, t: 20, b: 50 },
      hovermode: "x unified",
      showlegend: true,
      legend: { orientation: "v", x: 1.01, y: 1, yanchor: "top", tracegroupgap: 12 },
      grid: { rows: shown.length, columns: 1, pattern: "coupled", roworder: "top to bottom" },
      xaxis: { title: { text: "t (s)" } },
      shapes: [],
      annotations: [],
    };
    shown.forEach(function (name, k) {
      const axis = k === 0 ? "y" : "y" + (k + 1);
      all.push(...traces(name, axis));
      layout[k === 0 ? "yaxis" : "yaxis" + (k + 1)] = { title: { text: label(name) } };
      const s = signals[name];
      if (s.stride > 1) notes.push(name + ": every " + s.stride + "th of " + s.rows + " rows shown");
      if (s.members && s.members_shown < s.members) notes.push(name + ": " + s.members_shown + " of " + s.members + " members shown");
    });
    if (data.stop) {
      layout.shapes.push({
        type: "line", xref: "x", yref: "paper", x0: data.stop.t, x1: data.stop.t, y0: 0, y1: 1,
        line: { color: "#d00020", width: 2 },
      });
      layout.annotations.push({
        xref: "x", yref: "paper", x: data.stop.t, y: 1, xanchor: "right", yanchor: "bottom",
        text: data.stop.text, showarrow: false, font: { color: "#d00020" },
      });
    }
    title.textContent = heading + (notes.length ? " (" + notes.join("; ") + ")" : "");
    Plotly.react(plot, all, layout, { responsive: true, displaylogo: false });
  }

  function select(element) {
    document.querySelectorAll("#drawing .selected").forEach((e) => e.classList.remove("selected"));
    if (element) element.classList.add("selected");
  }

  function showBlock(block) {
    select(svg && svg.querySelector('rect.block[data-block="' + CSS.escape(block) + '"]'));
    show(signalsOfBlock(block), "block " + block);
  }

  function showWire(wire) {
    select(wire);
    show(signalsOfPort(wire.dataset.source), "wire " + wire.dataset.source + " -> " + wire.dataset.target);
  }

  function svgPoint(event) {
    const point = svg.createSVGPoint();
    point.x = event.clientX;
    point.y = event.clientY;
    return point.matrixTransform(svg.getScreenCTM().inverse());
  }

  if (svg) {
    // A wire is thin: a wide transparent copy on top of it takes its clicks.
    svg.querySelectorAll("path.wire").forEach(function (wire) {
      const hit = wire.cloneNode(false);
      hit.setAttribute("class", "wire-hit");
      hit.removeAttribute("marker-end");
      hit.addEventListener("click", function (event) {
        event.stopPropagation();
        showWire(wire);
      });
      hit.addEventListener("mouseenter", () => wire.classList.add("hover"));
      hit.addEventListener("mouseleave", () => wire.classList.remove("hover"));
      svg.appendChild(hit);
    });
    const boxes = Array.from(svg.querySelectorAll("rect.block"));
    boxes.forEach(function (box) {
      if (signalsOfBlock(box.dataset.block).length) box.classList.add("recorded");
    });
    // A click anywhere in a box (its name, its port labels) is a click on the block.
    svg.addEventListener("click", function (event) {
      const p = svgPoint(event);
      const box = boxes.find(function (b) {
        const x = b.x.baseVal.value, y = b.y.baseVal.value;
        return p.x >= x && p.x <= x + b.width.baseVal.value && p.y >= y && p.y <= y + b.height.baseVal.value;
      });
      if (box) showBlock(box.dataset.block);
    });
  }

  document.querySelectorAll("#signal-list button").forEach(function (button) {
    button.addEventListener("click", function () {
      select(null);
      show([button.dataset.signal], "signal " + button.dataset.signal);
    });
  });

  const wanted = decodeURIComponent(location.hash.slice(1));
  if (wanted && signals[wanted]) show([wanted], "signal " + wanted);
  else if (wanted && signalsOfBlock(wanted).length) showBlock(wanted);
  else if (names.length) showBlock(signals[names[0]].block);
  document.body.dataset.ready = "true";
})();
