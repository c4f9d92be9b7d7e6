#!/usr/bin/python3
"""Repair the sun of data/hdri/park.exr (data/README.md, "park.exr: the repaired sun").

The bundled park map's sun is blue only: a 6 x 6 pixel block around it has red = green = 0 and a
blue channel that rings (peak 11800, lobes down to -1876). The ringing is a Lanczos-3 resampling
of a point-like source (a fit of one scaled, separable Lanczos-3 kernel matches the block to 8%
rms), so the block's net blue (lobes included) is the resampled sun's blue power: a resampling
kernel's weights sum to 1. Red and green, zero over the kernel's whole 6 x 6 footprint, were lost
before or in that resampling (an infinite or NaN source value spreads over the footprint); they
cannot be recovered, only given a plausible value.

The repair, in the block only (every other pixel is kept bit for bit):
  1. background: each channel of the block is inpainted harmonically (Laplace's equation) from
     the undamaged pixels around it: the sky and the sun's halo under the sun, no ring, no peak;
  2. sun blue power: the block's net blue power (radiance x solid angle, ringing included) minus
     the background's blue power, placed on the block's central 2 x 2 pixels (where the fitted
     point lies) in proportion to their measured blue;
  3. sun colour: the chromaticity of the halo's excess over the sky, measured on the undamaged
     rings 1-2 pixels around the block minus the sky 9-11 pixels out (r 0.41, g 0.35, b 0.24:
     a low, warm sun); red and green are the sun's blue times r/b and g/b.
The written file is half float, ZIP (lossless) compressed, through build/bin/hdr_convert.

Usage: repair_park.py [--hdr-convert build/bin/hdr_convert] [--json numbers.json] IN.exr OUT.exr
The input is the original map (git show 34b1915:data/hdri/park.exr > park-original.exr); a map
without the damaged block is reported and left alone (exit 0, nothing written).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np


def read_pfm(path):
    with open(path, "rb") as f:
        if f.readline().strip() != b"PF":
            raise ValueError(path + ": not an RGB PFM")
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.fromfile(f, dtype="<f4" if scale < 0 else ">f4", count=3 * w * h)
    return data.reshape(h, w, 3)[::-1].copy()  # PFM stores the bottom row first


def write_pfm(path, img):
    h, w, _ = img.shape
    with open(path, "wb") as f:
        f.write(b"PF\n%d %d\n-1.0\n" % (w, h))
        f.write(np.ascontiguousarray(img[::-1], dtype="<f4").tobytes())


def convert(tool, src, dst, half=False):
    subprocess.run([tool] + (["--half"] if half else []) + [src, dst], check=True)


def solid_angles(h, w):
    """Solid angle of each row's pixels of a full-sphere equirect map (sr)."""
    rows = np.arange(h)
    return (2 * np.pi / w) * (np.cos(rows / h * np.pi) - np.cos((rows + 1) / h * np.pi))


def luminance(rgb):
    return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]


def find_block(img):
    """The damaged block: the bounding box of the pixels with red = green = 0 and blue > 100."""
    dead = (np.abs(img[..., 0]) < 1e-3) & (np.abs(img[..., 1]) < 1e-3)
    hot = dead & (np.abs(img[..., 2]) > 100.0)
    if not hot.any():
        return None
    ys, xs = np.nonzero(hot)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    # Grow to every dead pixel touching the box (the footprint's low-valued edge)
    while True:
        g = dead[max(y0 - 1, 0):y1 + 1, max(x0 - 1, 0):x1 + 1]
        gy, gx = np.nonzero(g)
        ny0, ny1 = max(y0 - 1, 0) + gy.min(), max(y0 - 1, 0) + gy.max() + 1
        nx0, nx1 = max(x0 - 1, 0) + gx.min(), max(x0 - 1, 0) + gx.max() + 1
        if (ny0, ny1, nx0, nx1) == (y0, y1, x0, x1):
            break
        y0, y1, x0, x1 = ny0, ny1, nx0, nx1
    return int(y0), int(y1), int(x0), int(x1)


