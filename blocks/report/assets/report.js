// The report page's behaviour: a click on a block or a wire of the drawing, or on a signal's
// button, plots the recorded signals it stands for with plotly.js (embedded in the page); a
// click on a subsystem's box draws its inside in its place. The signals are float64 arrays
// in base64, decoded when first plotted.
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("report-data").textContent);
  const signals = data.signals;
  const names = Object.keys(signals);
  const cache = new Map();
  const plot = document.getElementById("plot");
  const title = document.getElementById("plot-title");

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

  // The drawings: the top level in #drawing, the inside of each subsystem in a <template>,
  // put in its place when its box is clicked. What a click on a box or a wire plots comes
  // with each drawing (data.views), worked out from the flat diagram.
  const views = data.views || {};
  const drawing = document.getElementById("drawing");
  const crumbs = document.getElementById("view-path");
  const drawn = new Map(); // view -> its svg element, its clicks wired
  let current = "";
  let svg = drawing.querySelector("svg");

  function view() {
    return views[current] || { plots: {}, wires: {}, tinted: [], boxes: {} };
  }

  function plotsOfBlock(block) {
    const plots = view().plots;
    return Object.prototype.hasOwnProperty.call(plots, block) ? plots[block] : signalsOfBlock(block);
  }

  function plotsOfWire(source) {
    const wires = view().wires;
    return Object.prototype.hasOwnProperty.call(wires, source) ? wires[source] : signalsOfPort(source);
  }

  function select(element) {
    document.querySelectorAll("#drawing .selected").forEach((e) => e.classList.remove("selected"));
    if (element) element.classList.add("selected");
  }

  function boxOf(block) {
    return svg && svg.querySelector('rect.block[data-block="' + CSS.escape(block) + '"]');
  }

  function showBlock(block) {
    select(boxOf(block));
    const kind = view().boxes[block];
    const what = kind === "input" || kind === "output" ? kind : kind === "subsystem" ? "subsystem" : "block";
    show(plotsOfBlock(block), what + " " + block);
  }

  function showWire(wire) {
    select(wire);
    show(plotsOfWire(wire.dataset.source), "wire " + wire.dataset.source + " -> " + wire.dataset.target);
  }

  function showSubsystem(path) {
    // Opened: its outputs are what the click on its box plots (in the drawing around it).
    select(null);
    const around = views[views[path].parent];
    const outputs = (around && around.plots[path]) || [];
    const heading = "subsystem " + path + " (" + views[path].label + ")";
    if (outputs.length) show(outputs, heading + ", its outputs");
    else {
      Plotly.purge(plot);
      title.textContent = heading + ": its outputs are not recorded; click a block or a wire inside it.";
    }
  }

  function svgPoint(element, event) {
    const point = element.createSVGPoint();
    point.x = event.clientX;
    point.y = event.clientY;
    return point.matrixTransform(element.getScreenCTM().inverse());
  }

  function wireUp(element, path) {
    // A wire is thin: a wide transparent copy on top of it takes its clicks.
    element.querySelectorAll("path.wire").forEach(function (wire) {
      const hit = wire.cloneNode(false);
      hit.setAttribute("class", "wire-hit");
      hit.removeAttribute("marker-end");
      hit.addEventListener("click", function (event) {
        event.stopPropagation();
        showWire(wire);
      });
      hit.addEventListener("mouseenter", () => wire.classList.add("hover"));
      hit.addEventListener("mouseleave", () => wire.classList.remove("hover"));
      element.appendChild(hit);
    });
    const boxes = Array.from(element.querySelectorAll("rect.block"));
    const tinted = views[path] ? views[path].tinted : null;
    boxes.forEach(function (box) {
      const name = box.dataset.block;
      if (tinted ? tinted.includes(name) : signalsOfBlock(name).length) box.classList.add("recorded");
    });
    // A click anywhere in a box (its name, its port labels) is a click on the block.
    element.addEventListener("click", function (event) {
      const p = svgPoint(element, event);
      const box = boxes.find(function (b) {
        const x = b.x.baseVal.value, y = b.y.baseVal.value;
        return p.x >= x && p.x <= x + b.width.baseVal.value && p.y >= y && p.y <= y + b.height.baseVal.value;
      });
      if (!box) return;
      const name = box.dataset.block;
      if (view().boxes[name] === "subsystem") {
        openView(name, true);
        showSubsystem(name);
      } else showBlock(name);
    });
  }

  function drawingOf(path) {
    if (drawn.has(path)) return drawn.get(path);
    const template = document.querySelector('template[data-view="' + CSS.escape(path) + '"]');
    if (!template) return null;
    const element = document.importNode(template.content, true).querySelector("svg");
    wireUp(element, path);
    drawn.set(path, element);
    return element;
  }

  function address(path) {
    return path ? "#" + encodeURIComponent(path) : location.pathname + location.search;
  }

  // Open the drawing of ``path`` ("" the top level); ``push``: as a step the browser's
  // Back undoes. The box of where one came from is marked in a drawing around it.
  function openView(path, push) {
    if (!svg || !Object.prototype.hasOwnProperty.call(views, path)) return false;
    const came = current;
    if (path !== current) {
      const element = drawingOf(path);
      if (!element) return false;
      svg.replaceWith(element);
      svg = element;
      current = path;
      if (push) history.pushState({ view: path }, "", address(path));
    }
    select(null);
    if (came.startsWith(path ? path + "." : "")) {
      const child = came.slice(path ? path.length + 1 : 0).split(".")[0];
      if (child) select(boxOf(path ? path + "." + child : child));
    }
    showPath();
    return true;
  }

  function showPath() {
    const chain = [];
    for (let p = current; p !== null && p !== undefined; p = views[p] ? views[p].parent : null) {
      chain.unshift(p);
      if (p === "") break;
    }
    crumbs.replaceChildren();
    crumbs.hidden = Object.keys(views).length <= 1;
    chain.forEach(function (p, i) {
      if (i) crumbs.append(" \u203a ");
      const v = views[p];
      const text = v.label ? v.title + " (" + v.label + ")" : v.title;
      if (i === chain.length - 1) {
        const here = document.createElement("strong");
        here.textContent = text;
        crumbs.append(here);
      } else {
        const button = document.createElement("button");
        button.type = "button";
        button.dataset.view = p;
        button.textContent = text;
        button.addEventListener("click", () => openView(p, true));
        crumbs.append(button);
      }
    });
  }

  // Where a name is drawn: the first drawing (outermost) with a box that plots the signal,
  // or with the block.
  function viewPlotting(signal) {
    for (const path of Object.keys(views)) {
      for (const [block, shown] of Object.entries(views[path].plots)) {
        if (shown.includes(signal)) return [path, block];
      }
    }
    return null;
  }

  function viewDrawing(block) {
    return Object.keys(views).find((path) => Object.prototype.hasOwnProperty.call(views[path].plots, block));
  }

  // Show what the address names: a subsystem (opened), a signal, a block (in its drawing).
  function go(wanted, push, first) {
    if (wanted && Object.prototype.hasOwnProperty.call(views, wanted)) {
      openView(wanted, push);
      showSubsystem(wanted);
      return;
    }
    if (wanted && signals[wanted]) {
      const where = viewPlotting(wanted);
      if (where) openView(where[0], push);
      show([wanted], "signal " + wanted);
      return;
    }
    const where = wanted ? viewDrawing(wanted) : undefined;
    if (where !== undefined) {
      openView(where, push);
      showBlock(wanted);
      return;
    }
    if (wanted && signalsOfBlock(wanted).length) {
      showBlock(wanted);
      return;
    }
    openView("", push);
    if (!first || !names.length) return;
    // Nothing named: the block of the first recorded signal drawn at the top level.
    const plots = views[""] ? views[""].plots : {};
    for (const name of names) {
      const box = Object.keys(plots).find((block) => plots[block].includes(name));
      if (box !== undefined) return showBlock(box);
    }
    showBlock(signals[names[0]].block);
  }

  if (svg) {
    wireUp(svg, "");
    drawn.set("", svg);
    showPath();
  }
  window.addEventListener("popstate", () => go(decodeURIComponent(location.hash.slice(1)), false, false));

  document.querySelectorAll("#signal-list button").forEach(function (button) {
    button.addEventListener("click", function () {
      select(null);
      show([button.dataset.signal], "signal " + button.dataset.signal);
    });
  });

  go(decodeURIComponent(location.hash.slice(1)), false, true);
  document.body.dataset.ready = "true";
})();
