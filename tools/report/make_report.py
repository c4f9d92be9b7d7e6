#!/usr/bin/python3
"""The pages of `lightstream-server bench --report DIR`.

Reads the suites' rows that the server wrote into DIR (core.csv, temporal.csv, wire.csv,
extremes.csv, render.csv when there is a render benchmark, report.json) and writes PNG plots
(matplotlib, Agg backend: Debian's python3-matplotlib under /usr/bin/python3), DIR/report.html
and DIR/report.md beside them. Every plot the pages reference is written by this run; a plot
whose data is absent is left out and the pages say why.

Usage: make_report.py DIR
"""

import csv
import html
import json
import math
import os
import re
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
from matplotlib import ticker  # noqa: E402

DPI = 110
# Method colours stay the same in every plot; filters and rates get their own.
METHOD_COLOURS = {"havran": "tab:blue", "standard": "tab:orange", "median-cut": "tab:green"}
CYCLE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
         "tab:pink", "tab:gray", "tab:olive", "tab:cyan"]
STYLES = ["-", "--", ":", "-."]
MARKERS = ["o", "s", "^", "D", "v", "P"]
DEFAULT_PATTERN = "sobol"  # sample's and serve's default (chosen by bench on the tuning half)


def fail(msg):
    sys.stderr.write("make_report: " + msg + "\n")
    sys.exit(1)


def read_csv(path):
    """Rows of a CSV file as dicts, or None when the file is absent."""
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(s, default=float("nan")):
    try:
        return float(s)
    except (TypeError, ValueError):
        return default


def med(values):
    values = [v for v in values if isinstance(v, float) and math.isfinite(v)]
    return statistics.median(values) if values else float("nan")


def colour(i):
    return CYCLE[i % len(CYCLE)]


def method_colour(method, i):
    return METHOD_COLOURS.get(method, colour(i + 3))


def positive(values):
    return [v for v in values if math.isfinite(v) and v > 0]