def lanczos(x, n=3):
    x = np.asarray(x, float)
    out = np.sinc(x) * np.sinc(x / n)
    out[np.abs(x) >= n] = 0.0
    return out


def lanczos_fit(blue, y0, x0):
    """Best single separable Lanczos-3 point (y, x, amplitude, relative rms) for the block."""
    h, w = blue.shape
    best = None
    for py in np.linspace(y0, y0 + h, 121):
        ky = lanczos(np.arange(y0, y0 + h) + 0.5 - py)
        for px in np.linspace(x0, x0 + w, 121):
            m = np.outer(ky, lanczos(np.arange(x0, x0 + w) + 0.5 - px))
            mm = (m * m).sum()
            if mm <= 0:
                continue
            a = (m * blue).sum() / mm
            res = ((blue - a * m) ** 2).sum()
            if best is None or res < best[0]:
                best = (res, py, px, a)
    res, py, px, a = best
    return py, px, a, float(np.sqrt(res / (blue ** 2).sum()))


def harmonic_inpaint(img, y0, y1, x0, x1, iterations=4000):
    """Each channel of img[y0:y1, x0:x1] solving Laplace's equation, the ring around as boundary."""
    out = img.astype(np.float64).copy()
    region = out[y0 - 1:y1 + 1, x0 - 1:x1 + 1]
    inner = np.zeros(region.shape[:2], bool)
    inner[1:-1, 1:-1] = True
    # Start from the boundary's mean, then Jacobi iterations (a 6 x 6 block converges in far fewer)
    region[inner] = region[~inner].mean(axis=0)
    for _ in range(iterations):
        avg = 0.25 * (region[:-2, 1:-1] + region[2:, 1:-1] + region[1:-1, :-2] + region[1:-1, 2:])
        region[1:-1, 1:-1] = avg
    return out[y0:y1, x0:x1]


def ring(img, y0, y1, x0, x1, r0, r1):
    """Mean rgb of the pixels whose Chebyshev distance from the block is in [r0, r1]."""
    h, w, _ = img.shape
    yy, xx = np.mgrid[0:h, 0:w]
    dy = np.maximum(np.maximum(y0 - yy, yy - (y1 - 1)), 0)
    dx = np.maximum(np.maximum(x0 - xx, xx - (x1 - 1)), 0)
    d = np.maximum(dy, dx)
    m = (d >= r0) & (d <= r1)
    return img[m].astype(np.float64).mean(axis=0)


