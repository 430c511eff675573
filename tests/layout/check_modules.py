#!/usr/bin/env python3
"""Layout check of issues 13 and 36: no import circle between sibling modules, no module
that imports the crate root, and no source file over 800 lines of non-test code unless its
module doc says it is one concept.

    python3 tests/layout/check_modules.py          # exit 1 and a list on a violation

For every crate under crates/, each file under src/ is a module (`a/b.rs` and
`a/b/mod.rs` are `a::b`). A reference `crate::x::y` or `super::x` from module m counts as
an edge from m's ancestor that is a sibling of the target's ancestor (children may use
their parent; a parent may use its children; siblings may use each other one way only).

The crate root (lib.rs, main.rs) is read for what it re-exports: `crate::Name` of a
`pub use a::b::Name` in the root is an import of `a::b`, so a re-export does not hide an
edge. A module that uses an item the root defines itself (a function, constant, type or
inline module, not a re-export) imports the root, which declares every module: that is a
circle through the root, and a problem (the item wants a module of its own).
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
MAX_LINES = 800
REF = re.compile(r"\b(crate|super)((?:::[a-z_][a-z0-9_]*)+)")
# `crate::Name` and `crate::{...}` at the crate root, for re-exports and root items.
ROOT_REF = re.compile(r"\bcrate::(\{[^}]*\}|[A-Za-z_][A-Za-z0-9_]*)")
USE = re.compile(r"^\s*(?:pub(?:\([a-z]+\))?\s+)?use\s+([^;]+);", re.M)
ITEM = re.compile(
    r"^(?:pub(?:\([a-z]+\))?\s+)?(?:async\s+)?(?:fn|const|static|struct|enum|type|trait|union|mod)\s+"
    r"([A-Za-z_][A-Za-z0-9_]*)\s*(?!;)",
    re.M,
)


def modules(src):
    out = {}
    for dirpath, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, f), src)[:-3].split(os.sep)
            if rel[-1] == "mod":
                rel = rel[:-1]
            if rel in (["lib"], ["main"]):
                rel = []
            out[tuple(rel)] = os.path.join(dirpath, f)
    return out


def non_test_lines(text):
    """Lines before a trailing `#[cfg(test)] mod tests` block, without comments/blanks."""
    cut = re.search(r"^#\[cfg\(test\)\]\s*\nmod tests", text, re.M)
    body = text[: cut.start()] if cut else text
    return sum(1 for line in body.splitlines() if line.strip() and not line.strip().startswith("//"))


def strip_code(text):
    """The non-test code of a file, without comments."""
    cut = re.search(r"^#\[cfg\(test\)\]", text, re.M)
    code = text[: cut.start()] if cut else text
    return "\n".join(line.split("//", 1)[0] for line in code.splitlines())


def use_leaves(tree, prefix=()):
    """(name, path) for every name a `use` tree brings in: `a::{b, c::D as E}`."""
    tree = tree.strip()
    if tree.startswith("{") and tree.endswith("}"):
        depth, part, parts = 0, "", []
        for ch in tree[1:-1]:
            if ch == "," and depth == 0:
                parts.append(part)
                part = ""
                continue
            depth += ch == "{"
            depth -= ch == "}"
            part += ch
        parts.append(part)
        out = []
        for p in parts:
            if p.strip():
                out.extend(use_leaves(p, prefix))
        return out
    head, sep, rest = tree.partition("::")
    if sep and not head.startswith("{"):
        return use_leaves(rest, prefix + (head.strip(),))
    name, _, alias = tree.partition(" as ")
    name = name.strip()
    if name == "self":
        return [(prefix[-1], prefix[:-1])] if prefix else []
    return [((alias or name).strip(), prefix + (name,))]


def root_names(text, mods):
    """What the crate root re-exports (name -> the module it comes from) and what it
    defines itself (a set of names), modules left out."""
    code = strip_code(text)
    exports = {}
    for tree in USE.findall(code):
        for name, path in use_leaves(tree):
            if path and path[0] in ("crate", "self"):
                path = path[1:]
            if path and (path[0],) in mods:
                exports[name] = path
    defined = {n for n in ITEM.findall(code) if (n,) not in mods}
    return exports, defined


def resolve(mod, kind, path, mods):
    parts = [p for p in path.split("::") if p]
    if kind == "crate":
        base = []
    else:
        base = list(mod[:-1]) if mod else []
        while parts and parts[0] == "super":
            base = base[:-1]
            parts = parts[1:]
    target = tuple(base)
    for p in parts:
        if target + (p,) in mods:
            target = target + (p,)
        else:
            break
    return target


def main():
    problems = []
    crates = os.path.join(ROOT, "crates")
    for crate in sorted(os.listdir(crates)):
        src = os.path.join(crates, crate, "src")
        if not os.path.isdir(src):
            continue
        mods = modules(src)
        exports, defined = root_names(open(mods[()], encoding="utf-8").read(), mods) if () in mods else ({}, set())
        edges = set()
        root_uses = set()
        for mod, file in mods.items():
            text = open(file, encoding="utf-8").read()
            if non_test_lines(text) > MAX_LINES and "one concept" not in text[:4000]:
                problems.append(f"{crate}: {os.path.relpath(file, ROOT)}: over {MAX_LINES} lines of non-test code")
            # comments and doc links are not imports
            code = strip_code(text)
            refs = list(REF.findall(code))
            if mod:
                for group in ROOT_REF.findall(code):
                    names = [n for n, _ in use_leaves(group)] if group.startswith("{") else [group]
                    for name in names:
                        if name in exports:
                            # a re-export: an import of the module it comes from
                            refs.append(("crate", "::" + "::".join(exports[name])))
                        elif name in defined and (mod, name) not in root_uses:
                            root_uses.add((mod, name))
                            problems.append(
                                f"{crate}: {'::'.join(mod)} uses {name}, which the crate root defines: "
                                "the root declares every module, so that is a circle through it (give it a module)"
                            )
            for kind, path in refs:
                target = resolve(mod, kind, path, mods)
                # the common prefix, then the two children of it that the edge joins
                k = 0
                while k < min(len(mod), len(target)) and mod[k] == target[k]:
                    k += 1
                if k < len(mod) and k < len(target):
                    edges.add((mod[: k + 1], target[: k + 1]))
        for a, b in sorted(edges):
            if (b, a) in edges and a < b:
                problems.append(f"{crate}: import circle between {'::'.join(a)} and {'::'.join(b)}")
        # longer cycles among siblings
        graph = {}
        for a, b in edges:
            graph.setdefault(a, set()).add(b)
        seen, stack, on = {}, [], set()

        def dfs(v):
            seen[v] = True
            stack.append(v)
            on.add(v)
            for w in graph.get(v, ()):
                if w in on:
                    cyc = stack[stack.index(w):]
                    if len(cyc) > 2:
                        problems.append(f"{crate}: import circle {' -> '.join('::'.join(c) for c in cyc + [w])}")
                elif w not in seen:
                    dfs(w)
            stack.pop()
            on.discard(v)

        for v in list(graph):
            if v not in seen:
                dfs(v)
    for p in problems:
        print(p)
    print(f"layout: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