def set_log_if_positive(ax, axis, values):
    """Log scale where every value is positive (errors, times, bytes); linear otherwise. Where
    the values span less than two decades the minor ticks get plain labels too, so that a
    short log axis still reads."""
    vals = [v for v in values if math.isfinite(v)]
    if not vals or not all(v > 0 for v in vals):
        return
    (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
    if max(vals) / min(vals) < 100:
        target = ax.xaxis if axis == "x" else ax.yaxis
        plain = ticker.FuncFormatter(lambda v, _: "%g" % v)
        target.set_major_formatter(plain)
        every = max(vals) / min(vals) < 4
        target.set_minor_formatter(ticker.FuncFormatter(
            lambda v, _: "%g" % v if every or ("%.1e" % v)[0] in "1235" else ""))


def fmt(v, digits=4):
    if isinstance(v, str):
        return v
    if v is None or not math.isfinite(v):
        return "-"
    if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
        return "%.3g" % v
    return ("%." + str(digits) + "f") % v


def human_bytes(v):
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if v >= scale:
            return "%.3g %s" % (v / scale, unit)
    return "%.0f B" % v


class Page:
    """Sections written to both report.html and report.md."""

    def __init__(self):
        self.html = []
        self.md = []
        self.images = []

    def heading(self, text, level=2):
        self.html.append("<h%d>%s</h%d>" % (level, html.escape(text), level))
        self.md.append("#" * level + " " + text + "\n")

    def para(self, text):
        self.html.append("<p>%s</p>" % re.sub(r"`([^`]+)`", r"<code>\1</code>",
                                               html.escape(text)))
        self.md.append(text + "\n")

    def image(self, name, alt):
        self.images.append(name)
        self.html.append('<figure><img src="%s" alt="%s"><figcaption>%s</figcaption></figure>'
                         % (html.escape(name), html.escape(alt), html.escape(alt)))
        self.md.append("![%s](%s)\n" % (alt, name))

    def table(self, header, rows):
        h = ["<table><thead><tr>"]
        h += ["<th>%s</th>" % html.escape(c) for c in header]
        h.append("</tr></thead><tbody>")
        for r in rows:
            h.append("<tr>" + "".join("<td>%s</td>" % html.escape(str(c)) for c in r) + "</tr>")
        h.append("</tbody></table>")
        self.html.append("".join(h))
        m = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for r in rows:
            m.append("| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |")
        self.md.append("\n".join(m) + "\n")


def n_axis(ax, ns):
    """Log2 x axis with a tick at every measured N, labelled plainly."""
    ax.set_xscale("log", base=2)
    ns = sorted(set(ns))
    if ns:
        # A label closer than a factor 1.3 to the previous one would overlap it: tick only.
        labels, last = [], None
        for n in ns:
            show = last is None or n > 0 and last > 0 and n / last >= 1.3
            labels.append(str(n) if show else "")
            last = n if show else last
        ax.set_xticks(ns)
        ax.set_xticklabels(labels, fontsize=8)
        ax.xaxis.set_minor_locator(ticker.NullLocator())


def save(fig, out_dir, name):
    fig.savefig(os.path.join(out_dir, name), dpi=DPI)
    plt.close(fig)
    return name


# --- core: error against N, error against time -------------------------------------------

def core_key_columns(rows):
    """The grouping columns besides method: pattern, and weighting when the core has one."""
    cols = ["pattern"]
    for name in ("weighting", "weights"):  # the cells branch calls it "weights"
        if rows and name in rows[0] and any(r.get(name) for r in rows):
            cols.append(name)
            break
    return cols


def weighting_of(key, keys):
    return key[2] if len(keys) > 1 else ""


def core_patterns(m):
    """The patterns of the panels; a method without one (median cut: "-" or empty) is drawn in
    every panel."""
    patterns = sorted({k[1] for k in m if k[1] not in ("", "-")})
    return patterns or sorted({k[1] for k in m})


def in_pattern(key, pattern):
    return key[1] == pattern or key[1] in ("", "-")


def frame_time(r):
    """The per-frame time of a row, us: the whole frame path when measured, else CDF + sampling."""
    t = num(r.get("frame_us"))
    if math.isfinite(t) and t > 0:
        return t
    return num(r.get("build_us"), 0.0) + num(r.get("sample_us"), 0.0)


def core_medians(rows):
    """(method, pattern[, weighting], n) -> medians over maps."""
    keys = core_key_columns(rows)
    groups = {}
    for r in rows:
        k = (r["method"],) + tuple(r.get(c, "") for c in keys) + (int(num(r["n"], 0)),)
        groups.setdefault(k, []).append(r)
    out = {}
    for k, rs in groups.items():
        out[k] = {
            "diffuse": med([num(r["diffuse_error"]) for r in rs]),
            "shadow": med([num(r["shadow_error"]) for r in rs]),
            "frame_us": med([frame_time(r) for r in rs]),
            "lights": med([num(r.get("lights")) for r in rs]),
            "maps": len(rs),
        }
    return keys, out


def plot_error_vs_n(page, out_dir, rows):
    keys, m = core_medians(rows)
    patterns = core_patterns(m)
    weightings = sorted({k[2] for k in m}) if len(keys) > 1 else [""]
    methods = sorted({k[0] for k in m})
    maps = sorted({r["map"] for r in rows})
    fig, axes = plt.subplots(2, len(patterns), figsize=(4.6 * len(patterns), 8.0),
                             squeeze=False, sharey="row")
    for col, pattern in enumerate(patterns):
        for row, (metric, label) in enumerate((("diffuse", "diffuse error"),
                                               ("shadow", "shadow error"))):
            ax = axes[row][col]
            values = []
            for mi, method in enumerate(methods):
                for wi, weighting in enumerate(weightings):
                    pts = sorted((k[-1], v[metric]) for k, v in m.items()
                                 if k[0] == method and in_pattern(k, pattern)
                                 and (not weighting or k[2] == weighting))
                    pts = [(n, e) for n, e in pts if math.isfinite(e)]
                    if not pts:
                        continue
                    name = method + (" / " + weighting if weighting else "")
                    ax.plot([p[0] for p in pts], [p[1] for p in pts],
                            color=method_colour(method, mi), linestyle=STYLES[wi % len(STYLES)],
                            marker=MARKERS[wi % len(MARKERS)], markersize=4, label=name)
                    values += [p[1] for p in pts]
            n_axis(ax, [k[-1] for k in m])
            set_log_if_positive(ax, "y", values)
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("N (lights)")
            ax.set_ylabel(label + " (relative RMSE)")
            ax.set_title("%s, pattern %s" % (label, pattern))
            if row == 0 and col == 0:
                ax.legend(fontsize=8, title="method" + (" / weighting" if len(weightings) > 1
                                                        else ""), title_fontsize=8)
    fig.suptitle("Error against N, median over %d maps (%s)" % (len(maps), ", ".join(maps)))
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    name = save(fig, out_dir, "error-vs-n.png")
    page.image(name, "Diffuse and shadow error against N for every method and pattern"
               + (" and weighting" if len(weightings) > 1 else ""))
    return keys, m


def plot_error_vs_time(page, out_dir, keys, m):
    patterns = core_patterns(m)
    pattern = DEFAULT_PATTERN if DEFAULT_PATTERN in patterns else patterns[0]
    methods = sorted({k[0] for k in m})
    weightings = sorted({k[2] for k in m}) if len(keys) > 1 else [""]
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 5.2), squeeze=False)
    for col, (metric, label) in enumerate((("diffuse", "diffuse error"),
                                           ("shadow", "shadow error"))):
        ax = axes[0][col]
        xs_all, ys_all = [], []
        for mi, method in enumerate(methods):
            for wi, weighting in enumerate(weightings):
                pts = sorted((k[-1], v["frame_us"], v[metric]) for k, v in m.items()
                             if k[0] == method and in_pattern(k, pattern)
                             and (not weighting or k[2] == weighting))
                pts = [p for p in pts if math.isfinite(p[1]) and math.isfinite(p[2])]
                if not pts:
                    continue
                name = method + (" / " + weighting if weighting else "")
                ax.plot([p[1] for p in pts], [p[2] for p in pts],
                        color=method_colour(method, mi), linestyle=STYLES[wi % len(STYLES)],
                        marker=MARKERS[wi % len(MARKERS)], markersize=5, label=name)
                for n, t, e in pts:
                    ax.annotate(str(n), (t, e), textcoords="offset points", xytext=(4, 3),
                                fontsize=7, color=method_colour(method, mi))
                xs_all += [p[1] for p in pts]
                ys_all += [p[2] for p in pts]
        set_log_if_positive(ax, "x", xs_all)
        set_log_if_positive(ax, "y", ys_all)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel("time per frame (us): the whole per-frame path (CDF build + N lights)")
        ax.set_ylabel(label + " (relative RMSE)")
        ax.set_title(label + " against time per frame")
        ax.legend(fontsize=8, title="method (points: N)", title_fontsize=8)
    fig.suptitle("Speed/accuracy trade, median over maps (pattern %s; lower left is better)"
                 % pattern)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    name = save(fig, out_dir, "error-vs-time.png")
    page.image(name, "Error against time per frame, one curve per method (points labelled "
               "with N)")


