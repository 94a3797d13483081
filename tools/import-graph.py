#!/usr/bin/env python3
"""Prints the import graph between the top-level modules of the library (src/).

An edge A -> B means a file of module A names `crate::B` (or reaches B through
`super::`). Comments, string literals, `#[cfg(test)]` items and the binary
(src/main.rs, src/cli/) are not read. Exits 1 naming the cycle when the graph has
one, or naming an edge that goes up the layering below; 0 otherwise.

Usage: python3 tools/import-graph.py [SRC_DIR]   (default: src next to tools/)
"""

import re
import sys
from pathlib import Path

# Bottom first: a module may use only modules listed before it. Modules not listed
# are not checked against the order (the cycle check still covers them).
LAYERS = [
    "store",
    "clock",
    "model",
    "world",
    "bed",
    "impact",
    "log",
    "job",
    "rundir",
    "runner",
    "lab",
]

BINARY = ("main.rs", "cli")


def strip_comments_and_strings(text):
    """The code with comments, string and char literals blanked out (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    out.append("\n" if text[i] == "\n" else "")
                    i += 1
        elif c == "r" and re.match(r'r#*"', text[i:]) and not re.match(r"[^\Wb]", text[i - 1 : i] or " "):
            hashes = re.match(r"r(#*)\"", text[i:]).group(1)
            end = text.find('"' + hashes, i + 2 + len(hashes))
            end = n if end < 0 else end + 1 + len(hashes)
            out.append('""' + "\n" * text.count("\n", i, end))
            i = end
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i : i + 4] + "  "):
            m = re.match(r"'(\\[^']*|[^\\'])'", text[i:])
            i += len(m.group(0)) if m else 1
            out.append("' '")
        else:
            out.append(c)
            i += 1
    return "".join(out)


def skip_item(code, at):
    """Index just past the item starting at `at`: through its `;` or its `{...}` block."""
    semi, brace = code.find(";", at), code.find("{", at)
    if brace < 0 or (0 <= semi < brace):
        return len(code) if semi < 0 else semi + 1
    depth, i = 0, brace
    while i < len(code):
        if code[i] == "{":
            depth += 1
        elif code[i] == "}":
            depth -= 1
            if depth == 0:
                return i + 1
        i += 1
    return len(code)


def without_test_items(code):
    """The code with every `#[cfg(test)]` item removed, and the names of test-only
    file modules (`#[cfg(test)] mod name;`)."""
    test_mods = set()
    pieces, at = [], 0
    for m in re.finditer(r"#\[cfg\(test\)\]", code):
        if m.start() < at:
            continue
        pieces.append(code[at : m.start()])
        end = skip_item(code, m.end())
        decl = re.match(r"\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*;", code[m.end() : end])
        if decl:
            test_mods.add(decl.group(1))
        at = end
    pieces.append(code[at:])
    return "".join(pieces), test_mods


def module_path(src, file):
    """Module path of a file below src: src/a.rs and src/a/mod.rs are ["a"]."""
    parts = list(file.relative_to(src).with_suffix("").parts)
    if parts[-1] == "mod":
        parts.pop()
    return parts


def brace_group_heads(code, open_at):
    """First segments of the paths inside the `{...}` group opening at `open_at`."""
    depth, i, heads, start = 0, open_at, [], open_at + 1
    while i < len(code):
        c = code[i]
        if c == "{":
            depth += 1
            if depth == 1:
                start = i + 1
        elif c in ",}" and depth == 1:
            m = re.match(r"\s*(\w+)", code[start:i])
            if m:
                heads.append(m.group(1))
            start = i + 1
            if c == "}":
                return heads
        elif c == "}":
            depth -= 1
        i += 1
    return heads


def targets(code, path):
    """Top-level modules this file's code names."""
    found = set()
    for m in re.finditer(r"\b(?:crate::|((?:super::)+))", code):
        base = []
        if m.group(1):
            ups = m.group(1).count("super::")
            if ups > len(path):
                continue
            base = path[: len(path) - ups]
        if base:
            found.add(base[0])
        elif code.startswith("{", m.end()):
            found.update(brace_group_heads(code, m.end()))
        else:
            head = re.match(r"\w+", code[m.end() :])
            if head:
                found.add(head.group(0))
    return found


def graph(src):
    modules = set()
    for p in src.iterdir():
        if p.name in BINARY or p.name == "lib.rs":
            continue
        if p.is_dir() and (p / "mod.rs").exists():
            modules.add(p.name)
        elif p.suffix == ".rs":
            modules.add(p.stem)
    edges = {m: set() for m in modules}
    files = sorted(f for f in src.rglob("*.rs") if f.relative_to(src).parts[0] not in BINARY)
    codes, test_files = {}, set()
    for f in files:
        code, test_mods = without_test_items(strip_comments_and_strings(f.read_text()))
        codes[f] = code
        here = f.parent if f.name in ("mod.rs", "lib.rs") else f.with_suffix("")
        for t in test_mods:
            test_files.update({here / f"{t}.rs", here / t / "mod.rs"})
    for f in files:
        if f in test_files or f.name == "lib.rs":
            continue
        path = module_path(src, f)
        for t in targets(codes[f], path):
            if t in modules and t != path[0]:
                edges[path[0]].add(t)
    return edges


def find_cycle(edges):
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == "open":
                return stack[stack.index(t) :] + [t]
            if t not in state:
                cycle = visit(t)
                if cycle:
                    return cycle
        stack.pop()
        state[m] = "done"
        return None

    for m in sorted(edges):
        if m not in state:
            cycle = visit(m)
            if cycle:
                return cycle
    return None


def upward_edges(edges):
    rank = {m: i for i, m in enumerate(LAYERS)}
    return [
        (a, b)
        for a in sorted(edges)
        for b in sorted(edges[a])
        if a in rank and b in rank and rank[b] > rank[a]
    ]


def main():
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "src"
    edges = graph(src)
    order = [m for m in LAYERS if m in edges] + sorted(m for m in edges if m not in LAYERS)
    for m in order:
        print(f"{m:<8} -> {', '.join(sorted(edges[m], key=order.index)) or '(nothing)'}")
    failed = False
    cycle = find_cycle(edges)
    if cycle:
        print("cycle: " + " -> ".join(cycle), file=sys.stderr)
        failed = True
    for a, b in upward_edges(edges):
        print(f"layering: {a} uses {b}, which sits above it", file=sys.stderr)
        failed = True
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
