#!/usr/bin/python3
"""The render-approximation table of glossy_sets_bench's CSV (issue 17, part 5).

Per half (tuning: apartment, park, studio; checking: forest, night, sunset), weighting and light
count: the largest image RMSE and max error over the half's maps, and the median frame ms, for
sets on (the paper's prefix H), off (every light) and adaptive (RenderSettings defaults), plus
the rule's accuracy gate alone (gated: its n_H range and RMSE), and the ratio of image RMSE to
the estimated lobe error over the fold candidates (what the tolerance is tuned on).

  /usr/bin/python3 bench/render/glossy_sets_table.py table.csv
"""
import csv
import statistics
import sys

HALVES = {"tuning": ["apartment", "park", "studio"], "checking": ["forest", "night", "sunset"]}


def main(path):
    rows = list(csv.DictReader(open(path)))
    for half, maps in HALVES.items():
        sel = [r for r in rows if r["map"] in maps]
        if not sel:
            continue
        print(f"\n### {half} half ({', '.join(m for m in maps if any(r['map'] == m for r in sel))})\n")
        print("| weights | N | on: rmse / max / ms | off: rmse / max / ms | adaptive: rmse / max / ms "
              "| gated: n_H, rmse |")
        print("|---|---|---|---|---|---|")
        for w in ["equal", "cells"]:
            counts = sorted({int(r["lights"]) for r in sel if r["weights"] == w})
            for n in counts:
                cell = []
                for mode in ["on", "off", "adaptive"]:
                    rs = [r for r in sel if r["weights"] == w and int(r["lights"]) == n and r["mode"] == mode]
                    if not rs:
                        cell.append("-")
                        continue
                    rm = max(float(r["rmse"]) for r in rs)
                    mx = max(float(r["max"]) for r in rs)
                    ms = statistics.median(float(r["ms"]) for r in rs)
                    cell.append(f"{100 * rm:.2f} % / {100 * mx:.1f} % / {ms:.0f}")
                gs = [r for r in sel if r["weights"] == w and int(r["lights"]) == n and r["mode"] == "gated"]
                if gs:
                    nh = sorted({int(r["n_h"]) for r in gs})
                    g = f"{nh[0]}-{nh[-1]}" if len(nh) > 1 else f"{nh[0]}"
                    cell.append(f"{g}, {100 * max(float(r['rmse']) for r in gs):.2f} %")
                else:
                    cell.append("-")
                print(f"| {w} | {n} | " + " | ".join(cell) + " |")
        ratios = [float(r["rmse"]) / float(r["estimate"]) for r in sel
                  if r["mode"].startswith("fold") and float(r["estimate"]) > 0]
        if ratios:
            print(f"\nimage RMSE / estimated lobe error over {len(ratios)} folds: "
                  f"median {statistics.median(ratios):.2f}, max {max(ratios):.2f}")
        for mode in ["on", "off", "adaptive", "gated"]:
            rs = [r for r in sel if r["mode"] == mode]
            if rs:
                worst = max(rs, key=lambda r: float(r["rmse"]))
                print(f"{mode}: worst rmse {100 * float(worst['rmse']):.2f} % "
                      f"({worst['map']} {worst['weights']} {worst['lights']})")


if __name__ == "__main__":
    main(sys.argv[1])
