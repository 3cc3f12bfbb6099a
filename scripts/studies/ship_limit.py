#!/usr/bin/env python
"""Write the package's limit capture times from a finished `tether-rl optimal` run of the default benchmark.

    tether-rl optimal --episodes 1000 --seed 10000 --out runs/limit_1000
    python scripts/studies/ship_limit.py runs/limit_1000

writes ``agents/references/limit_paper_seed10000.json`` (:func:`agents.app.optimal.limit.capture_times`):
per episode the optimal capture time and a digest of its initial state, with the run's command, commit and
solve times.  ``tether-rl benchmark`` then prints "x optimal" by default.  ``--partial`` ships the episodes
an unfinished (resumable) run has solved so far, marked as such: the column then covers those episodes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.app.optimal.limit import LIMIT_FILE, capture_times
from agents.app.optimal.reference import read_reference
from agents.files import atomic_write_text

TARGET = Path(__file__).resolve().parents[2] / "agents" / "references" / LIMIT_FILE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the output directory of the tether-rl optimal run")
    parser.add_argument("--partial", action="store_true",
                        help="ship the episodes of an unfinished run (resumable) solved so far, marked partial")
    parser.add_argument("--out", type=Path, default=TARGET, help=f"where to write (default {TARGET})")
    args = parser.parse_args()
    results = read_reference(args.run)
    record = capture_times(results, partial=args.partial)
    if (record["seed"], record["scenario"]) != (10_000, "paper"):
        parser.error(f"the run is seed {record['seed']}, scenario {record['scenario']!r}: not the default benchmark")
    atomic_write_text(args.out, json.dumps(record, indent=0) + "\n")
    s = record["summary"]
    state = "partial run" if record["partial"] else "finished run"
    print(f"wrote {args.out} ({state}): {s['n_solved']} of {s['n_episodes']} solved, median "
          f"{s['optimal_capture_time_orbits_median']:.3f} orbits")  # fmt: skip


if __name__ == "__main__":
    main()