def core_section(page, out_dir, rows):
    page.heading("Accuracy against N and against time (core suite)")
    if not rows:
        page.para("core.csv is missing or empty: no core plots.")
        return
    page.para("Every method on every bundled map at every N, once per sample pattern (median "
              "cut uses no pattern: its curve is the same in each column). Errors are relative "
              "RMSE against exact quadrature: diffuse irradiance over normals, and the "
              "Figure-6 shadow scene. Time is the median wall time of one frame of the "
              "per-frame path on this machine.")
    keys, m = plot_error_vs_n(page, out_dir, rows)
    plot_error_vs_time(page, out_dir, keys, m)
    header = ["method"] + keys + ["N", "lights", "diffuse err", "shadow err", "frame (us)"]
    table = []
    for k in sorted(m):
        v = m[k]
        table.append(list(k[:-1]) + [k[-1], fmt(v["lights"], 0), fmt(v["diffuse"]),
                                     fmt(v["shadow"]), fmt(v["frame_us"], 1)])
    page.para("Medians over maps:")
    page.table(header, table)


# --- temporal: flicker against N per filter ----------------------------------------------

def temporal_section(page, out_dir, rows):
    page.heading("Flicker against N per filter (temporal suite)")
    if not rows:
        page.para("temporal.csv is missing or empty: no temporal plot.")
        return
    if rows and "weights" in rows[0] and len({r["weights"] for r in rows}) > 1:
        # The cells branch's temporal suite runs each weighting: a variant like the method.
        rows = [dict(r, method=r["method"] + " / " + r["weights"]) for r in rows]
    plain = [r for r in rows if "->" not in r["n"]]
    clustered = [r for r in rows if "->" in r["n"]]
    sequences = sorted({r["sequence"] for r in plain})
    filters = sorted({r["filter"] for r in plain})
    methods = sorted({r["method"] for r in plain})
    cols = min(3, len(sequences))
    nrows = 2 * math.ceil(len(sequences) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.6 * cols, 3.4 * nrows), squeeze=False)
    for si, seq in enumerate(sequences):
        band, c = divmod(si, cols)
        for part, (metric, label) in enumerate((("f", "flicker F"), ("error", "error"))):
            ax = axes[2 * band + part][c]
            values = []
            for fi, flt in enumerate(filters):
                for mi, method in enumerate(methods):
                    groups = {}
                    for r in plain:
                        if r["sequence"] == seq and r["filter"] == flt and r["method"] == method:
                            groups.setdefault(int(num(r["n"], 0)), []).append(num(r[metric]))
                    pts = sorted((n, med(v)) for n, v in groups.items())
                    if not pts:
                        continue
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], color=colour(fi),
                            linestyle=STYLES[mi % len(STYLES)], marker=MARKERS[mi % len(MARKERS)],
                            markersize=4,
                            label=flt + (" / " + method if len(methods) > 1 else ""))
                    values += [p[1] for p in pts]
            if metric == "f":
                ref = med([num(r["f_ref"]) for r in plain if r["sequence"] == seq])
                if math.isfinite(ref):
                    ax.axhline(ref, color="black", linestyle="--", linewidth=1,
                               label="F of the exact reference")
                    values.append(ref)
            n_axis(ax, [int(num(r["n"], 0)) for r in plain])
            set_log_if_positive(ax, "y", values)
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("N (lights)")
            ax.set_ylabel(label)
            ax.set_title("%s: %s" % (seq, label))
            if si == 0:
                ax.legend(fontsize=7, title="filter" + (" / method" if len(methods) > 1 else ""),
                          title_fontsize=7)
    for k in range(len(sequences), cols * (nrows // 2)):
        band, c = divmod(k, cols)
        axes[2 * band][c].axis("off")
        axes[2 * band + 1][c].axis("off")
    fig.suptitle("Temporal filters: flicker (top of each pair) and delay-aligned error "
                 "(bottom) against N, median over maps")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    name = save(fig, out_dir, "flicker-vs-n.png")
    page.para("F is the frame-to-frame change of the shadow estimate; a filter that only froze "
              "the lights would win on F, so the error against the reference (aligned by the "
              "filter's delay) is plotted under it. The dashed line is what the scene itself "
              "does.")
    page.image(name, "Flicker and error against N per temporal filter, one panel per sequence")
    header = ["sequence", "method", "N", "filter", "F", "F_ref", "error", "latency (ms)"]
    groups = {}
    for r in rows:
        groups.setdefault((r["sequence"], r["method"], r["n"], r["filter"]), []).append(r)
    table = []
    for k in sorted(groups, key=lambda k: (k[0], k[1], num(k[2].split("->")[0], 0), k[2], k[3])):
        rs = groups[k]
        table.append(list(k) + [fmt(med([num(r["f"]) for r in rs])),
                                fmt(med([num(r["f_ref"]) for r in rs])),
                                fmt(med([num(r["error"]) for r in rs])),
                                fmt(med([num(r["latency_ms"]) for r in rs]), 1)])
    if clustered:
        page.para("Rows with N->Q are the largest N clustered to Q lights after the filter.")
    page.table(header, table)


# --- wire: bytes per second against layer ------------------------------------------------

def wire_section(page, out_dir, rows):
    page.heading("Bytes per second against layer (wire suite)")
    if not rows:
        page.para("wire.csv is missing or empty: no wire plot.")
        return
    maps = sorted({r["map"] for r in rows})
    rows = [r for r in rows if r["map"] == maps[0]]
    rates = sorted({num(r["hz"]) for r in rows})
    layers = sorted({int(num(r["index"])) for r in rows if r["item"] == "layer"})
    fig, ax = plt.subplots(figsize=(10.0, 5.8))
    values = []
    for ri, hz in enumerate(rates):
        pts = sorted((int(num(r["lights"])), num(r["bytes_per_second"]), int(num(r["index"])))
                     for r in rows if r["item"] == "layer" and num(r["hz"]) == hz)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=colour(ri), marker="o",
                label="lights, layers 0..k, %g Hz" % hz)
        values += [p[1] for p in pts]
        for item, style in (("map-half", "--"), ("map-float32", ":"), ("camera-raw", "-.")):
            bps = [num(r["bytes_per_second"]) for r in rows
                   if r["item"] == item and num(r["hz"]) == hz]
            if bps:
                ax.axhline(bps[0], color=colour(ri), linestyle=style, linewidth=1,
                           label="%s, %g Hz" % (item.replace("-", " "), hz))
                values.append(bps[0])
    ticks = sorted({(int(num(r["lights"])), int(num(r["index"]))) for r in rows
                    if r["item"] == "layer"})
    ax.set_xscale("log")
    ax.set_xticks([t[0] for t in ticks])
    ax.set_xticklabels(["L%d\n%d" % (t[1], t[0]) for t in ticks])
    ax.minorticks_off()
    set_log_if_positive(ax, "y", values)
    ax.grid(True, which="major", alpha=0.3)
    ax.set_xlabel("layer k (cumulative lights a subscriber of layers 0..k receives)")
    ax.set_ylabel("bytes per second")
    ax.set_title("Stream bytes/s per layer vs sending the map itself (%s, StreamWriter's "
                 "messages, heartbeat and StreamInfo included)" % maps[0], fontsize=10)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    name = save(fig, out_dir, "wire-bytes.png")
    page.image(name, "Bytes per second against layer at each frame rate, next to sending the "
               "360x90 map (half, float) and the raw camera frame")
    header = ["item", "lights", "bytes/frame"] + ["%g Hz" % hz for hz in rates]
    table = []
    keyed = {}
    for r in rows:
        k = (r["item"], int(num(r["index"])), int(num(r["lights"])))
        keyed.setdefault(k, {})[num(r["hz"])] = r
    order = {"layer": 0, "heartbeat": 1, "info": 2, "map-half": 3, "map-float32": 4,
             "camera-raw": 5}
    for k in sorted(keyed, key=lambda k: (order.get(k[0], 9), k[1])):
        by = keyed[k]
        first = next(iter(by.values()))
        label = "layers 0..%d" % k[1] if k[0] == "layer" else k[0]
        table.append([label, k[2] if k[0] == "layer" else "-",
                      human_bytes(num(first["cumulative_bytes_per_frame"]))]
                     + [human_bytes(num(by[hz]["bytes_per_second"])) + "/s" if hz in by else "-"
                        for hz in rates])
    page.para("Layer rows are cumulative (layers 0..k and the heartbeat per frame, StreamInfo "
              "at its cadence); layers not listed are not reached at this N.")
    page.table(header, table)
    _ = layers


# --- render: frame time against lights and shadow maps -----------------------------------

TIME_SCALE_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}
AGGREGATES = ("_mean", "_median", "_stddev", "_cv")


