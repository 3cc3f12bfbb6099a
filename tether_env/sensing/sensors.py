"""Angle and reel sensors: what a policy sees in ``observation_mode="measured"``.

The note's premise: the libration angles are measured at the tether attachment
and the rates are derived from the angle history.  A measurement is the 4-vector
``(theta, phi, length, length_dot)`` (rad, rad, m, m/s):

    theta_m = Q(theta + b_theta + angle_noise_std * n_1)
    phi_m   = Q(phi   + b_phi   + angle_noise_std * n_2)
    L_m     = L    + length_noise_std    * n_3
    Ldot_m  = Ldot + reel_rate_noise_std * n_4

with ``n_k`` independent standard normals, one draw per sample, ``Q`` rounding to
the nearest multiple of ``angle_quantization`` (none if 0), and per-episode
angle biases ``b = angle_bias + angle_bias_std * m`` (``m`` two standard normals
drawn at the start of each episode, independent for pitch and roll).

Random numbers.  Each sub-env owns two generators of its own (sample noise and
episode bias), derived from the entropy its env generator was seeded with
(:func:`sensor_seed_sequences`), so the initial states the env draws are
untouched, and N sub-envs seeded ``seed + i`` draw exactly what N single envs
seeded ``seed + i`` draw.  Every sample consumes four normals and every episode
start two, whatever the noise levels, so the same seed gives the same
normalized noise at every noise level (a sweep compares like with like).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from tether_env.params import TetherParams
from tether_env.physics.rigid import STATE_FIELDS
from tether_env.physics.rigid_integrator import integrate
from tether_env.task.kernel import OBS_ANGLE_SCALE, OBS_LENGTH_RATE_SCALE, OBS_LENGTH_SCALE
from tether_env.task.models import tether_model_of

FloatArray = npt.NDArray[np.float64]

#: The env's ``observation_mode`` values: the exact state, or the sensors' measurement.
OBSERVATION_MODES = ("state", "measured")
#: The components of a measurement, in order (rad, rad, m, m/s).
MEASUREMENT_FIELDS = ("theta", "phi", "length", "length_dot")
#: Standard normals consumed per measurement and per episode start.
NORMALS_PER_MEASUREMENT = 4
NORMALS_PER_EPISODE = 2
#: First word of the SeedSequence spawn key of the sensor streams ("SENS"): keeps them
#: apart from the env's own generator, which gymnasium seeds with an empty spawn key.
SENSOR_SPAWN_KEY = 0x53454E53
NOISE_STREAM, BIAS_STREAM = 0, 1
#: Standard normals drawn per sub-env and refill (one generator call per sub-env per block).
DEFAULT_BLOCK = 256
#: Upper bounds of :attr:`SensorParams.history`, in seconds and in readings (one per control interval):
#: every reset integrates and reads each of them (about 1 ms a reading) and holds them all in memory.
MAX_HISTORY = 10_000.0
MAX_HISTORY_SAMPLES = 1_000
#: (theta, theta_dot, phi, phi_dot, L, Ldot) -> (-theta, theta_dot, phi, -phi_dot, L, -Ldot) with t -> -t
#: maps solutions of Eqs. (1)-(2) with a constant Lddot onto solutions (derived in history_states).
TIME_REVERSAL = np.array([-1.0, 1.0, 1.0, -1.0, 1.0, -1.0])


@dataclass(frozen=True)
class SensorParams:
    """Noise model of the attachment-point angle sensor and the reel encoder.

    All fields default to 0: an exact sensor.  Each must be a finite real number;
    the standard deviations and the quantization must be >= 0.
    """

    angle_noise_std: float = 0.0
    """Standard deviation of the white measurement noise on each angle (rad);
    independent for pitch and roll, one draw per sample (every control step)."""
    angle_bias: float = 0.0
    """Mean angle bias, the same on pitch and roll in every episode (rad): a
    mounting misalignment known to the estimator (its prior mean)."""
    angle_bias_std: float = 0.0
    """Standard deviation of the per-episode bias draw around ``angle_bias`` (rad),
    independent for pitch and roll, constant within an episode."""
    angle_quantization: float = 0.0
    """Resolution of the angle readout (rad): the reading is rounded to the
    nearest multiple of it after the noise is added (0: no rounding)."""
    length_noise_std: float = 0.0
    """Standard deviation of the white noise on the measured tether length (m)."""
    reel_rate_noise_std: float = 0.0
    """Standard deviation of the white noise on the measured reel rate Ldot (m/s)."""
    history: float = 300.0
    """How long the sensor has been reading, one sample per control interval, before the
    episode starts (s): the estimator starts from these readings of the libration coasting
    into the initial state (:func:`history_states`) and the t = 0 reading.  With 0 it starts
    from the t = 0 reading alone, with the rates unknown.  At most :data:`MAX_HISTORY` (10,000 s,
    about 1.5 orbits) and :data:`MAX_HISTORY_SAMPLES` (1,000) readings: each costs an integration
    of one control interval at every reset."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"SensorParams.{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"SensorParams.{f.name} must be finite, got {value!r}")
            if f.name != "angle_bias" and value < 0:
                raise ValueError(f"SensorParams.{f.name} must be >= 0, got {value!r}")
        if self.history > MAX_HISTORY:
            raise ValueError(
                f"SensorParams.history must be at most {MAX_HISTORY:g} s (each reading before t = 0 is "
                f"integrated at every reset), got {self.history!r}"
            )

    @property
    def exact(self) -> bool:
        """True when every measurement equals the true value."""
        return all(getattr(self, f.name) == 0 for f in fields(self) if f.name != "history")

    def history_samples(self, params: TetherParams) -> int:
        """Readings before t = 0: whole control intervals in ``history``."""
        return math.floor(self.history / params.control_interval + 1e-9)

    @property
    def angle_variance(self) -> float:
        """Variance of one angle reading about (angle + bias) (rad^2): the white noise
        plus the rounding error, taken as uniform over one quantization step (q^2 / 12)."""
        return self.angle_noise_std**2 + self.angle_quantization**2 / 12.0


