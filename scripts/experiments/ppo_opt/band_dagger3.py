"""The optimal kickstart with a DAgger round near capture: after the clone of the optimum, the student flies the
training env and its states inside a band around the capture bounds (both amplitudes under BAND x their bounds,
the length within LENGTH m) are labelled by the pump law (a training label only), then the clone is refitted on
both, ROUNDS times.  python band_dagger3.py BAND LENGTH ROUNDS -- train ..."""
import sys

import numpy as np

import agents.learning.training.kickstart as ks
import agents.learning.training.train  # noqa: F401 (the module, which the package's function name shadows)
from baselines import PumpPolicy
from tether_env.physics.rigid import pitch_amplitude, roll_amplitude
from tether_env.task.spaces import observation_to_state

BAND, LENGTH, ROUNDS = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
original = ks.kickstart


def in_band(obs, params):
    s = observation_to_state(np.asarray(obs, dtype=np.float64).reshape(-1, 6), params)
    w = params.orbit_rate
    roll = roll_amplitude(s.phi, s.phi_dot, w) / params.capture_roll_amplitude
    pitch = pitch_amplitude(s.theta, s.theta_dot, w) / params.capture_pitch_amplitude
    return (np.maximum(roll, pitch) < BAND) & (np.abs(s.length - params.nominal_length) < LENGTH)


def kickstart(model, env, interface, teacher_name, steps, epochs, seed, progress=None, reference=None):
    record = original(model, env, interface, teacher_name, steps, epochs, seed, progress, reference)
    if teacher_name != "optimal":
        return record
    tick = progress if progress is not None else ks._no_progress
    heads = ks._Heads(model.policy)
    rng = np.random.default_rng(seed + 7)
    noise = float(np.exp(model.policy.log_std.detach().numpy()).mean())
    pump = PumpPolicy(interface.params, interface=interface).output
    x, y = ks.reference_samples(reference, interface)
    for r in range(ROUNDS):
        feats, labels, _, _ = ks._rollout(env, steps, heads.student(), pump, rng, noise, tick)
        feats, labels = feats.reshape(-1, feats.shape[-1]), labels.reshape(-1, 1)
        mask = in_band(feats[:, :6], interface.params)
        x = np.concatenate([x, feats[mask].astype(np.float32)])
        y = np.concatenate([y, labels[mask].astype(np.float32)])
        mse = ks._fit(heads.actor, heads.mean_action, x, y, epochs, seed + 3 + r, tick, heads.batch)
        print(f"band DAgger round {r + 1}: {int(mask.sum())} of {mask.size} student states in the band; refit on {len(x)}, MSE {mse:.4f}",
              flush=True)
    return ks.KickstartRecord(teacher_name, len(x), mse, record.value_mse)


sys.modules["agents.learning.training.train"].kickstart = kickstart
from agents.app.cli import main  # noqa: E402

sys.exit(main(sys.argv[sys.argv.index("--") + 1:]))