def read_benchmark_csv(path):
    """Rows of a Google Benchmark --benchmark_format=csv file (context lines skipped)."""
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    start = next((i for i, l in enumerate(lines) if l.startswith("name,")), None)
    if start is None:
        return []
    return list(csv.DictReader(lines[start:]))


def benchmark_args(name):
    """Named (key:value) and positional numeric arguments of a benchmark name."""
    parts = name.split("/")
    named, positional = {}, []
    for p in parts[1:]:
        if ":" in p:
            k, v = p.split(":", 1)
            if math.isfinite(num(v)):
                named[k.lower()] = num(v)
        elif math.isfinite(num(p)):
            positional.append(num(p))
    return parts[0], named, positional


def pick(r, named, candidates):
    """A named argument of the benchmark (lights:72), else a user counter column (lights)."""
    for c in candidates:
        if c in named:
            return named[c]
    for c in candidates:
        for k, v in r.items():
            if k and k.strip('"').lower() == c and math.isfinite(num(v)):
                return num(v)
    return None


LIGHT_KEYS = ["lights", "light", "n"]
SHADOW_KEYS = ["shadow_maps", "shadows", "shadow", "maps"]


def render_points(rows):
    """(curve, lights, shadow maps or None) -> median frame time in ms. The curve is the family
    and its other named arguments (BM_Frame/lights:72/maps:16/cull:1 -> "BM_Frame cull:1")."""
    groups = {}
    for r in rows:
        name = r.get("name", "")
        if name.endswith(AGGREGATES) or (r.get("error_occurred") or "").lower() == "true":
            continue
        family, named, positional = benchmark_args(name.strip('"'))
        lights = pick(r, named, LIGHT_KEYS)
        shadows = pick(r, named, SHADOW_KEYS)
        others = ["%s:%g" % (k, v) for k, v in named.items()
                  if not any(c == k or (len(c) > 1 and c in k) for c in LIGHT_KEYS + SHADOW_KEYS)]
        family = " ".join([family] + others)
        if lights is None and positional:
            lights = positional[0]
        if shadows is None and len(positional) > 1:
            shadows = positional[1]
        scale = TIME_SCALE_MS.get((r.get("time_unit") or "ns").strip(), 1e-6)
        t = num(r.get("real_time")) * scale
        if lights is None or not math.isfinite(t):
            continue
        groups.setdefault((family, int(lights), None if shadows is None else int(shadows)),
                          []).append(t)
    return {k: med(v) for k, v in groups.items()}


