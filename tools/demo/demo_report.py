#!/usr/bin/python3
"""The main job's report (deploy/demo.sh): one summary table, a contact sheet, an MP4 per node.

    demo_report.py report DEMO_DIR      reads DEMO_DIR/manifest.json (written by demo.sh), the
                                        nodes' --stats JSON and frames, the take's inspect JSON
                                        and the reference render; writes DEMO_DIR/summary.json,
                                        DEMO_DIR/summary.md, DEMO_DIR/contact-sheet.png and, when
                                        ffmpeg is present, DEMO_DIR/<node>.mp4; prints the table.
    demo_report.py check SUMMARY_JSON   exit 1 (one line per failure) unless every node got
                                        frames without GL errors, the replay matched the
                                        recording and every error is within its bound.

Error against the reference: the relative RMS difference, in linear light (sRGB decoded), between
a node's last frame and the reference render of the same captured frame (the take's last frame,
every light of the stream, every light shadowed). All renders share one fixed exposure, so the
difference is the lights' and shadows', not the tone mapper's.

Only the standard library, numpy and matplotlib (Debian's python3-numpy, python3-matplotlib)
under /usr/bin/python3.
"""
import glob
import json
import math
import os
import shutil
import subprocess
import sys

# The bounds the check applies (docs/operations.md, "The demo"). Relative RMS error of a node's
# last frame against the reference, by the lights L it rendered: Monte Carlo-like convergence,
# coefficient / sqrt(L), capped. The coefficient is set from measured demo runs (llvmpipe,
# 320x240, park + seam-sun, --cluster, the nodes' default cell levels, the reference the full
# computation): 24 lights / 8 maps gave 0.042, 216 lights / 16 maps 0.028 (issue 17; with the
# equal layers and a light-set reference they were 0.143 and 0.048); the bound leaves about half
# above the worse of them (0.6 / sqrt(216) = 0.041), for a last frame that lags the take's.
ERROR_COEFFICIENT = 0.6      # 24 lights: 0.122; 216 lights: 0.041; 1024 lights: 0.019
ERROR_CAP = 0.5
# The node with more lights may be at most this much worse than the one with fewer (see check).
ORDER_SLACK = 1.25
# The replay node and the live node of the same budget render the same last light list: their
# last frames agree to 8-bit rounding (relative RMS; measured 0).
REPLAY_MATCH_BOUND = 0.01
# A node renders the newest frame and skips those that arrive while it draws (a slow renderer
# on a loaded machine draws few): it must draw at least this fraction of the take's frames, and
# at least MIN_FRAMES.
MIN_FRAME_FRACTION = 0.05
MIN_FRAMES = 3
# Rejections that only say the renderer fell behind (a layer of a frame older than the newest,
# or one seen twice): counted in the table, not failures. Every other reason is.
LAGGING_REJECTIONS = ("stale", "duplicate")


def load_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def read_png(path):
    """An RGB float image in [0, 1] (matplotlib reads PNG without Pillow)."""
    import matplotlib.image as mpimg  # noqa: PLC0415 (only when images are read)
    import numpy as np  # noqa: PLC0415
    img = mpimg.imread(path)
    if img.dtype != np.float32 and img.dtype != np.float64:
        img = img.astype(np.float64) / 255.0
    if img.ndim == 2:
        img = np.stack([img] * 3, axis=-1)
    return np.asarray(img[..., :3], dtype=np.float64)


def srgb_to_linear(c):
    import numpy as np  # noqa: PLC0415
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def relative_rms(image, reference):
    """sqrt(mean (a - r)^2) / sqrt(mean r^2) in linear light over the pixels the reference's
    scene covers (not black: the nodes draw the environment image behind the scene, the
    reference, rendered from a light list, has none); None if the shapes differ."""
    import numpy as np  # noqa: PLC0415
    a, r = srgb_to_linear(image), srgb_to_linear(reference)
    if a.shape != r.shape:
        return None
    covered = np.any(r > 0, axis=-1) if r.ndim == 3 else r > 0
    if np.any(covered):
        a, r = a[covered], r[covered]
    den = math.sqrt(float(np.mean(r * r)))
    if den == 0.0:
        return 0.0 if float(np.max(np.abs(a))) == 0.0 else math.inf
    return math.sqrt(float(np.mean((a - r) ** 2))) / den


def frames_of(node_dir):
    return sorted(glob.glob(os.path.join(node_dir, "frames", "frame-*.png")))


def error_bound(lights):
    if not lights or lights <= 0:
        return ERROR_CAP
    return min(ERROR_CAP, ERROR_COEFFICIENT / math.sqrt(lights))


