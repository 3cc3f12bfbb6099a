"""tether-rl: damping tethered-satellite librations by reeling the tether.

``import tether_env`` registers ``TetherLibration-v0`` with gymnasium.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import register, registry

from tether_env.envs.libration import TetherLibrationEnv
from tether_env.envs.vector import TetherLibrationVectorEnv
from tether_env.params import (
    DEFAULT_MAX_EPISODE_STEPS,
    SCENARIOS,
    TETHER_MODELS,
    RewardConfig,
    Scenario,
    TetherParams,
    get_scenario,
    params_of,
)
from tether_env.physics.elastic import ElasticTetherState
from tether_env.physics.rigid import TetherState
from tether_env.sensing.difference import DifferenceEstimator
from tether_env.sensing.estimated_state import ESTIMATORS, EstimatedState
from tether_env.sensing.kalman import LibrationFilter
from tether_env.sensing.sensors import OBSERVATION_MODES, SensorParams
from tether_env.task.metrics import CaptureTracker
from tether_env.task.spaces import observation_to_state

try:
    __version__ = version("tether-rl")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

ENV_ID = "TetherLibration-v0"
ENV_ID_CAPTURE = "TetherLibrationCapture-v0"


def _register_envs() -> None:
    """Register each env id with its single and vector entry points (once per process)."""
    entry_points = {
        ENV_ID: ("libration:TetherLibrationEnv", "vector:TetherLibrationVectorEnv"),
        ENV_ID_CAPTURE: ("capture:TetherLibrationCaptureEnv", "capture:TetherLibrationCaptureVectorEnv"),
    }
    for env_id, (single, vector) in entry_points.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"tether_env.envs.{single}",
                vector_entry_point=f"tether_env.envs.{vector}",
                max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
            )


_register_envs()

__all__ = [
    "DEFAULT_MAX_EPISODE_STEPS",
    "ENV_ID",
    "ENV_ID_CAPTURE",
    "ESTIMATORS",
    "OBSERVATION_MODES",
    "SCENARIOS",
    "TETHER_MODELS",
    "CaptureTracker",
    "DifferenceEstimator",
    "ElasticTetherState",
    "EstimatedState",
    "LibrationFilter",
    "RewardConfig",
    "Scenario",
    "SensorParams",
    "TetherLibrationEnv",
    "TetherLibrationVectorEnv",
    "TetherParams",
    "TetherState",
    "__version__",
    "get_scenario",
    "observation_to_state",
    "params_of",
]