def render_section(page, out_dir, rows, note):
    page.heading("Render frame time against lights and shadow maps")
    if rows is None:
        page.para("No render plot: " + (note or "no render benchmark CSV was given") + ". "
                  "Run bench/render/render_bench --benchmark_format=csv > render.csv and pass "
                  "--render-csv render.csv.")
        return
    pts = render_points(rows)
    if not pts:
        page.para("No render plot: render.csv has no benchmark rows with a light count (%s)."
                  % (note or ""))
        return
    has_shadow = any(k[2] is not None for k in pts)
    variants = sorted({k[0] for k in pts})
    fig, axes = plt.subplots(1, 2 if has_shadow else 1, figsize=(13.0 if has_shadow else 7.0,
                                                                 5.6), squeeze=False)
    # Colour: the other axis' value (shadow maps on the left, lights on the right); line style
    # and marker: the benchmark variant (its other arguments). Two legends say which is which.
    panels = [(0, 1, 2, "lights", "shadow maps")]
    if has_shadow:
        panels.append((1, 2, 1, "shadow maps", "lights"))
    for col, xi, ci, xlabel, clabel in panels:
        ax = axes[0][col]
        levels = sorted({k[ci] for k in pts if k[ci] is not None or ci == 2},
                        key=lambda v: -1 if v is None else v)
        values, xs = [], []
        for li, level in enumerate(levels):
            for vi, variant in enumerate(variants):
                line = sorted((k[xi], v) for k, v in pts.items()
                              if k[0] == variant and k[ci] == level and k[xi] is not None)
                if not line:
                    continue
                ax.plot([p[0] for p in line], [p[1] for p in line], color=colour(li),
                        linestyle=STYLES[vi % len(STYLES)], marker=MARKERS[vi % len(MARKERS)],
                        markersize=4)
                values += [p[1] for p in line]
                xs += [p[0] for p in line]
        if xi == 1:
            set_log_if_positive(ax, "x", xs)
        set_log_if_positive(ax, "y", values)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("frame time (ms)")
        ax.set_title("frame time against " + xlabel)
        colours = [plt.Line2D([], [], color=colour(li), marker="o", linestyle="-",
                              label="%s %s" % ("-" if lv is None else "%d" % lv, clabel))
                   for li, lv in enumerate(levels)]
        first = ax.legend(handles=colours, fontsize=7, loc="upper left", title="colour",
                          title_fontsize=7)
        ax.add_artist(first)
        styles = [plt.Line2D([], [], color="black", linestyle=STYLES[vi % len(STYLES)],
                             marker=MARKERS[vi % len(MARKERS)], label=v)
                  for vi, v in enumerate(variants)]
        ax.legend(handles=styles, fontsize=7, loc="lower right", title="variant",
                  title_fontsize=7)
    fig.suptitle("Render client frame time (%s)" % (note or "render.csv"))
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    name = save(fig, out_dir, "render-frame-time.png")
    page.image(name, "Render frame time against lights and shadow maps")
    page.table(["benchmark", "lights", "shadow maps", "frame (ms)"],
               [[k[0], k[1], "-" if k[2] is None else k[2], fmt(v, 3)]
                for k, v in sorted(pts.items(), key=lambda kv: (kv[0][0], kv[0][1],
                                                                  kv[0][2] or 0))])


