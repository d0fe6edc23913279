#!/usr/bin/env python3
"""Fails if a module of any crate imports, directly or through others, a module that
imports it back. A module is a file under CRATE/src; `crate::a::b` in the code of a
file (not its comments) is an edge to module `a`, and `#[cfg(test)]` blocks are left out
(a test may use any module of its crate). Crates themselves form a DAG by Cargo's own rule."""
import pathlib
import re
import sys

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent)
failed = False
for src in sorted(root.glob("*/src")):
    modules = {p.stem: p for p in src.glob("*.rs") if p.stem not in ("lib", "main")}
    edges = {}
    for name, path in modules.items():
        text = path.read_text()
        text = text.split("#[cfg(test)]")[0]
        # Doc links name modules without importing them.
        text = "\n".join(line.split("//")[0] for line in text.splitlines())
        found = set(re.findall(r"crate::(\w+)", text))
        # `use crate::{a, b::c}` lists several modules at once.
        for group in re.findall(r"crate::\{([^}]*)\}", text):
            found |= {item.split("::")[0].strip() for item in group.split(",")}
        edges[name] = {m for m in found if m in modules and m != name}
    # Tarjan's strongly connected components: any with two or more modules is a cycle.
    index, low, stack, on_stack, counter = {}, {}, [], set(), [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                global failed
                failed = True
                print(f"{src.parent.name}: modules import each other in a circle: {sorted(component)}")

    for v in sorted(edges):
        if v not in index:
            visit(v)
if failed:
    sys.exit(1)
print("no module cycles")
