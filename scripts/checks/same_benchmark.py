"""Are two ``tether-rl benchmark`` runs the same, episode for episode?

    python scripts/checks/same_benchmark.py BEFORE_DIR AFTER_DIR

Each folder holds a ``results.json``.  For every policy in both, every episode record (initial
state, capture time, tensions, terminations, return, ...) must be equal to the last digit the JSON
holds.  Prints one line per policy and exits 1 if any record differs or a policy is missing.  A
refactoring that claims to change nothing runs the shipped models' benchmarks before and after and
passes this check.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def episodes_of(folder: Path) -> dict[str, list[dict[str, Any]]]:
    data = json.loads((folder / "results.json").read_text())
    return {label: entry["episodes"] for label, entry in data["policies"].items()}


def differing_fields(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def compare(before: Path, after: Path) -> bool:
    old, new = episodes_of(before), episodes_of(after)
    same = True
    for label in sorted(set(old) | set(new)):
        if label not in old or label not in new:
            print(f"{label}: only in {'after' if label in new else 'before'}")
            same = False
            continue
        a, b = old[label], new[label]
        if len(a) != len(b):
            print(f"{label}: {len(a)} episodes before, {len(b)} after")
            same = False
            continue
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        if diff:
            same = False
            fields = differing_fields(a[diff[0]], b[diff[0]])
            print(f"{label}: {len(diff)} of {len(a)} episodes differ (first: episode {diff[0]}, fields {fields})")
        else:
            print(f"{label}: all {len(a)} episodes identical")
    return same


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python scripts/checks/same_benchmark.py BEFORE_DIR AFTER_DIR", file=sys.stderr)
        return 2
    before, after = (Path(p) for p in argv)
    for folder in (before, after):
        if not (folder / "results.json").is_file():
            print(f"error: no results.json in {folder}", file=sys.stderr)
            return 2
    return 0 if compare(before, after) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