# --- numerical extremes ------------------------------------------------------------------

def extremes_outcome(r):
    n, lights = int(num(r["n"], 0)), int(num(r["lights"], 0))
    parts = []
    if int(num(r["non_finite"], 0)) or int(num(r["raw_non_finite"], 0)):
        parts.append("NON-FINITE OUTPUT (%s read, %s unsanitised)" % (r["non_finite"],
                                                                    r["raw_non_finite"]))
    if lights == 0:
        parts.append("no lights" + (" (N = 0)" if n == 0 else
                                    " (nothing to sample: power 0)" if num(r["map_power"]) == 0
                                    else ""))
    elif lights != n:
        parts.append("%d lights of %d asked" % (lights, n))
    else:
        parts.append("%d lights" % lights)
    if lights > 0 and num(r["map_power"]) == 0:
        parts.append("all of power 0 (the map has none)")
    elif r["conserve_expected"] == "1" and lights > 0:
        parts.append("power conserved" if r["conserved"] == "1"
                     else "power ratio %s" % fmt(num(r["power_ratio"]), 6))
    if int(num(r["replaced"], 0)):
        parts.append("%s values sanitised on reading" % r["replaced"])
    return "; ".join(parts)


def extremes_section(page, rows):
    page.heading("Numerical extremes")
    if not rows:
        page.para("extremes.csv is missing or empty.")
        return
    bad = [r for r in rows if int(num(r["non_finite"], 0)) or int(num(r["raw_non_finite"], 0))]
    lost = [r for r in rows if r["conserve_expected"] == "1" and int(num(r["lights"], 0)) > 0
            and r["conserved"] != "1"]
    page.para("Each case map is written as a float EXR, read back the way `sample` reads a map "
              "(the sanitising rule), sampled by the FrameProcessor every command runs and "
              "measured against the sanitised map's reference. The unsanitised map is also "
              "given to the FrameProcessor directly. Non-finite outputs: %d rows; lights that "
              "do not carry the map's power (N >= 1): %d rows." % (len(bad), len(lost)))
    header = ["case", "input", "method", "N", "what it gives", "map power", "light power",
              "diffuse err", "shadow err"]
    page.table(header, [[r["case"], r["input"], r["method"], r["n"], extremes_outcome(r),
                         fmt(num(r["map_power"])), fmt(num(r["light_power"])),
                         fmt(num(r["diffuse_error"])), fmt(num(r["shadow_error"]))]
                        for r in rows])


