#!/usr/bin/python3
"""tools/demo/demo_report.py on a made-up demo folder: the report reads the nodes' stats and
frames, measures each node's error against the reference and the replay against the live node,
and the check passes a good run and fails each way a run can go wrong.

Usage: demo_report_test.py SOURCE_DIR
"""
import copy
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402

SRC = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
TOOL = os.path.join(SRC, "tools", "demo", "demo_report.py")
sys.path.insert(0, os.path.dirname(TOOL))
import demo_report  # noqa: E402

failures = []


def expect(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL: " + what)


H, W = 24, 32


def scene(brightness, shadow_x):
    """A gradient 'render' with a dark band (the shadow) at column shadow_x."""
    y, x = np.mgrid[0:H, 0:W]
    img = np.stack([0.3 + 0.4 * x / W, 0.3 + 0.4 * y / H, 0.5 * np.ones((H, W))], -1) * brightness
    img[:, max(0, shadow_x - 2):shadow_x + 2, :] *= 0.3
    return np.clip(img, 0, 1)


def write_node(d, name, frames, noise, stats_over=None, seed=0):
    os.makedirs(os.path.join(d, name, "frames"))
    rng = np.random.default_rng(seed)
    for k in range(frames):
        img = scene(1.0, 4 + k)  # the shadow moves with the sun
        if k == frames - 1:
            img = np.clip(img + noise * rng.standard_normal(img.shape), 0, 1)
        mpimg.imsave(os.path.join(d, name, "frames", "frame-%06d.png" % k), img)
    stats = {"frames": frames, "fps": 9.5, "frame_ms": {"median": 20.0, "p99": 40.0},
             "lights": {"median": 24}, "shadow_maps": {"median": 8}, "stream_lights": 1024,
             "layers_subscribed": 2, "bytes_per_second": 1500.0,
             "latency_ms": {"samples": frames, "p50": 12.0, "p99": 30.0}, "gl_errors": 0,
             "rejected": {"total": 2, "stale": 2}, "frames_not_shown": 0,
             "skipped_by_renderer": 0, "lost_frames": 0, "renderer": "llvmpipe"}
    for k, v in (stats_over or {}).items():
        stats[k] = v
    with open(os.path.join(d, name, "stats.json"), "w") as f:
        json.dump(stats, f)


def make_demo(d, frames=20):
    write_node(d, "node-24", frames, 0.02, {"lights": {"median": 24}}, seed=1)
    write_node(d, "node-216", frames, 0.005, {"lights": {"median": 216}}, seed=2)
    write_node(d, "node-replay", frames, 0.005, {"lights": {"median": 216}}, seed=2)
    os.makedirs(os.path.join(d, "reference"))
    ref = os.path.join(d, "reference", "frame-000000.png")
    mpimg.imsave(ref, scene(1.0, 4 + frames - 1))
    with open(os.path.join(d, "take.mcap.json"), "w") as f:
        json.dump({"frames": frames, "file_bytes": 12345, "complete": True, "frames_missing": 0}, f)
    manifest = {"source": "synth:park.exr", "animation": "seam-sun", "stream_lights": 1024,
                "fps": 10, "frames": frames, "client_built": True,
                "take": os.path.join(d, "take.mcap"), "reference": ref,
                "replay_node": "node-replay", "replay_of": "node-216",
                "nodes": [{"name": n, "kind": "client", "input": i, "budget": b}
                          for n, i, b in (("node-24", "relay", "--lights 24"),
                                          ("node-216", "relay", "--lights 216"),
                                          ("node-replay", "play", "--lights 216"))]}
    with open(os.path.join(d, "manifest.json"), "w") as f:
        json.dump(manifest, f)


def run(*args):
    return subprocess.run(["/usr/bin/python3", TOOL] + list(args), capture_output=True,
                          text=True, check=False)


# The error measure itself: zero for equal images, scale-aware, infinite against black.
a = scene(1.0, 10)
expect(demo_report.relative_rms(a, a) == 0.0, "relative_rms of an image with itself is 0")
lin = demo_report.srgb_to_linear
expect(abs(lin(np.array(1.0)) - 1.0) < 1e-12 and abs(lin(np.array(0.5)) - 0.214) < 1e-3,
       "sRGB decoding")
expect(demo_report.relative_rms(a, np.zeros_like(a)) == math.inf, "error against black is inf")
expect(demo_report.relative_rms(a[:10], a) is None, "shapes differ: no error")
# A backdrop where the reference is black (no scene there) is not error.
ref = a.copy()
ref[:5] = 0.0  # no scene there
sky = ref.copy()
sky[:5] = 0.8  # the node's backdrop
expect(demo_report.relative_rms(sky, ref) == 0.0, "the backdrop behind the scene does not count")
# The bound falls with the light count and is capped.
expect(demo_report.error_bound(24) > demo_report.error_bound(216) > demo_report.error_bound(1024),
       "bound falls with lights")
expect(demo_report.error_bound(1) == demo_report.ERROR_CAP, "bound capped")

with tempfile.TemporaryDirectory() as tmp:
    d = os.path.join(tmp, "demo")
    os.makedirs(d)
    make_demo(d)
    r = run("report", d)
    expect(r.returncode == 0, "report exit status 0: " + r.stderr)
    expect("| node-24" in r.stdout and "latency p99 ms" in r.stdout, "the table is printed")
    summary_path = os.path.join(d, "summary.json")
    s = json.load(open(summary_path))
    expect(s["check"]["ok"], "a good run passes: %s" % s["check"]["failures"])
    nodes = {n["name"]: n for n in s["nodes"]}
    expect(nodes["node-24"]["error"] > nodes["node-216"]["error"] > 0, "errors ordered by noise")
    expect(s["replay"]["last_frame_difference"] == 0.0, "identical replay: difference 0")
    sheet = s["outputs"].get("contact_sheet")
    expect(sheet and os.path.getsize(sheet) > 1000, "contact sheet PNG written")
    img = mpimg.imread(sheet)
    expect(img.shape[0] > 100 and img.shape[1] > 100 and float(img[..., :3].std()) > 0.01,
           "contact sheet is a picture, not blank")
    c = run("check", summary_path)
    expect(c.returncode == 0 and c.stdout.startswith("ok:"), "check of a good summary: " + c.stdout)

    def fails_with(mutate, needle):
        bad = copy.deepcopy(s)
        mutate(bad)
        p = os.path.join(tmp, "bad.json")
        json.dump(bad, open(p, "w"))
        res = run("check", p)
        expect(res.returncode == 1 and needle in res.stdout,
               "check fails with '%s'; got %d: %s" % (needle, res.returncode, res.stdout))

    def node(bad, name):
        return next(n for n in bad["nodes"] if n["name"] == name)

    fails_with(lambda b: node(b, "node-24").update(frames=0), "node-24: got no frames")
    fails_with(lambda b: node(b, "node-216").update(gl_errors=3), "3 GL errors")
    fails_with(lambda b: node(b, "node-24").update(error=0.9), "above its bound")
    fails_with(lambda b: node(b, "node-24").update(error=float("nan")), "above its bound")
    fails_with(lambda b: node(b, "node-24").update(error=0.5 * node(b, "node-216")["error"]),
               "is not worse than")
    fails_with(lambda b: b["replay"].update(last_frame_difference=0.5), "replay: node-replay")
    fails_with(lambda b: b.update(replay=None), "no replay node")
    fails_with(lambda b: node(b, "node-replay").update(frames=2), "drew 2 frames, under 3")
    fails_with(lambda b: node(b, "node-24").update(rejected=4, rejected_other=1),
               "1 messages rejected")
    fails_with(lambda b: b.update(take_frames=0), "the take holds no frames")
    fails_with(lambda b: node(b, "node-24").update(stats_found=False), "no --stats JSON")

    # A replay that is not the recording: its last frame differs from the live node's.
    d2 = os.path.join(tmp, "demo2")
    os.makedirs(d2)
    make_demo(d2)
    mpimg.imsave(os.path.join(d2, "node-replay", "frames", "frame-000019.png"), scene(0.6, 3))
    run("report", d2)
    s2 = json.load(open(os.path.join(d2, "summary.json")))
    expect(not s2["check"]["ok"] and any("replay" in f for f in s2["check"]["failures"]),
           "a different replay is caught: %s" % s2["check"]["failures"])
    # A broken folder: one line, exit 1, never a trace.
    res = run("report", os.path.join(tmp, "nowhere"))
    expect(res.returncode == 1 and "Traceback" not in res.stderr and res.stderr.count("\n") == 1,
           "missing folder: one line: %r" % res.stderr)

if failures:
    print("%d failures" % len(failures))
    sys.exit(1)
print("ok: demo_report report/check")
