#!/usr/bin/env python3
"""Which library uses which: a Mermaid diagram made from the build's own link graph.

Usage: lib_graph.py BUILD_DIR   (runs `cmake --graphviz` on it; prints the diagram)

Nodes: this project's libraries (ls_*) and executables (lightstream-*), and the outside
libraries that decide where a layer may run (OpenCV, GL, ZeroMQ, protobuf, camera SDKs).
Edges: direct link dependencies, minus those implied by a longer path (transitive reduction),
so the picture shows the layering, not every link line. Only the standard library.
"""
import re
import subprocess
import sys
import tempfile
import os

OUTSIDE = {
    "opencv": "OpenCV", "PkgConfig::ZMQ": "ZeroMQ", "protobuf::libprotobuf": "protobuf",
    "PkgConfig::ARAVIS": "Aravis", "PkgConfig::LIBCAMERA": "libcamera", "epoxy": "GL (libepoxy)",
    "PkgConfig::EPOXY": "GL (libepoxy)", "glfw": "GLFW", "assimp::assimp": "assimp",
}


def outside_name(label):
    if label.startswith("opencv_"):
        return "OpenCV"
    return OUTSIDE.get(label)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    build = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        dot = os.path.join(tmp, "deps.dot")
        subprocess.run(["cmake", f"--graphviz={dot}", "."], cwd=build, check=True,
                       capture_output=True)
        text = open(dot, encoding="utf-8").read()
    labels = dict(re.findall(r'"(node\d+)" \[ label = "([^"]+)"', text))
    edges = set()
    for a, b in re.findall(r'"(node\d+)" -> "(node\d+)"', text):
        la, lb = labels.get(a, ""), labels.get(b, "")
        ours = lambda l: l.startswith("ls_") or l.startswith("lightstream-")
        if not ours(la) or la == "ls_warnings" or la.endswith("_internal") or la.startswith("ls_proto_python"):
            continue
        if ours(lb) and lb != "ls_warnings" and not lb.endswith("_internal"):
            edges.add((la, lb))
        elif outside_name(lb):
            edges.add((la, outside_name(lb)))
    nodes = {n for e in edges for n in e}
    succ = {n: {b for a, b in edges if a == n} for n in nodes}

    def reachable(start, skip_edge):
        seen, stack = set(), [start]
        while stack:
            n = stack.pop()
            for m in succ[n]:
                if (n, m) == skip_edge or m in seen:
                    continue
                seen.add(m)
                stack.append(m)
        return seen

    reduced = sorted(e for e in edges if e[1] not in reachable(e[0], e))
    print("```mermaid")
    print("graph TD")
    ids = {n: re.sub(r"[^A-Za-z0-9_]", "_", n) for n in nodes}
    for n in sorted(nodes):
        shape = f'{ids[n]}(["{n}"])' if n.startswith("lightstream-") else (
            f'{ids[n]}[{n}]' if n.startswith("ls_") else f'{ids[n]}{{{{"{n}"}}}}')
        print(f"  {shape}")
    for a, b in reduced:
        print(f"  {ids[a]} --> {ids[b]}")
    print("```")
    return 0


if __name__ == "__main__":
    sys.exit(main())