def check_observation_mode(observation_mode: object, sensor: object, params: TetherParams) -> SensorParams | None:
    """The sensor of an env with ``observation_mode`` (``"state"`` or ``"measured"``) and ``params``:
    ``sensor`` (default ``SensorParams()``) in measured mode, None in state mode.
    ValueError, in one line, for an unknown mode, a sensor that is not a
    :class:`SensorParams`, a sensor given with the state observation (which it would not change),
    measured mode on the elastic tether (the readings before t = 0 and the estimators
    integrate the rigid tether's Eqs. (1)-(3)), or a history of more than
    :data:`MAX_HISTORY_SAMPLES` control intervals."""
    if observation_mode not in OBSERVATION_MODES:
        raise ValueError(f"observation_mode must be one of {OBSERVATION_MODES}, got {observation_mode!r}")
    if observation_mode == "state":
        if sensor is not None:
            raise ValueError('sensor is used only with observation_mode="measured"; the state observation is exact')
        return None
    if not tether_model_of(params).measurable:
        raise ValueError(
            'observation_mode="measured" models the rigid tether only (its history and estimators integrate '
            "Eqs. (1)-(3)); use tether_model='rigid' or the state observation"
        )
    if sensor is None:
        return SensorParams()
    if not isinstance(sensor, SensorParams):
        raise ValueError(f"sensor must be a tether_env.SensorParams, got {type(sensor).__name__}")
    if sensor.history_samples(params) > MAX_HISTORY_SAMPLES:
        raise ValueError(
            f"SensorParams.history={sensor.history:g} s is {sensor.history_samples(params)} readings of "
            f"{params.control_interval:g} s; at most {MAX_HISTORY_SAMPLES} are read before t = 0"
        )
    return sensor


def sensor_entropy(seed: int) -> int:
    """The entropy the sensor streams are seeded from: the env generator's seed, or fresh
    entropy when it is unknown (-1: a generator set directly instead of through a seed)."""
    return int(seed) if seed >= 0 else int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]


