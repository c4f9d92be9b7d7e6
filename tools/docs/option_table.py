#!/usr/bin/env python3
"""The option table of docs/usage.md, made from the programs' own --help.

Usage: option_table.py BIN_DIR [--write FILE | --check FILE]
  (no mode)  print the table (markdown) to stdout
  --write    replace the block between <!-- options:begin --> and <!-- options:end --> in FILE
  --check    exit 1 (saying which rows differ) when FILE's block is not the table of these
             builds: the docs match the code, or the test that runs this fails

One row per option name: the commands that take it and what it means (the help line of the
first command, in the order below). Only the standard library.
"""
import re
import subprocess
import sys

BEGIN = "<!-- options:begin -->"
END = "<!-- options:end -->"


def help_text(argv):
    r = subprocess.run(argv + ["--help"], capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise SystemExit(f"option_table.py: {' '.join(argv)} --help exited {r.returncode}: {r.stderr.strip()}")
    return r.stdout


def parse_options(text):
    """[(names, type, description)] of a CLI11 help page's Options section."""
    out = []
    section = None
    for line in text.splitlines():
        if re.match(r"^[A-Z][A-Za-z ]*:$", line):
            section = line[:-1]
            continue
        if section != "Options":
            continue
        m = re.match(r"^  (-\S+(?: \S+)*?)(?:  +(.*))?$", line)
        if m and line.startswith("  -"):
            head, desc = m.group(1), (m.group(2) or "")
            parts = head.split(" ", 1)
            names = parts[0]
            typ = parts[1] if len(parts) > 1 else ""
            out.append([names, typ, desc.strip()])
        elif out and line.startswith("    "):
            out[-1][2] = (out[-1][2] + " " + line.strip()).strip()
    return out


def subcommands(text):
    names = []
    section = None
    for line in text.splitlines():
        if re.match(r"^[A-Z][A-Za-z ]*:$", line):
            section = line[:-1]
            continue
        if section == "Subcommands":
            m = re.match(r"^  (\S+)", line)
            if m:
                names.append(m.group(1))
    return names


def commands(bin_dir):
    server = f"{bin_dir}/lightstream-server"
    client = f"{bin_dir}/lightstream-client"
    found = []
    import os
    if os.access(server, os.X_OK):
        top = help_text([server])
        for sub in subcommands(top):
            text = help_text([server, sub])
            nested = subcommands(text)
            if nested:
                for n in nested:
                    found.append((f"{sub} {n}", help_text([server, sub, n])))
            else:
                found.append((sub, text))
    if os.access(client, os.X_OK):
        found.append(("lightstream-client", help_text([client])))
    return found


def clean(desc):
    desc = re.sub(r"\s+", " ", desc)
    return desc.replace("|", "\\|")


def table(bin_dir):
    rows = {}
    order = []
    for cmd, text in commands(bin_dir):
        for names, typ, desc in parse_options(text):
            long = [n for n in names.split(",") if n.startswith("--")]
            key = long[0] if long else names
            if key in ("--help", "--help-all", "--version"):
                continue
            if key not in rows:
                rows[key] = {"names": names, "commands": [], "desc": desc, "type": typ}
                order.append(key)
            rows[key]["commands"].append(cmd)
    lines = ["| option | commands | meaning (help of the first command) |", "|---|---|---|"]
    for key in sorted(order, key=lambda k: k.lstrip("-")):
        r = rows[key]
        lines.append(f"| `{r['names']}` | {', '.join(r['commands'])} | {clean(r['desc'])} |")
    return "\n".join(lines) + "\n"


def main():
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    bin_dir = args[0]
    t = table(bin_dir)
    if len(args) == 1:
        sys.stdout.write(t)
        return 0
    mode, path = args[1], args[2]
    doc = open(path, encoding="utf-8").read()
    if BEGIN not in doc or END not in doc:
        print(f"option_table.py: {path} has no {BEGIN} ... {END} block", file=sys.stderr)
        return 1
    head, rest = doc.split(BEGIN, 1)
    old, tail = rest.split(END, 1)
    if mode == "--write":
        open(path, "w", encoding="utf-8").write(head + BEGIN + "\n" + t + END + tail)
        return 0
    if mode == "--check":
        if old.strip() == t.strip():
            return 0
        want, have = set(t.strip().splitlines()), set(old.strip().splitlines())
        for line in sorted(want - have):
            print(f"option_table.py: {path} lacks: {line}", file=sys.stderr)
        for line in sorted(have - want):
            print(f"option_table.py: {path} has, the programs do not: {line}", file=sys.stderr)
        print(f"option_table.py: regenerate with: tools/docs/option_table.py {bin_dir} --write {path}",
              file=sys.stderr)
        return 1
    print(f"option_table.py: unknown mode {mode}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
