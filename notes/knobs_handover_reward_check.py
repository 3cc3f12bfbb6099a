"""Step HandoverObjective (through the training stack) with seeded random actions; save rewards."""
import sys
import numpy as np
from gymnasium.vector import AutoresetMode
from agents.learning.config import TrainConfig
from agents.learning.training.envs import make_training_env
from agents.learning import hybrid
from tether_env import TetherLibrationVectorEnv, TetherParams
from tether_env.envs.interface import AgentInterface
from agents.learning.sb3_adapter import SB3VecEnvAdapter
import inspect

out = {}
RECORD = []
_orig_step = hybrid.HandoverObjective.step
def _step(self, actions):
    res = _orig_step(self, actions)
    RECORD.append(np.asarray(res[1], dtype=np.float64).copy())
    return res
hybrid.HandoverObjective.step = _step
def run(adapter, steps, seed, scale):
    rng = np.random.default_rng(seed)
    adapter.seed(seed)
    adapter.reset()
    rewards, dones, tails = [], [], []
    for _ in range(steps):
        a = np.clip(rng.normal(scale=scale, size=(adapter.num_envs, 1)), -1, 1).astype(np.float32)
        _, r, d, infos = adapter.step(a)
        rewards.append(r.copy()); dones.append(d.copy())
        tails.append([i.get("tail_reward", 0.0) for i in infos])
    raw = np.array(RECORD); RECORD.clear()
    return raw, np.array(dones), np.array(tails)

configs = {
    "default": TrainConfig(normalize_reward=False, n_envs=8, batch_size=64),
    "elastic": TrainConfig(normalize_reward=False, n_envs=8, batch_size=64, env={"tether_model": "elastic"},
                           **{k: 2.1e-4 for k in ["accel_step_limit"] if hasattr(TrainConfig, k)},
                           **{k: 2.1e-4 for k in ["accel_step_limit_m_s2"] if hasattr(TrainConfig, k)}),
}
for name, cfg in configs.items():
    r, d, t = run(make_training_env(cfg), 1500 if name == "default" else 600, 5, 1.0)
    out[name + "_r"], out[name + "_d"], out[name + "_t"] = r, d, t
    print(name, r.shape, d.sum(), r.sum())

# Raw env commands (many terminations): HandoverObjective straight on the vector env.
params = TetherParams()
sig = inspect.signature(hybrid.HandoverObjective.__init__)
def make(roll_cost, penalty):
    venv = TetherLibrationVectorEnv(8, autoreset_mode=AutoresetMode.SAME_STEP)
    if "violation_penalty" in sig.parameters:
        return hybrid.HandoverObjective(venv, AgentInterface(params), 0.999, roll_cost, penalty)
    from tether_env import RewardConfig
    return hybrid.HandoverObjective(venv, AgentInterface(params), 0.999,
        RewardConfig(objective="capture_time", roll_cost=roll_cost, termination_penalty=penalty))
for rc, pen in ((0.0, 12.0), (2.0, 5.0)):
    r, d, t = run(SB3VecEnvAdapter(make(rc, pen)), 1500, 7, 3.0)
    out[f"raw{rc}_r"], out[f"raw{rc}_d"], out[f"raw{rc}_t"] = r, d, t
    print("raw", rc, r.shape, d.sum(), r.sum())
# A scripted agent (the law with 900/1,100 m strokes): hand-overs and the simulated finish.
from baselines import YoYoPolicy
for elastic in (False, True):
    p = TetherParams(tether_model="elastic") if elastic else TetherParams(horizon_orbits=4.0)
    venv = TetherLibrationVectorEnv(8, params=p, autoreset_mode=AutoresetMode.SAME_STEP)
    if "violation_penalty" in sig.parameters:
        obj = hybrid.HandoverObjective(venv, AgentInterface(p), 0.999, 3.0, 12.0)
    else:
        from tether_env import RewardConfig
        obj = hybrid.HandoverObjective(venv, AgentInterface(p), 0.999,
            RewardConfig(objective="capture_time", roll_cost=3.0, termination_penalty=12.0))
    agent = YoYoPolicy(p, lower_length=900.0, upper_length=1100.0)
    obs, _ = obj.reset(seed=11)
    start = np.ones(8, dtype=bool)
    rs, hs = [], []
    for _ in range(2500 if not elastic else 800):
        a, _ = agent.predict(obs, episode_start=start)
        cap = AgentInterface(p).deployment_cap(obs).reshape(-1, 1)
        a = np.minimum(np.asarray(a, dtype=np.float64).reshape(-1, 1), cap).astype(np.float32)
        obs, r, term, trunc, info = obj.step(a)
        start = term | trunc
        hs.append(info["handover"].copy())
    rs = np.array(RECORD); RECORD.clear()
    out[f"scripted{elastic}_r"], out[f"scripted{elastic}_h"] = rs, np.array(hs)
    print("scripted", elastic, rs.shape, np.array(hs).sum(), rs.sum())
np.savez(sys.argv[1], **out)
