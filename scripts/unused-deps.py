#!/usr/bin/env python3
"""Fails if a crate of the workspace declares a dependency its code never names.

A dependency is used when its name (with `-` as `_`) appears as a word in the crate's Rust files
(src/, tests/, benches/, examples/, or the crate root's own .rs files), which is how
`use name::...`, `name::path` and `extern crate name` all show. It is the check cargo-machete
makes, without compiling a tool in every CI run. Prints each unused one and exits 1; exits 0 when
there is none.

    scripts/unused-deps.py
"""

import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SECTIONS = ("dependencies", "dev-dependencies", "build-dependencies")


def members() -> list[Path]:
    workspace = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["members"]
    return [ROOT / m for m in workspace]


def main() -> int:
    unused = []
    for crate in members():
        manifest = tomllib.loads((crate / "Cargo.toml").read_text())
        code = "\n".join(p.read_text() for p in crate.rglob("*.rs") if "target" not in p.parts)
        for section in SECTIONS:
            for name, spec in manifest.get(section, {}).items():
                package = spec.get("package", name) if isinstance(spec, dict) else name
                ident = name.replace("-", "_")
                if not re.search(rf"\b{re.escape(ident)}\b", code):
                    unused.append(f"{crate.relative_to(ROOT)}/Cargo.toml: [{section}] {name} ({package}) is never named in the crate's code")
    for line in unused:
        print(line)
    return 1 if unused else 0


if __name__ == "__main__":
    sys.exit(main())