def get(d, *keys):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def summarize(demo_dir):
    manifest = load_json(os.path.join(demo_dir, "manifest.json"))
    take = manifest.get("take")
    take_info = None
    if take and os.path.exists(take + ".json"):
        take_info = load_json(take + ".json")
    reference = manifest.get("reference")
    ref_img = read_png(reference) if reference and os.path.exists(reference) else None

    nodes = []
    last_images = {}
    last_lists = {}  # listen nodes: the last light list each received
    for n in manifest["nodes"]:
        d = os.path.join(demo_dir, n["name"])
        row = {"name": n["name"], "kind": n.get("kind", "client"), "input": n.get("input", ""),
               "budget": n.get("budget", "")}
        stats_path = os.path.join(d, "stats.json")
        if row["kind"] == "listen":
            # The build has no render client: a listen node's light frames (its --json).
            lst = load_json(os.path.join(d, "lights.json")) if os.path.exists(
                os.path.join(d, "lights.json")) else {"frames": []}
            frames = lst.get("frames", [])
            row.update(frames=len(frames), lights=len(frames[-1]["lights"]) if frames else 0)
            if frames:
                last_lists[n["name"]] = frames[-1]["lights"]
            nodes.append(row)
            continue
        s = load_json(stats_path) if os.path.exists(stats_path) else {}
        pngs = frames_of(d)
        row.update(
            frames=s.get("frames", 0), frames_written=len(pngs), fps=s.get("fps"),
            frame_ms_median=get(s, "frame_ms", "median"), frame_ms_p99=get(s, "frame_ms", "p99"),
            lights=get(s, "lights", "median"), shadow_maps=get(s, "shadow_maps", "median"),
            stream_lights=s.get("stream_lights"), layers=s.get("layers_subscribed"),
            bytes_per_second=s.get("bytes_per_second"),
            latency_p50_ms=get(s, "latency_ms", "p50"), latency_p99_ms=get(s, "latency_ms", "p99"),
            gl_errors=s.get("gl_errors"), rejected=get(s, "rejected", "total"),
            rejected_other=sum(v for k, v in (s.get("rejected") or {}).items()
                               if k != "total" and k not in LAGGING_REJECTIONS),
            # frames the node never showed: skipped while it was busy drawing (not link loss),
            # and lost on the way (never arrived whole)
            skipped_by_renderer=s.get("skipped_by_renderer"), lost_frames=s.get("lost_frames"),
            renderer=s.get("renderer"),
            stats_found=bool(s))
        row["error_bound"] = error_bound(row["lights"])
        row["error"] = None
        if pngs:
            last = read_png(pngs[-1])
            last_images[n["name"]] = last
            if ref_img is not None:
                row["error"] = relative_rms(last, ref_img)
        row["last_frame"] = pngs[-1] if pngs else None
        nodes.append(row)

    replay = None
    if manifest.get("replay_node") and manifest.get("replay_of"):
        a, b = manifest["replay_node"], manifest["replay_of"]
        diff = None
        if a in last_images and b in last_images:
            diff = relative_rms(last_images[a], last_images[b])
        elif a in last_lists and b in last_lists:
            # listen nodes: the last light lists, equal (0) or not (1)
            diff = 0.0 if last_lists[a] == last_lists[b] else 1.0
        rnode = next((r for r in nodes if r["name"] == a), {})
        replay = {"node": a, "live_node": b, "last_frame_difference": diff,
                  "bound": REPLAY_MATCH_BOUND, "frames": rnode.get("frames"),
                  "recorded_frames": take_info.get("frames") if take_info else None}

    summary = {
        "demo_dir": os.path.abspath(demo_dir),
        "source": manifest.get("source"), "animation": manifest.get("animation"),
        "stream_lights": manifest.get("stream_lights"), "fps": manifest.get("fps"),
        "frames_published": manifest.get("frames"),
        "client_built": manifest.get("client_built", True),
        "take": take, "take_frames": take_info.get("frames") if take_info else None,
        "take_bytes": take_info.get("file_bytes") if take_info else None,
        "take_complete": take_info.get("complete") if take_info else None,
        "take_frames_missing": take_info.get("frames_missing") if take_info else None,
        "reference": reference, "nodes": nodes, "replay": replay,
        "bounds": {"error_coefficient": ERROR_COEFFICIENT, "error_cap": ERROR_CAP,
                   "replay_match": REPLAY_MATCH_BOUND, "min_frame_fraction": MIN_FRAME_FRACTION,
                   "min_frames": MIN_FRAMES},
        "outputs": {},
    }
    return summary, last_images, ref_img


def fmt(v, spec="{:.1f}", none="-"):
    if v is None:
        return none
    if isinstance(v, float) and not math.isfinite(v):
        return "inf"
    return spec.format(v)


