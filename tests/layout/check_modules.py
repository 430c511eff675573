#!/usr/bin/env python3
"""Layout check of issue 13: no import circle between sibling modules, and no source
file over 800 lines of non-test code unless its module doc says it is one concept.

    python3 tests/layout/check_modules.py          # exit 1 and a list on a violation

For every crate under crates/, each file under src/ is a module (`a/b.rs` and
`a/b/mod.rs` are `a::b`). A reference `crate::x::y` or `super::x` from module m counts as
an edge from m's ancestor that is a sibling of the target's ancestor (children may use
their parent; a parent may use its children; siblings may use each other one way only).
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
MAX_LINES = 800
REF = re.compile(r"\b(crate|super)((?:::[a-z_][a-z0-9_]*)+)")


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
        edges = set()
        for mod, file in mods.items():
            text = open(file, encoding="utf-8").read()
            if non_test_lines(text) > MAX_LINES and "one concept" not in text[:4000]:
                problems.append(f"{crate}: {os.path.relpath(file, ROOT)}: over {MAX_LINES} lines of non-test code")
            cut = re.search(r"^#\[cfg\(test\)\]", text, re.M)
            code = text[: cut.start()] if cut else text
            # comments and doc links are not imports
            code = "\n".join(line.split("//", 1)[0] for line in code.splitlines())
            for kind, path in REF.findall(code):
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
