#!/usr/bin/env python3
"""Prints the import graph between the top-level modules of each library crate
(CRATES: the format, engine and run layers; cargo itself keeps the crates in their
order) and of the tools crate (tools/src), checks each graph against its crate's
layers (LAYERS, TOOLS_LAYERS) and for cycles, and checks the graphs between the files
inside the modules of INNER and of each of the tools' modules for cycles.

An edge A -> B means a file of module A names `crate::B` (or reaches B through
`super::`); inside a module, an edge between two files means one names an item of the
other's module by a `crate::` or `super::` path. Comments, string literals,
`#[cfg(test)]` items and the binaries (src/main.rs, src/cli/, tools/src/main.rs) are
not read. Exits 1 naming the cycle when a graph has one, or naming an edge that goes
up the layering below; 0 otherwise.

Usage: python3 scripts/import-graph.py
"""

import re
import sys
from pathlib import Path

# Bottom first: a module may use only modules listed before it. Modules not listed
# are not checked against the order (the cycle check still covers them).
LAYERS = [
    "store",
    "record",
    "meta",
    "checkpoint",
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

# The library crates, bottom first, by their source folder under the workspace root.
CRATES = [
    ("splash-format", "crates/format/src"),
    ("splash-engine", "crates/engine/src"),
    ("splash", "src"),
]

# Modules whose files are checked for cycles among themselves.
INNER = ["world", "bed", "impact", "validate"]

# The tools' modules, bottom first (tools/src/lib.rs): reading the logs, analysing
# them, drawing, the report, the exports (the splash function is made from the
# report's loading) and the comparisons. Each one's files are checked for cycles too.
TOOLS_LAYERS = ["read", "analyse", "draw", "report", "export", "compare"]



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
    return [re.match(r"\w+", e).group(0) for e in group_entries(code, open_at)]


def path_starts(code, path):
    """Each `crate::` or `super::...` path of the code of the file at `path`, with the
    module path (a list, from the crate root) it starts from; a `super` above the
    root is skipped."""
    for m in re.finditer(r"\b(?:crate::|((?:super::)+))", code):
        ups = m.group(1).count("super::") if m.group(1) else 0
        if ups <= len(path):
            yield m, (path[: len(path) - ups] if m.group(1) else [])


def targets(code, path):
    """Top-level modules this file's code names."""
    found = set()
    for m, base in path_starts(code, path):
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


def brace_group_paths(code, open_at):
    """The paths (lists of segments) inside the `{...}` group opening at `open_at`,
    each as far as it goes before a nested group."""
    return [re.split(r"\s*::\s*", e) for e in group_entries(code, open_at)]


def group_entries(code, open_at):
    """The text of each top-level entry of the `{...}` group opening at `open_at`, up
    to a nested group."""
    depth, i, entries, start = 0, open_at, [], open_at + 1
    while i < len(code):
        c = code[i]
        if c == "{":
            depth += 1
            if depth == 1:
                start = i + 1
        elif c in ",}" and depth == 1:
            m = re.match(r"\s*(\w+(?:\s*::\s*\w+)*)", code[start:i])
            if m:
                entries.append(m.group(1))
            start = i + 1
            if c == "}":
                return entries
        elif c == "}":
            depth -= 1
        i += 1
    return entries


def named_paths(code, path):
    """The module paths (tuples, from the crate root) this file's code names by
    `crate::` and `super::` paths, each as written (items included)."""
    found = set()
    for m, base in path_starts(code, path):
        if code.startswith("{", m.end()):
            for p in brace_group_paths(code, m.end()):
                found.add(tuple(base + p))
        else:
            tail = re.match(r"\w+(?:::\w+)*", code[m.end() :])
            found.add(tuple(base + (tail.group(0).split("::") if tail else [])))
    return found


def module_files(src):
    """The library's module files with their code (comments, strings and test items
    removed), by module path; test-only files left out."""
    files = sorted(
        f for f in src.rglob("*.rs") if f.relative_to(src).parts[0] not in BINARY and f.name != "lib.rs"
    )
    codes, test_files = {}, set()
    for f in files:
        code, test_mods = without_test_items(strip_comments_and_strings(f.read_text()))
        codes[f] = code
        here = f.parent if f.name == "mod.rs" else f.with_suffix("")
        for t in test_mods:
            test_files.update({here / f"{t}.rs", here / t / "mod.rs"})
    return {tuple(module_path(src, f)): (f, codes[f]) for f in files if f not in test_files}


def inner_graph(src, module, mods):
    """The graph between the files of `module` (named by their path inside it): an edge
    where a file names a path whose longest module prefix is another file's module."""
    inside = {p: f for p, (f, _) in mods.items() if p[:1] == (module,)}
    base = src / module

    def name(f):
        return str(f.relative_to(base)) if f.is_relative_to(base) else f.name

    edges = {name(f): set() for f in inside.values()}
    for p, f in inside.items():
        for target in named_paths(mods[p][1], list(p)):
            for k in range(len(target), 0, -1):
                hit = inside.get(target[:k])
                if hit:
                    if hit != f:
                        edges[name(f)].add(name(hit))
                    break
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


def upward_edges(edges, layers):
    rank = {m: i for i, m in enumerate(layers)}
    return [
        (a, b)
        for a in sorted(edges)
        for b in sorted(edges[a])
        if a in rank and b in rank and rank[b] > rank[a]
    ]


def check_crate(label, src, layers=LAYERS, inner=INNER):
    """Prints the crate's module graph and checks it against `layers` and the files of
    its `inner` modules for cycles; True when one fails."""
    edges = graph(src)
    order = [m for m in layers if m in edges] + sorted(m for m in edges if m not in layers)
    print(f"{label}:")
    for m in order:
        print(f"  {m:<10} -> {', '.join(sorted(edges[m], key=order.index)) or '(nothing)'}")
    failed = report_cycle(label, edges, summary=False)
    for a, b in upward_edges(edges, layers):
        print(f"layering: {a} uses {b}, which sits above it ({label})", file=sys.stderr)
        failed = True
    mods = module_files(src)
    for m in inner:
        if (m,) in mods:
            failed |= report_cycle(f"{label} {m}/", inner_graph(src, m, mods))
    return failed


def report_cycle(label, g, summary=True):
    """Prints the graph's size and whether it has a cycle; True when it has one."""
    cycle = find_cycle(g)
    if summary:
        links = sum(len(t) for t in g.values())
        print(f"{label}: {len(g)} files or modules, {links} edges, {'a cycle' if cycle else 'no cycle'}")
    if cycle:
        print(f"cycle in {label}: " + " -> ".join(cycle), file=sys.stderr)
    return cycle is not None


def main():
    root = Path(__file__).resolve().parent.parent
    failed = False
    for label, src in CRATES:
        failed |= check_crate(label, root / src)
    failed |= check_crate("splash-tools", root / "tools" / "src", TOOLS_LAYERS, TOOLS_LAYERS)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