# --- the pages ---------------------------------------------------------------------------

CSS = """body{font-family:sans-serif;max-width:1300px;margin:1em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:13px;margin:0.5em 0 1.5em}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}th{background:#eee}
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:13px;color:#555}
"""


def main():
    if len(sys.argv) != 2:
        fail("usage: make_report.py DIR")
    out_dir = sys.argv[1]
    if not os.path.isdir(out_dir):
        fail(out_dir + ": no such folder")
    info = {}
    if os.path.exists(os.path.join(out_dir, "report.json")):
        with open(os.path.join(out_dir, "report.json")) as f:
            info = json.load(f)

    page = Page()
    page.heading("lightstream bench report" + (" (--quick)" if info.get("quick") else ""), 1)
    suites = info.get("suites", [])
    if suites:
        page.para("Suites run by `lightstream-server bench --report`; the CSV files beside this "
                  "page hold every row.")
        page.table(["suite", "rows", "seconds", "what"],
                   [[s["suite"], s["rows"], "%.1f" % s["seconds"], s["what"]] for s in suites])

    core_section(page, out_dir, read_csv(os.path.join(out_dir, "core.csv")))
    temporal_section(page, out_dir, read_csv(os.path.join(out_dir, "temporal.csv")))
    wire_section(page, out_dir, read_csv(os.path.join(out_dir, "wire.csv")))
    render_note = info.get("render", {}).get("note", "")
    render_section(page, out_dir, read_benchmark_csv(os.path.join(out_dir, "render.csv")),
                   render_note)
    extremes_section(page, read_csv(os.path.join(out_dir, "extremes.csv")))

    with open(os.path.join(out_dir, "report.html"), "w") as f:
        f.write("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>lightstream bench "
                "report</title><style>" + CSS + "</style></head><body>\n")
        f.write("\n".join(page.html))
        f.write("\n</body></html>\n")
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write("\n".join(page.md))
    print("\n".join(os.path.join(out_dir, i) for i in page.images))


if __name__ == "__main__":
    main()
