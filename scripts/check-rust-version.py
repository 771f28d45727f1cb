#!/usr/bin/env python3
"""Checks every workspace crate's declared `rust-version` against what its
normal dependencies (transitively, as locked) declare: a crate may not claim
an older compiler than one of its dependencies needs. (The crates' own use of
the standard library is checked against the same `rust-version` by clippy's
`incompatible_msrv` lint, part of `clippy::all`.)

    python3 scripts/check-rust-version.py
"""
import json
import subprocess
import sys


def version(text):
    """`1.89` and `1.89.0` alike, as (major, minor, patch)."""
    parts = [int(x) for x in (text or "0").split(".")]
    return tuple(parts + [0] * (3 - len(parts)))


meta = json.loads(subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--locked"]))
members = set(meta["workspace_members"])
nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
packages = {p["id"]: p for p in meta["packages"]}
failed = False
for member in sorted(members, key=lambda i: packages[i]["name"]):
    seen, stack = set(), [member]
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        stack += [d["pkg"] for d in nodes[i]["deps"] if any(k["kind"] is None for k in d["dep_kinds"])]
    needed = max(((version(packages[i].get("rust_version")), packages[i]["name"]) for i in seen if i != member),
                 default=((0,), "-"))
    declared = packages[member].get("rust_version")
    ok = declared is not None and version(declared) >= needed[0]
    failed |= not ok
    print(f"{'ok  ' if ok else 'FAIL'} {packages[member]['name']}: declares {declared}, "
          f"dependencies need {'.'.join(map(str, needed[0]))} ({needed[1]})")
sys.exit(1 if failed else 0)
