#!/usr/bin/env python3
"""Checks the library's layering (src/nephele): run by scripts/run-tests.sh, so CI keeps it.

- Each folder includes only the folders below it:
    util/ (the leaf: includes nothing outside util/) < core/ < io/ < fit/, render/ < animate/
  (fit/ and render/ are side by side and include neither each other).
- No include cycle between modules (a module is NAME.h with NAME.cpp, so render.cpp ->
  globe.h -> render.h is a cycle).
Prints each violation and exits 1 if there is any.
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src", "nephele")
ALLOWED = {
    "util": {"util"},
    "core": {"util", "core"},
    "io": {"util", "core", "io"},
    "fit": {"util", "core", "io", "fit"},
    "render": {"util", "core", "io", "render"},
    "animate": {"util", "core", "io", "fit", "render", "animate"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"nephele/([a-z_]+)/([a-z_0-9]+)\.h"', re.M)


def main():
    problems = []
    graph = {}  # module "folder/name" -> set of modules it includes
    for folder in sorted(os.listdir(ROOT)):
        path = os.path.join(ROOT, folder)
        if not os.path.isdir(path):
            continue
        if folder not in ALLOWED:
            problems.append(f"src/nephele/{folder}/: a folder the layering does not know (add it to {__file__})")
            continue
        for name in sorted(os.listdir(path)):
            stem, ext = os.path.splitext(name)
            if ext not in (".h", ".cpp"):
                continue
            module = f"{folder}/{stem}"
            deps = graph.setdefault(module, set())
            with open(os.path.join(path, name), encoding="utf-8") as f:
                text = f.read()
            for m in INCLUDE.finditer(text):
                to_folder, to_name = m.group(1), m.group(2)
                if to_folder not in ALLOWED[folder]:
                    problems.append(f"src/nephele/{folder}/{name} includes nephele/{to_folder}/{to_name}.h: "
                                    f"{folder}/ may include only {', '.join(sorted(ALLOWED[folder]))}")
                target = f"{to_folder}/{to_name}"
                if target != module:
                    deps.add(target)
            if re.search(r'#\s*include\s+"nephele/[a-z_0-9]+\.h"', text):
                problems.append(f"src/nephele/{folder}/{name}: includes a header by its old flat path")

    # Cycles, by depth-first search over the module graph.
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                problems.append("include cycle: " + " -> ".join(cycle))
            elif nxt in graph and state.get(nxt) is None:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            visit(node)

    for p in problems:
        print("check-layers: " + p)
    if problems:
        return 1
    print(f"check-layers: {len(graph)} modules in {len(ALLOWED)} layers, no upward include and no cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
