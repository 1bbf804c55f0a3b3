#!/usr/bin/env python3
"""Fails if the top-level modules of any crate of the workspace import each other in a circle.

A module's imports are the `crate::<module>` paths in its code (comments and doc links left out),
in every file of the module (`a.rs` and `a/**`). Prints each circle found and exits 1; exits 0 when
there is none.

    scripts/module-cycles.py [crate source folders...]   (default: every src/ of the workspace)
"""

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMENT = re.compile(r"//.*?$|/\*.*?\*/", re.S | re.M)
CRATE_PATH = re.compile(r"\bcrate::([a-z_][a-z0-9_]*)")
# `use crate::{a, b::c}`: every first segment inside the braces.
CRATE_GROUP = re.compile(r"\bcrate::\{([^}]*)\}")


def modules(src: Path) -> dict[str, list[Path]]:
    found: dict[str, list[Path]] = {}
    for path in src.rglob("*.rs"):
        rel = path.relative_to(src).parts
        if rel[0] in ("lib.rs", "main.rs", "bin"):
            continue
        name = rel[0].removesuffix(".rs")
        found.setdefault(name, []).append(path)
    return found


def imports(files: list[Path], known: set[str], own: str) -> set[str]:
    out: set[str] = set()
    for path in files:
        code = COMMENT.sub("", path.read_text())
        names = CRATE_PATH.findall(code)
        for group in CRATE_GROUP.findall(code):
            names += [part.strip().split("::")[0] for part in group.split(",")]
        out |= {n for n in names if n in known and n != own}
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def main() -> int:
    roots = [Path(a) for a in sys.argv[1:]] or sorted(p for p in ROOT.glob("**/src") if "target" not in p.parts and (p / "lib.rs").exists())
    failed = False
    for src in roots:
        mods = modules(src)
        graph = {m: imports(files, set(mods), m) for m, files in mods.items()}
        for component in cycles(graph):
            failed = True
            edges = ", ".join(f"{a} → {b}" for a in component for b in sorted(graph[a]) if b in component)
            print(f"{src}: modules import each other in a circle: {edges}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
