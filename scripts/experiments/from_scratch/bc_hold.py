"""BC of the flyable optimum with the captured phase labelled 'ask for the nominal length' (u = 0), through
HOLDS capture holds; then tether-rl train's main.  python bc_hold.py HOLDS -- train ..."""
import sys
from pathlib import Path

import numpy as np

import agents.learning.training.kickstart as ks
from tether_env import TetherLibrationEnv
from tether_env.physics.rigid import STATE_FIELDS

HOLDS = float(sys.argv[1])


def reference_samples(reference, interface):
    import json

    directory = Path(reference)
    results = json.loads((directory / "results.json").read_text())
    params = interface.params
    hold = max(params.capture_hold_steps, 1)
    env = TetherLibrationEnv(params=params)
    feats, labels = [], []
    for episode in results.get("episodes", []):
        capture = episode.get("float32_capture_time_orbits")
        if not episode.get("success") or capture is None:
            continue
        actions = np.load(directory / episode["actions_file"]).astype(np.float32)
        state = {name: float(episode["initial_state"][name]) for name in STATE_FIELDS}
        obs, _ = env.reset(options={"initial_state": state})
        capture_step = round(capture * params.orbit_period / params.control_interval)
        for k in range(min(env.max_episode_steps, capture_step + int(HOLDS * hold))):
            action = actions[k] if k < actions.size else np.float32(0.0)
            feats.append(interface.features(obs))
            label = ks._label(interface, float(action), obs) if k < capture_step else float(interface.output_for(0.0))
            labels.append(label)
            obs, _, terminated, _, _ = env.step(np.array([action], dtype=np.float32))
            if terminated:
                break
    return np.asarray(feats, dtype=np.float32), np.asarray(labels, dtype=np.float32).reshape(-1, 1)


ks.reference_samples = reference_samples
from agents.app.cli import main  # noqa: E402

sys.exit(main(sys.argv[sys.argv.index("--") + 1:]))
