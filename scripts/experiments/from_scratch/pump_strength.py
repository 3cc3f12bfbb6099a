import math, numpy as np
from baselines.pump import PumpPolicy, PumpParams
from tether_env import TetherLibrationEnv, TetherParams
from tether_env.physics.rigid import linear_mode_state, roll_amplitude, pitch_amplitude
p = TetherParams()
for stroke in (200.0, 50.0, 20.0, 5.0):
    pol = PumpPolicy(p, PumpParams(stroke=stroke, pitch_gain=1800.0, roll_floor=0.0, roll_full=1e-3))
    env = TetherLibrationEnv(params=p)
    s0 = linear_mode_state(0.1, 0.3, 0.0, 0.0, 1000.0, p.orbit_rate)
    obs, info = env.reset(options={"initial_state": dict(zip(("theta","theta_dot","phi","phi_dot","length","length_dot"), s0))})
    steps = int(p.orbit_period / p.control_interval)
    state = None
    for k in range(steps):
        a, state = pol.predict(obs, state=state, episode_start=np.array([k == 0]), deterministic=True)
        obs, r, term, trunc, info = env.step(a)
        if term: break
    print(stroke, "roll after 1 orbit", info["roll_amplitude"], "pitch", info["pitch_amplitude"], "dlnA", math.log(info["roll_amplitude"]/0.1), term, info.get("termination_reason"))