def table(summary):
    head = ["node", "input", "budget", "frames", "fps", "lights", "shadow maps", "bytes/s",
            "latency p50 ms", "latency p99 ms", "error vs ref", "bound"]
    rows = []
    for r in summary["nodes"]:
        if r["kind"] == "listen":
            rows.append([r["name"], r["input"], r["budget"], str(r["frames"]), "-",
                         str(r["lights"]), "-", "-", "-", "-", "-", "-"])
            continue
        # A replayed frame carries the recording's times: its "latency" is the take's age.
        replayed = r["input"] == "play"
        rows.append([r["name"], r["input"], r["budget"], str(r["frames"]), fmt(r["fps"]),
                     fmt(r["lights"], "{:.0f}"), fmt(r["shadow_maps"], "{:.0f}"),
                     fmt(r["bytes_per_second"], "{:.0f}"),
                     "n/a" if replayed else fmt(r["latency_p50_ms"], "{:.1f}"),
                     "n/a" if replayed else fmt(r["latency_p99_ms"], "{:.1f}"),
                     fmt(r["error"], "{:.4f}"), fmt(r["error_bound"], "{:.3f}")])
    widths = [max(len(h), *(len(row[i]) for row in rows)) if rows else len(h)
              for i, h in enumerate(head)]
    line = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    out = [line(head), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(row) for row in rows]
    return "\n".join(out)