def numbers(img, y0, y1, x0, x1):
    """Power of the block and the map (radiance x sr), luminance max, upper-hemisphere figures."""
    h, w, _ = img.shape
    dw = solid_angles(h, w)[:, None]
    f = img.astype(np.float64)
    block = (f[y0:y1, x0:x1] * dw[y0:y1, :, None]).sum(axis=(0, 1))
    upper = f[:h // 2]
    upper_power = (upper * dw[:h // 2, :, None]).sum(axis=(0, 1))
    # Horizontal illuminance of the sky without the block: Y cos(theta) over the upper half
    theta = (np.arange(h // 2) + 0.5) / h * np.pi
    sky = upper.copy()
    sky[y0:y1, x0:x1] = 0.0  # the block lies in the upper half (the sun is up)
    sky_horizontal = float((luminance(sky) * (dw[:h // 2, 0] * np.cos(theta))[:, None]).sum())
    return {
        "block_power_rgb": [float(v) for v in block],
        "block_luminous_power": float(luminance(block)),
        "luminance_max": float(luminance(f).max()),
        "upper_power_rgb": [float(v) for v in upper_power],
        "upper_luminous_power": float(luminance(upper_power)),
        "block_share_of_upper_luminous_power": float(luminance(block) / luminance(upper_power)),
        "sky_horizontal_illuminance": sky_horizontal,
        "sun_normal_over_sky_horizontal": float(luminance(block) / sky_horizontal),
        "negative_values": int((f < 0).sum()),
        "min_value": float(f.min()),
    }


def repair(img):
    block = find_block(img)
    if block is None:
        return None, None
    y0, y1, x0, x1 = block
    h, w, _ = img.shape
    dw = solid_angles(h, w)[y0:y1, None]
    measured = img[y0:y1, x0:x1].astype(np.float64)
    fit = lanczos_fit(measured[..., 2], y0, x0)

    background = harmonic_inpaint(img, y0, y1, x0, x1)
    sun_blue_power = float(((measured[..., 2] - background[..., 2]) * dw).sum())

    # The halo's colour: its excess over the sky, next to the block
    halo = ring(img, y0, y1, x0, x1, 1, 2)
    sky = ring(img, y0, y1, x0, x1, 9, 11)
    excess = halo - sky
    chroma = excess / excess.sum()

    # The sun on the central 2 x 2, in proportion to the measured blue there
    cy, cx = (y0 + y1) // 2 - 1, (x0 + x1) // 2 - 1
    core = np.zeros(measured.shape[:2])
    core[cy - y0:cy - y0 + 2, cx - x0:cx - x0 + 2] = np.clip(
        measured[cy - y0:cy - y0 + 2, cx - x0:cx - x0 + 2, 2], 0.0, None)
    weight = core / core.sum()
    sun_blue = sun_blue_power * weight / dw  # radiance
    sun = np.stack([sun_blue * chroma[0] / chroma[2], sun_blue * chroma[1] / chroma[2], sun_blue],
                   axis=-1)

    out = img.copy()
    out[y0:y1, x0:x1] = (background + sun).astype(np.float32)
    info = {
        "block": {"rows": [y0, y1], "cols": [x0, x1]},
        "lanczos3_fit": {"y": fit[0], "x": fit[1], "amplitude": fit[2], "relative_rms": fit[3]},
        "sun_blue_power": sun_blue_power,
        "halo_rgb_rings_1_2": [float(v) for v in halo],
        "sky_rgb_rings_9_11": [float(v) for v in sky],
        "sun_chromaticity": [float(v) for v in chroma],
        "sun_pixels_rgb": [[float(v) for v in px] for px in
                           out[cy:cy + 2, cx:cx + 2].reshape(-1, 3)],
    }
    return out, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--hdr-convert", default=os.path.join("build", "bin", "hdr_convert"))
    ap.add_argument("--json", help="write the before/after numbers here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "in.pfm")
        convert(args.hdr_convert, args.input, src)
        img = read_pfm(src)
        out, info = repair(img)
        if out is None:
            print(f"{args.input}: no blue-only sun block found; nothing to repair")
            return 0
        b = info["block"]
        y0, y1, x0, x1 = b["rows"][0], b["rows"][1], b["cols"][0], b["cols"][1]
        # Half precision is what the file stores: round before measuring, and check that every
        # pixel outside the block is unchanged.
        out = out.astype(np.float16).astype(np.float32)
        keep = np.ones(img.shape[:2], bool)
        keep[y0:y1, x0:x1] = False
        if not np.array_equal(out[keep], img[keep]):
            print("error: pixels outside the block changed", file=sys.stderr)
            return 1
        report = {"repair": info, "before": numbers(img, y0, y1, x0, x1),
                  "after": numbers(out, y0, y1, x0, x1)}
        dst = os.path.join(tmp, "out.pfm")
        write_pfm(dst, out)
        convert(args.hdr_convert, dst, args.output, half=True)
        # Read the written file back: exactly the repaired values
        check = os.path.join(tmp, "check.pfm")
        convert(args.hdr_convert, args.output, check)
        if not np.array_equal(read_pfm(check), out):
            print("error: the written file does not read back as written", file=sys.stderr)
            return 1
    text = json.dumps(report, indent=2)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
