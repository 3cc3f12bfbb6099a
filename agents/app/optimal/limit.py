"""The limit's capture times on the default benchmark, shipped with the package: "x optimal" with no solver.

``agents/references/limit_paper_seed10000.json`` holds, for each of the default benchmark's 1,000 "paper"
episodes (seed 10,000), the minimum capture time that ``tether-rl optimal`` found under the env's limits (the
limit: no margins beyond the solver's tolerances), the env's replay of it, and a digest of the initial state
that the benchmark checks its own episode against.  :func:`capture_times` makes that file from the
``results.json`` of the run (of an unfinished run too, marked partial: the column then covers its
episodes); ``scripts/studies/ship_limit.py`` writes it.  ``tether-rl benchmark`` reads it
by default (:func:`shipped_limit_for`) whenever its seed, scenario and env are the file's.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from importlib import resources
from typing import Any

from tether_env.physics.rigid import STATE_FIELDS

LIMIT_FILE = "limit_paper_seed10000.json"
FORMAT = 1
SUMMARY_FIELDS = ("n_episodes", "n_solved", "statuses", "optimal_capture_time_orbits_median")


def state_digest(initial_state: Mapping[str, float]) -> str:
    """A short digest of an initial state's six fields, to the bit (hex of each float)."""
    text = ",".join(float(initial_state[name]).hex() for name in STATE_FIELDS)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def capture_times(results: dict[str, Any], partial: bool = False) -> dict[str, Any]:
    """The shipped record of a ``tether-rl optimal`` run: its provenance and, per episode, the optimal capture
    time (None: not solved) and the initial state's digest.  ValueError for an unfinished run unless
    ``partial`` (the record then says so, and holds the episodes solved so far: the "x optimal" column covers
    those, and says on how many)."""
    unfinished = bool(results.get("partial", True))
    if unfinished and not partial:
        raise ValueError("the optimal run is partial: ship a finished run, or pass partial=True (--partial)")
    episodes = sorted(results["episodes"], key=lambda e: e["index"])
    indices = [e["index"] for e in episodes]
    if len(set(indices)) != len(indices) or (not unfinished and indices != list(range(len(episodes)))):
        raise ValueError("the optimal run's episodes are not 0..n-1 (each once)")
    return {
        "format": FORMAT,
        "partial": unfinished,
        "what": "minimum-time capture under the env's limits (tether-rl optimal --reference limit)",
        "seed": results["seed"],
        "scenario": results["scenario"],
        "params": results["params"],
        "options": results["options"],
        "command": results["command"],
        "git_commit": results["git_commit"],
        "package_version": results["package_version"],
        "summary": {k: results["summary"][k] for k in SUMMARY_FIELDS},
        "episodes": [
            {
                "index": e["index"],
                "initial_state_digest": state_digest(e["initial_state"]),
                "success": e["success"],
                "optimal_capture_time_orbits": e["optimal_capture_time_orbits"],
            }
            for e in episodes
        ],
    }


def shipped_limit() -> dict[str, Any] | None:
    """The shipped record, or None when the package holds none."""
    path = resources.files("agents") / "references" / LIMIT_FILE
    if not path.is_file():
        return None
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def shipped_limit_for(seed: int, scenario: str, params: Mapping[str, Any]) -> dict[str, Any] | None:
    """The shipped record when it was made for this seed, scenario and env (``asdict`` of the TetherParams);
    None otherwise."""
    record = shipped_limit()
    if record is None or record["seed"] != seed or record["scenario"] != scenario:
        return None
    theirs = record["params"]
    return record if all(theirs.get(k) == v for k, v in params.items()) else None