def sensor_seed_sequences(entropy: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """The sample-noise and episode-bias seed sequences of a sub-env whose env
    generator was seeded with ``entropy`` (``env.np_random_seed``; ``seed + i``
    for sub-env ``i`` of a vector env reset with ``seed``)."""
    if isinstance(entropy, bool) or not isinstance(entropy, (int, np.integer)) or entropy < 0:
        raise ValueError(f"sensor seed entropy must be a non-negative integer, got {entropy!r}")
    return (
        np.random.SeedSequence(int(entropy), spawn_key=(SENSOR_SPAWN_KEY, NOISE_STREAM)),
        np.random.SeedSequence(int(entropy), spawn_key=(SENSOR_SPAWN_KEY, BIAS_STREAM)),
    )


def measure(states: FloatArray, sensor: SensorParams, normals: FloatArray, bias: FloatArray) -> FloatArray:
    """Measurements ``(N, 4)`` of true states ``(N, 6)``, given the draws.

    ``normals`` ``(N, 4)`` are this sample's standard normals (pitch, roll,
    length, reel rate) and ``bias`` ``(N, 2)`` the episode's angle biases (rad).
    A pure function: the same arguments give the same measurements.
    """
    states = np.asarray(states, dtype=np.float64)
    n = states.shape[0]
    if states.shape != (n, 6) or np.shape(normals) != (n, 4) or np.shape(bias) != (n, 2):
        raise ValueError(
            f"measure needs states (N, 6), normals (N, 4), bias (N, 2); got {states.shape}, "
            f"{np.shape(normals)}, {np.shape(bias)}"
        )
    out = np.empty((n, 4))
    angles = states[:, (0, 2)] + bias + sensor.angle_noise_std * normals[:, :2]
    q = sensor.angle_quantization
    out[:, :2] = np.rint(angles / q) * q if q > 0 else angles
    out[:, 2] = states[:, 4] + sensor.length_noise_std * normals[:, 2]
    out[:, 3] = states[:, 5] + sensor.reel_rate_noise_std * normals[:, 3]
    return out


def history_states(initial: FloatArray, params: TetherParams, samples: int) -> FloatArray:
    """True states ``(N, samples, 6)`` at t = -samples dt, ..., -dt (oldest first, dt the
    control interval) of systems that coasted (Lddot = 0) into ``initial`` ``(N, 6)`` at t = 0.

    The free motion is integrated backwards through a symmetry: with Lddot constant,
    Eqs. (1)-(2) are unchanged under t -> -t with theta -> -theta, phi_dot -> -phi_dot,
    Ldot -> -Ldot (theta_dot and phi keep their sign).  So the state at -t is the
    mirror image of the forward RK4 solution, from the mirrored initial state, at +t.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise ValueError(f"samples must be a non-negative integer, got {samples!r}")
    x = np.ascontiguousarray(np.asarray(initial, dtype=np.float64) * TIME_REVERSAL)
    if x.ndim != 2 or x.shape[1] != 6:
        raise ValueError(f"initial must have shape (N, 6), got {np.shape(initial)}")
    out = np.empty((x.shape[0], samples, 6))
    for k in range(samples):
        integrate(x, 0.0, 0.0, params.orbit_rate, params.control_interval, params.physics_substep, stop_on_slack=False)
        out[:, samples - 1 - k] = x * TIME_REVERSAL
    return out


def check_history(initial: FloatArray, sensor: SensorParams, params: TetherParams) -> None:
    """ValueError unless the tether can have coasted (held, Lddot = 0) into every initial state (rows of
    ``initial``) over the sensor's history: its length L - Ldot t inside the stops throughout, and the
    libration finite (a roll through 90 deg, where Eqs. (1)-(2) are singular, overflows)."""
    span = sensor.history_samples(params) * params.control_interval
    state = np.ascontiguousarray(np.atleast_2d(initial), dtype=np.float64)
    earliest = state[:, 4] - state[:, 5] * span
    outside = (earliest <= params.min_length) | (earliest >= params.max_length)
    why = f"in measured mode the tether coasts into the initial state over SensorParams.history ({span:g} s)"
    if np.any(outside):
        i = int(np.flatnonzero(outside)[0])
        raise ValueError(
            f"initial_state length {state[i, 4]:g} m with length_dot {state[i, 5]:g} m/s was {earliest[i]:g} m "
            f"{span:g} s earlier, outside the stops ({params.min_length:g}, {params.max_length:g}) m: {why}; "
            "lower |length_dot| or shorten the history"
        )
    past = history_states(state, params, sensor.history_samples(params))
    diverged = ~np.all(np.isfinite(past), axis=(1, 2))
    if np.any(diverged):
        fields_i = dict(zip(STATE_FIELDS, state[int(np.flatnonzero(diverged)[0])].tolist(), strict=True))
        raise ValueError(
            f"initial_state {fields_i} has no finite past: {why}, and this libration overflows on the way; "
            "lower its rates or shorten the history"
        )


class Sensor:
    """The sensors of ``num_envs`` sub-envs: their random streams and episode biases.

    ``seed(i, entropy)`` (re)starts sub-env ``i``'s streams, ``start_episodes(mask)``
    draws new biases, ``sample(states, mask)`` measures the masked sub-envs.  A
    single env is a ``Sensor`` of one sub-env.  Normals are drawn in blocks of
    ``block`` samples per sub-env (numpy's streams do not depend on the block size,
    so any block gives the same numbers; a block only saves generator calls).
    """

    def __init__(self, sensor: SensorParams, num_envs: int, block: int = DEFAULT_BLOCK) -> None:
        if not isinstance(sensor, SensorParams):
            raise ValueError(f"sensor must be a SensorParams, got {type(sensor).__name__}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block < 1:
            raise ValueError(f"block must be a positive integer, got {block!r}")
        self.params = sensor
        self.num_envs = int(num_envs)
        self.block = int(block)
        n = self.num_envs
        self.bias = np.full((n, 2), sensor.angle_bias)
        """This episode's angle biases (pitch, roll) per sub-env (rad)."""
        self._noise_rngs: list[np.random.Generator | None] = [None] * n
        self._bias_rngs: list[np.random.Generator | None] = [None] * n
        self._normals = np.zeros((n, self.block, NORMALS_PER_MEASUREMENT))
        self._used = np.full(n, self.block, dtype=np.int64)
        self._draw = np.zeros((n, NORMALS_PER_MEASUREMENT))

    def seed(self, index: int, entropy: int) -> None:
        """Restart sub-env ``index``'s streams from its env generator's seed entropy."""
        noise_seq, bias_seq = sensor_seed_sequences(entropy)
        self._noise_rngs[index] = np.random.Generator(np.random.PCG64(noise_seq))
        self._bias_rngs[index] = np.random.Generator(np.random.PCG64(bias_seq))
        self._used[index] = self.block

    def start_episodes(self, mask: npt.NDArray[np.bool_]) -> None:
        """Draw the angle biases of the new episodes in ``mask``."""
        for i in np.flatnonzero(mask):
            normals = self._rng(self._bias_rngs, int(i)).standard_normal(NORMALS_PER_EPISODE)
            self.bias[i] = self.params.angle_bias + self.params.angle_bias_std * normals

    def sample_history(self, initial: FloatArray, mask: npt.NDArray[np.bool_], params: TetherParams) -> FloatArray:
        """The readings ``(N, K, 4)`` before t = 0 of the masked sub-envs, oldest first
        (K = ``history_samples``), of the libration coasting into ``initial`` ``(N, 6)``;
        they consume K samples' draws, in time order, before the t = 0 reading."""
        samples = self.params.history_samples(params)
        initial = np.asarray(initial, dtype=np.float64)
        rows = np.flatnonzero(mask)
        past = np.zeros((initial.shape[0], samples, 6))
        past[rows] = history_states(initial[rows], params, samples)  # only the new episodes coast back
        out = np.full((initial.shape[0], samples, 4), np.nan)
        for k in range(samples):
            out[:, k] = self.sample(np.ascontiguousarray(past[:, k]), mask)
        return out

    def sample(self, states: FloatArray, mask: npt.NDArray[np.bool_]) -> FloatArray:
        """Measurements ``(N, 4)`` of ``states`` ``(N, 6)``; rows outside ``mask`` are NaN
        and consume no draws."""
        draw = self._draw
        rows = np.flatnonzero(mask)
        for i in rows[self._used[rows] == self.block]:  # a refill every `block` samples
            self._normals[i] = self._rng(self._noise_rngs, int(i)).standard_normal(
                (self.block, NORMALS_PER_MEASUREMENT)
            )
            self._used[i] = 0
        draw[rows] = self._normals[rows, self._used[rows]]
        self._used[rows] += 1
        out = measure(states, self.params, draw, self.bias)
        out[~mask] = np.nan
        return out

    @staticmethod
    def _rng(rngs: list[np.random.Generator | None], index: int) -> np.random.Generator:
        rng = rngs[index]
        if rng is None:
            raise RuntimeError(f"sensor of sub-env {index} used before seed(); the env seeds it at reset")
        return rng


def measured_observation(measurement: FloatArray, params: TetherParams) -> npt.NDArray[np.float32]:
    """The measured observation ``(N, 4)`` float32: theta / 0.2, phi / 0.2,
    (L - L_nom) / 100 m, Ldot / (1 m/s) -- the scales of the state observation."""
    m = np.asarray(measurement, dtype=np.float64)
    if m.shape[-1] != 4:
        raise ValueError(f"measurement must have 4 components on its last axis, got shape {m.shape}")
    obs = np.empty(m.shape, dtype=np.float32)
    obs[..., 0] = m[..., 0] / OBS_ANGLE_SCALE
    obs[..., 1] = m[..., 1] / OBS_ANGLE_SCALE
    obs[..., 2] = (m[..., 2] - params.nominal_length) / OBS_LENGTH_SCALE
    obs[..., 3] = m[..., 3] / OBS_LENGTH_RATE_SCALE
    return obs


def observation_to_measurement(obs: npt.ArrayLike, params: TetherParams) -> FloatArray:
    """Invert :func:`measured_observation`: SI measurements from measured observations."""
    o = np.asarray(obs, dtype=np.float64)
    if o.shape[-1] != 4:
        raise ValueError(f"a measured observation has 4 components on its last axis, got shape {o.shape}")
    m = np.empty(o.shape)
    m[..., 0] = o[..., 0] * OBS_ANGLE_SCALE
    m[..., 1] = o[..., 1] * OBS_ANGLE_SCALE
    m[..., 2] = params.nominal_length + o[..., 2] * OBS_LENGTH_SCALE
    m[..., 3] = o[..., 3] * OBS_LENGTH_RATE_SCALE
    return m


def measured_observation_space(params: TetherParams, sensor: SensorParams) -> spaces.Box:
    """The single-env Box of the measured observation: 4 entries, no angle rates.

    The bounds of the state observation's angle, length and length-rate entries
    (angles to pi/2, the length one scale unit past each stop, the rate to
    100 m/s), widened by the bias and 10 standard deviations of the noise, which
    no reading reaches in practice (a 10-sigma normal has probability 1e-23).
    """
    angle_margin = abs(sensor.angle_bias) + 10.0 * (sensor.angle_bias_std + sensor.angle_noise_std)
    angle = (math.pi / 2 + angle_margin + sensor.angle_quantization) / OBS_ANGLE_SCALE
    length_margin = 10.0 * sensor.length_noise_std / OBS_LENGTH_SCALE
    low_len = (params.min_length - params.nominal_length) / OBS_LENGTH_SCALE - 1.0 - length_margin
    high_len = (params.max_length - params.nominal_length) / OBS_LENGTH_SCALE + 1.0 + length_margin
    rate = (100.0 + 10.0 * sensor.reel_rate_noise_std) / OBS_LENGTH_RATE_SCALE
    low = np.array([-angle, -angle, low_len, -rate], dtype=np.float32)
    high = np.array([angle, angle, high_len, rate], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)
