"""tether-rl: damping tethered-satellite librations by reeling the tether.

``import tether_env`` registers ``TetherLibration-v0`` with gymnasium.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from tether_env.difference_estimator import DifferenceEstimator
from tether_env.dynamics import TetherState
from tether_env.elastic import ElasticTetherState
from tether_env.env import TetherLibrationEnv
from tether_env.estimated_state import ESTIMATORS, EstimatedState
from tether_env.estimator import LibrationFilter
from tether_env.metrics import CaptureTracker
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
from tether_env.sensors import OBSERVATION_MODES, SensorParams
from tether_env.spaces import observation_to_state
from tether_env.vector_env import TetherLibrationVectorEnv

__version__ = "0.2.0"

ENV_ID = "TetherLibration-v0"
ENV_ID_CAPTURE = "TetherLibrationCapture-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="tether_env.env:TetherLibrationEnv",
        vector_entry_point="tether_env.vector_env:TetherLibrationVectorEnv",
        max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
    )
if ENV_ID_CAPTURE not in registry:
    register(
        id=ENV_ID_CAPTURE,
        entry_point="tether_env.env_capture:TetherLibrationCaptureEnv",
        vector_entry_point="tether_env.env_capture:TetherLibrationCaptureVectorEnv",
        max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
    )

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
