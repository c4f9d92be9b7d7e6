#!/usr/bin/python3
"""ctest report.quick: `lightstream-server bench --report DIR --quick` writes DIR/report.html
and DIR/report.md, every image either page references exists and is a non-empty PNG (the
8-byte signature and an IHDR chunk with a non-zero size), the plots the issue asks for are
among them, and the numerical-extremes rows never carry a non-finite value out and, where the
map has power and lights were asked for, the lights carry it.

With RENDER_CSV (a Google Benchmark CSV of render_bench) the render plot must be there too;
without one the page must say why it is left out.

Usage: check_report.py SERVER DIR [RENDER_CSV]
"""

import csv
import html.parser
import os
import re
import shutil
import struct
import subprocess
import sys

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# The plots that must be there whatever the machine (the render plot needs a render CSV).
REQUIRED = ["error-vs-n.png", "error-vs-time.png", "flicker-vs-n.png", "wire-bytes.png"]


class Images(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.src = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.src += [v for k, v in attrs if k == "src"]


def check_png(path):
    if not os.path.isfile(path):
        return "missing"
    with open(path, "rb") as f:
        head = f.read(24)
    size = os.path.getsize(path)
    if size == 0:
        return "empty"
    if head[:8] != PNG_SIGNATURE:
        return "not a PNG (signature %r)" % head[:8]
    if head[12:16] != b"IHDR":
        return "no IHDR chunk"
    w, h = struct.unpack(">II", head[16:24])
    if w == 0 or h == 0:
        return "zero size %dx%d" % (w, h)
    return None


def main():
    server, out = sys.argv[1], sys.argv[2]
    render_csv = sys.argv[3] if len(sys.argv) > 3 else None
    shutil.rmtree(out, ignore_errors=True)
    cmd = [server, "bench", "--report", out, "--quick"]
    if render_csv:
        cmd += ["--render-csv", render_csv]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if run.returncode != 0:
        sys.stderr.write(run.stdout + run.stderr)
        sys.exit("bench --report --quick failed with exit %d" % run.returncode)
    errors = []
    page = os.path.join(out, "report.html")
    md = os.path.join(out, "report.md")
    for p in (page, md):
        if not os.path.isfile(p) or os.path.getsize(p) == 0:
            errors.append(p + ": missing or empty")
    if errors:
        sys.exit("\n".join(errors))
    parser = Images()
    with open(page) as f:
        parser.feed(f.read())
    with open(md) as f:
        md_images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", f.read())
    if sorted(parser.src) != sorted(md_images):
        errors.append("report.html and report.md reference different images: %s / %s"
                      % (parser.src, md_images))
    for name in REQUIRED + (["render-frame-time.png"] if render_csv else []):
        if name not in parser.src:
            errors.append("report.html does not show " + name)
    for src in set(parser.src) | set(md_images):
        problem = check_png(os.path.join(out, src))
        if problem:
            errors.append("%s: %s" % (src, problem))
    # The render plot is left out with a note, never referenced without its file.
    with open(page) as f:
        text = f.read()
    if "render-frame-time.png" not in parser.src and "No render plot" not in text:
        errors.append("no render plot and no note saying why")
    with open(os.path.join(out, "extremes.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    cases = {r["case"] for r in rows}
    for case in ("black", "nan", "+inf", "-inf", "negative", "range-1e-8..1e8", "hot-zenith",
                 "hot-horizon", "hot-seam", "N=0", "N=1", "N=65536"):
        if case not in cases:
            errors.append("extremes.csv has no case " + case)
    for r in rows:
        if int(r["non_finite"]) or int(r["raw_non_finite"]):
            errors.append("extremes %s %s: non-finite output" % (r["case"], r["method"]))
        # Whatever the input, lights of a map with power carry all of it (N >= 1).
        if (r["conserve_expected"] == "1" and int(r["lights"]) > 0
                and float(r["map_power"]) > 0 and r["conserved"] != "1"):
            errors.append("extremes %s %s: light power %s, map power %s" % (
                r["case"], r["method"], r["light_power"], r["map_power"]))
        if r["case"] == "N=0" and int(r["lights"]) != 0:
            errors.append("extremes N=0 %s: %s lights" % (r["method"], r["lights"]))
    if errors:
        sys.exit("\n".join(errors))
    print("report ok: %d images: %s" % (len(parser.src), ", ".join(parser.src)))


if __name__ == "__main__":
    main()