def contact_sheet(summary, ref_img, path, columns=4):
    """Rows: the reference, then each node; columns: frames spread over the run (the change)."""
    import matplotlib  # noqa: PLC0415
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    rows = [r for r in summary["nodes"] if r["kind"] != "listen" and r.get("frames_written")]
    if not rows:
        return False
    n_rows = len(rows) + (1 if ref_img is not None else 0)
    h, w = ref_img.shape[:2] if ref_img is not None else read_png(rows[0]["last_frame"]).shape[:2]
    fig_w = columns * 2.4
    fig, axes = plt.subplots(n_rows, columns, figsize=(fig_w, n_rows * 2.4 * h / w + 0.6),
                             squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    i = 0
    if ref_img is not None:
        axes[0][columns - 1].imshow(ref_img)
        axes[0][columns - 1].set_title("reference: last frame,\nall %s lights" %
                                       summary.get("stream_lights"), fontsize=7)
        axes[0][0].text(0.0, 0.5, "reference render\n(every light shadowed)", fontsize=8,
                        va="center", transform=axes[0][0].transAxes)
        i = 1
    for r in rows:
        d = os.path.join(summary["demo_dir"], r["name"])
        pngs = frames_of(d)
        picks = sorted({round(k * (len(pngs) - 1) / max(1, columns - 1)) for k in range(columns)})
        for c, k in enumerate(picks):
            ax = axes[i][c]
            ax.imshow(read_png(pngs[k]))
            title = "%s  frame %d/%d" % (r["name"], k + 1, len(pngs))
            if c == len(picks) - 1 and r.get("error") is not None:
                title += "\n%s lights, err %.3f" % (fmt(r["lights"], "{:.0f}"), r["error"])
            elif c == 0:
                title += "\n%s" % r["budget"]
            ax.set_title(title, fontsize=7)
        i += 1
    fig.suptitle("lightstream demo: %s, %s (time runs left to right)" %
                 (os.path.basename(summary.get("source") or ""), summary.get("animation")),
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def mp4s(summary, fps):
    ffmpeg = shutil.which("ffmpeg")
    made = {}
    if not ffmpeg:
        return made
    for r in summary["nodes"]:
        if r["kind"] == "listen" or not r.get("frames_written"):
            continue
        d = os.path.join(summary["demo_dir"], r["name"])
        out = os.path.join(summary["demo_dir"], r["name"] + ".mp4")
        for codec in (["-c:v", "libx264", "-pix_fmt", "yuv420p"], ["-c:v", "mpeg4", "-q:v", "3"]):
            cmd = [ffmpeg, "-y", "-loglevel", "error", "-framerate", str(fps), "-i",
                   os.path.join(d, "frames", "frame-%06d.png")] + codec + [out]
            if subprocess.run(cmd, check=False).returncode == 0 and os.path.getsize(out) > 0:
                made[r["name"]] = out
                break
    return made


def cmd_report(demo_dir):
    summary, _, ref_img = summarize(demo_dir)
    out = summary["outputs"]
    sheet = os.path.join(demo_dir, "contact-sheet.png")
    if contact_sheet(summary, ref_img, sheet):
        out["contact_sheet"] = os.path.abspath(sheet)
    out["mp4"] = {k: os.path.abspath(v) for k, v in mp4s(summary, summary.get("fps") or 10).items()}
    if summary.get("take"):
        out["take"] = os.path.abspath(summary["take"])
    text = table(summary)
    summary["table"] = text
    failures = check(summary)
    summary["check"] = {"ok": not failures, "failures": failures}
    with open(os.path.join(demo_dir, "summary.json"), "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2)
        f.write("\n")
    with open(os.path.join(demo_dir, "summary.md"), "w", encoding="utf-8") as f:
        f.write(text + "\n")
    print(text)
    if summary["replay"]:
        rp = summary["replay"]
        print("replay: %s drew %s of the take's %s frames; its last frame differs from %s's by %s "
              "(bound %.3g)" % (rp["node"], rp["frames"], rp["recorded_frames"], rp["live_node"],
                                fmt(rp["last_frame_difference"], "{:.2e}"), rp["bound"]))
    for f_ in failures:
        print("check: FAIL: " + f_)
    return 0


def check(summary):
    """The failures (empty: the demo did what it says)."""
    fail = []
    nodes = summary.get("nodes") or []
    if not nodes:
        return ["no nodes in the summary"]
    take_frames = summary.get("take_frames")
    if not take_frames:
        fail.append("the take holds no frames")
    if summary.get("take_complete") is False:
        fail.append("the take is not complete (no summary/index)")
    for r in nodes:
        name = r["name"]
        if not r.get("frames"):
            fail.append("%s: got no frames" % name)
            continue
        if r["kind"] == "listen":
            continue
        if not r.get("stats_found"):
            fail.append("%s: no --stats JSON" % name)
        if r.get("gl_errors"):
            fail.append("%s: %s GL errors" % (name, r["gl_errors"]))
        if r.get("rejected_other"):
            fail.append("%s: %s messages rejected (not for lagging)" % (name, r["rejected_other"]))
        if r.get("frames_written") != r.get("frames"):
            fail.append("%s: %s frames drawn but %s written" % (name, r.get("frames"),
                                                                r.get("frames_written")))
        if take_frames and r["frames"] < max(MIN_FRAMES, MIN_FRAME_FRACTION * take_frames):
            fail.append("%s: drew %d frames, under %d or %.0f %% of the take's %d" %
                        (name, r["frames"], MIN_FRAMES, 100 * MIN_FRAME_FRACTION, take_frames))
        e = r.get("error")
        if e is None:
            fail.append("%s: no error against the reference (frame or reference missing)" % name)
        elif not math.isfinite(e) or e > r["error_bound"]:
            fail.append("%s: error %.4g against the reference above its bound %.4g (%s lights)" %
                        (name, e, r["error_bound"], r.get("lights")))
    # More lights, less error (the budget buys accuracy) -- up to ORDER_SLACK: with cell levels
    # both nodes are near the floor their clustered shadow maps leave (the 216-light node shares
    # 16 maps, the 24-light node 8), and a short run's last sun position can swap them by a few
    # per cent (40 frames: 0.0243 against 0.0250).
    live = [r for r in nodes if r["kind"] == "client" and r.get("error") is not None
            and r.get("input") == "relay"]
    for a in live:
        for b in live:
            if ((a.get("lights") or 0) < (b.get("lights") or 0)
                    and a["error"] * ORDER_SLACK <= b["error"]):
                fail.append("%s (%s lights, error %.4g) is not worse than %s (%s lights, error "
                            "%.4g)" % (a["name"], a["lights"], a["error"], b["name"], b["lights"],
                                       b["error"]))
    rp = summary.get("replay")
    if not rp:
        fail.append("no replay node")
    else:
        d = rp.get("last_frame_difference")
        if d is None:
            fail.append("replay: no last frames to compare (%s, %s)" % (rp["node"],
                                                                       rp["live_node"]))
        elif not math.isfinite(d) or d > rp["bound"]:
            fail.append("replay: %s's last frame differs from %s's by %.4g (bound %.3g)" %
                        (rp["node"], rp["live_node"], d, rp["bound"]))
    return fail


def cmd_check(path):
    summary = load_json(path)
    failures = check(summary)
    for f_ in failures:
        print("FAIL: " + f_)
    if not failures:
        rendered = summary.get("client_built", True)
        print("ok: %d nodes got frames, the replay matched the recording%s" %
              (len(summary["nodes"]), ", errors within bounds" if rendered else
               " (listen nodes: the same last light list)"))
    return 1 if failures else 0


def main(argv):
    if len(argv) != 3 or argv[1] not in ("report", "check"):
        print(__doc__.strip().splitlines()[0])
        print("usage: demo_report.py report DEMO_DIR | check SUMMARY_JSON", file=sys.stderr)
        return 2
    try:
        return cmd_report(argv[2]) if argv[1] == "report" else cmd_check(argv[2])
    except (OSError, ValueError, KeyError) as e:
        print("demo_report.py: %s" % e, file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
