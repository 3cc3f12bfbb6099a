"""Physical, hardware and episode parameters, as frozen dataclasses with units.

Nothing here imports gymnasium: the dynamics, the baselines and analysis code
use these parameters directly.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

#: Standard gravitational parameter of the Earth (m^3/s^2), WGS-84.
EARTH_MU = 3.986004418e14
#: Equatorial radius of the Earth (m), WGS-84.
EARTH_RADIUS = 6_378_137.0
#: 600 nautical miles (m); the altitude of the note's simulations.
NOTE_ALTITUDE = 600 * 1852.0


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


def as_real_array(value: Any, what: str) -> npt.NDArray[np.float64]:
    """``value`` (a real number or an array-like of them) as a float64 array.

    ValueError naming ``what`` for None, strings, bools, complex numbers and anything else
    that is not real numbers (finiteness is the caller's to check).
    """
    if value is None or isinstance(value, (str, bytes)):
        raise ValueError(f"{what} must be a real number or an array of them, got {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a real number or an array of them, got {value!r}") from None
    if arr.dtype == object:
        real = all(isinstance(x, numbers.Real) and not isinstance(x, bool) for x in arr.ravel())
    else:
        real = arr.dtype != np.bool_ and np.issubdtype(arr.dtype, np.number) and not np.iscomplexobj(arr)
    if not real:
        raise ValueError(f"{what} must be real numbers, got {value!r}")
    return arr.astype(np.float64)


def _require_finite(obj: object) -> None:
    """Every field annotated ``float`` must hold a finite real number (not a bool, str or None)."""
    for f in fields(obj):  # type: ignore[arg-type]
        if f.type not in ("float", float):
            continue
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{type(obj).__name__}.{f.name} must be a real number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{type(obj).__name__}.{f.name} must be finite, got {value!r}")


#: The tether models of :attr:`TetherParams.tether_model`.
TETHER_MODELS = ("rigid", "elastic")


@dataclass(frozen=True)
class TetherParams:
    """Parameters of the tethered end mass, the reel hardware and the episode.

    The defaults describe the note's case: a 1-km tether from a satellite in a
    circular orbit 600 nmi up.  The hardware limits are those an engineer would
    put on such a station; they are the same for every policy.
    """

    altitude: float = NOTE_ALTITUDE
    """Altitude of the circular orbit of the attachment point (m)."""
    earth_mu: float = EARTH_MU
    """Gravitational parameter of the Earth (m^3/s^2)."""
    earth_radius: float = EARTH_RADIUS
    """Radius of the Earth used with ``altitude`` (m)."""
    nominal_length: float = 1000.0
    """Desired station-keeping tether length (m)."""
    deploy_accel_coeff: float = 2.25
    """c in the deployment limit Lddot <= c * omega^2 * L (-).  The tether goes
    slack at zero libration when Lddot reaches 3 omega^2 L; the note's 2.25
    keeps tension positive for librations up to about 20 deg in pitch and roll
    together (at rest at equal angles the exact limit is 19.6 deg)."""
    brake_accel_limit: float = 0.1
    """Largest length deceleration the reel brake/motor can apply, |Lddot| for
    Lddot < 0 (m/s^2).  0.1 m/s^2 nulls the fastest rates the yo-yo profiles use
    (about 0.7 m/s for a 100-m stroke) in 7 s, short against the 3,200-s roll
    period, and is about 50 times the deployment limit at 1 km."""
    min_length: float = 500.0
    """Hard lower length stop (m).  Reeling below it ends the episode."""
    max_length: float = 1500.0
    """Hard upper length stop: the tether stored on the reel (m)."""
    angle_limit: float = math.pi / 3
    """|pitch| or |roll| beyond this ends the episode (rad).  60 deg is far
    outside the gravity-gradient libration regime the model describes."""
    control_interval: float = 10.0
    """Time between actions; the action is held over it (s)."""
    physics_substep: float = 1.0
    """Largest RK4 substep inside one control interval (s)."""
    horizon_orbits: float = 12.0
    """Episode length in orbit periods; reaching it truncates the episode."""
    capture_roll_amplitude: float = 0.01
    """Capture bound on the roll equivalent amplitude (rad); the note's
    desired residual angle phi_m."""
    capture_pitch_amplitude: float = 0.01
    """Capture bound on the pitch equivalent amplitude (rad)."""
    capture_length_error: float = 2.0
    """Capture bound on |L - nominal_length| (m)."""
    capture_hold_orbits: float = 0.0
    """0: an episode runs to the horizon.  > 0: it also ends (terminated, reason ``"captured"``) once
    the capture bounds have held for this long (orbits): the episode definition of
    ``TetherLibrationCapture-v0``, where there is nothing left to learn after a held capture."""
    tether_model: str = "rigid"
    """"rigid": the note's massless rigid rod (Eqs. 1-3).  "elastic": a massless spring-damper
    paid out by the reel (:mod:`tether_env.physics.elastic`); the action drives the reel, the
    observation shows the reel length and rate, and the state has eight fields."""
    axial_stiffness: float = 1570.0
    """k = EA/m of the elastic tether (m/s^2); the spring constant per unit end mass is k/l.
    1,570: a 1-mm high-modulus polyethylene line (Dyneema/Spectra fibre, E about 100 GPa,
    EA = 7.85e4 N) on a 50-kg end mass; axial period about 5 s at 1 km.  Unused when rigid."""
    axial_damping_ratio: float = 0.05
    """zeta of the elastic tether's axial mode (-): braided polymer lines lose a few percent of
    their strain energy per cycle; 0.05 is a middle value, not a measurement.  Unused when rigid."""
    reel_jerk_limit: float = 0.0
    """Slew limit of the elastic tether's reel (m/s^3): the reel acceleration moves toward each
    new command at this rate instead of jumping (0: no limit, the reel follows the command at
    once, as in the rigid model).  ``baselines.stretch_limits.stretch_safe_limits`` gives the
    jerk that keeps the tension's swing positive (4.45e-4 m/s^3 at 1 km).  Elastic only."""

    def __post_init__(self) -> None:
        _require_finite(self)
        _require(
            self.tether_model in TETHER_MODELS,
            f"tether_model must be one of {TETHER_MODELS}, got {self.tether_model!r}",
        )
        _require(self.altitude > 0, f"altitude must be > 0 m, got {self.altitude}")
        _require(self.earth_mu > 0, f"earth_mu must be > 0, got {self.earth_mu}")
        _require(self.earth_radius > 0, f"earth_radius must be > 0, got {self.earth_radius}")
        _require(
            0 < self.min_length < self.nominal_length < self.max_length,
            "lengths must satisfy 0 < min_length < nominal_length < max_length, got "
            f"{self.min_length}, {self.nominal_length}, {self.max_length}",
        )
        _require(
            0 < self.deploy_accel_coeff < 3,
            "deploy_accel_coeff must be in (0, 3): at 3 the tether is slack even with no "
            f"libration, got {self.deploy_accel_coeff}",
        )
        _require(
            self.brake_accel_limit > 0,
            f"brake_accel_limit must be > 0 m/s^2, got {self.brake_accel_limit}",
        )
        _require(
            0 < self.angle_limit < math.pi / 2,
            f"angle_limit must be in (0, pi/2) rad, got {self.angle_limit}",
        )
        _require(self.control_interval > 0, "control_interval must be > 0 s")
        _require(self.physics_substep > 0, "physics_substep must be > 0 s")
        _require(self.horizon_orbits > 0, "horizon_orbits must be > 0")
        _require(self.capture_roll_amplitude > 0, "capture_roll_amplitude must be > 0 rad")
        _require(self.capture_pitch_amplitude > 0, "capture_pitch_amplitude must be > 0 rad")
        _require(self.capture_length_error > 0, "capture_length_error must be > 0 m")
        _require(self.capture_hold_orbits >= 0, f"capture_hold_orbits must be >= 0, got {self.capture_hold_orbits}")
        _require(
            self.min_length < self.nominal_length - self.capture_length_error
            and self.nominal_length + self.capture_length_error < self.max_length,
            "the capture length band must lie inside the length stops",
        )
        _require(
            self.max_episode_steps >= 1,
            "horizon_orbits is shorter than one control interval",
        )
        self._check_elastic()

    def _check_elastic(self) -> None:
        _require(self.axial_stiffness > 0, f"axial_stiffness must be > 0 m/s^2, got {self.axial_stiffness}")
        _require(
            0 <= self.axial_damping_ratio < 1,
            f"axial_damping_ratio must be in [0, 1) (an underdamped axial mode), got {self.axial_damping_ratio}",
        )
        _require(self.reel_jerk_limit >= 0, f"reel_jerk_limit must be >= 0 m/s^3 (0: none), got {self.reel_jerk_limit}")
        _require(
            self.reel_jerk_limit == 0 or self.tether_model == "elastic",
            "reel_jerk_limit applies to the elastic tether only (tether_model='elastic')",
        )
        slowest = math.sqrt(self.axial_stiffness / self.max_length)
        _require(
            slowest >= 10 * self.orbit_rate,
            f"axial_stiffness {self.axial_stiffness} m/s^2 makes the axial mode at max_length "
            f"({slowest:.3g} rad/s) too slow next to the orbit rate ({self.orbit_rate:.3g} rad/s): the "
            "elastic model needs it at least 10 times faster",
        )

    @property
    def is_elastic(self) -> bool:
        """True for the elastic tether model."""
        return self.tether_model == "elastic"

    @property
    def orbit_radius(self) -> float:
        """Radius of the circular orbit (m)."""
        return self.earth_radius + self.altitude

    @property
    def orbit_rate(self) -> float:
        """Orbital angular rate omega (rad/s)."""
        return math.sqrt(self.earth_mu / self.orbit_radius**3)

    @property
    def orbit_period(self) -> float:
        """Orbit period 2 pi / omega (s)."""
        return 2 * math.pi / self.orbit_rate

    @property
    def substeps_per_step(self) -> int:
        """Number of equal RK4 substeps per control interval."""
        return max(1, math.ceil(self.control_interval / self.physics_substep - 1e-9))

    @property
    def max_episode_steps(self) -> int:
        """Number of control steps in the horizon."""
        return math.ceil(self.horizon_orbits * self.orbit_period / self.control_interval - 1e-9)

    @property
    def capture_hold_steps(self) -> int:
        """Control steps of ``capture_hold_orbits`` (0: no early end on capture)."""
        if self.capture_hold_orbits == 0:
            return 0
        return max(1, math.ceil(self.capture_hold_orbits * self.orbit_period / self.control_interval - 1e-9))

    @property
    def deploy_accel_gain(self) -> float:
        """c * omega^2: the deployment limit per metre of tether (1/s^2)."""
        return self.deploy_accel_coeff * self.orbit_rate**2


@dataclass(frozen=True)
class Scenario:
    """Distribution of initial librations.

    Roll and pitch start on their linear modes, phi = A cos(psi),
    phi_dot = -2 omega A sin(psi) (pitch with sqrt(3) omega), with amplitude A
    and phase psi drawn uniformly; the tether starts at rest at a uniformly
    drawn length.
    """

    name: str = "paper"
    """Label used in logs and results."""
    roll_amplitude_min: float = 0.0
    """Smallest initial roll amplitude (rad)."""
    roll_amplitude_max: float = 0.2
    """Largest initial roll amplitude (rad)."""
    pitch_amplitude_min: float = 0.0
    """Smallest initial pitch amplitude (rad)."""
    pitch_amplitude_max: float = 0.1
    """Largest initial pitch amplitude (rad)."""
    length_min: float = 900.0
    """Shortest initial length (m)."""
    length_max: float = 1100.0
    """Longest initial length (m)."""

    def __post_init__(self) -> None:
        _require_finite(self)
        _require(
            0 <= self.roll_amplitude_min <= self.roll_amplitude_max < math.pi / 2,
            "roll amplitudes must satisfy 0 <= min <= max < pi/2",
        )
        _require(
            0 <= self.pitch_amplitude_min <= self.pitch_amplitude_max < math.pi / 2,
            "pitch amplitudes must satisfy 0 <= min <= max < pi/2",
        )
        _require(0 < self.length_min <= self.length_max, "lengths must satisfy 0 < min <= max")

    def check_fits(self, params: TetherParams) -> None:
        """Raise ValueError if this scenario can start outside the hard limits."""
        _require(
            params.min_length < self.length_min and self.length_max < params.max_length,
            f"scenario {self.name!r} initial lengths [{self.length_min}, {self.length_max}] m "
            f"are not inside the length stops ({params.min_length}, {params.max_length}) m",
        )
        _require(
            max(self.roll_amplitude_max, self.pitch_amplitude_max) < params.angle_limit,
            f"scenario {self.name!r} amplitudes reach the angle limit {params.angle_limit} rad",
        )


#: The named scenarios of initial librations.
SCENARIOS: dict[str, Scenario] = {
    "paper": Scenario(name="paper", roll_amplitude_max=0.2, pitch_amplitude_max=0.1),
    "hard": Scenario(name="hard", roll_amplitude_max=0.35, pitch_amplitude_max=0.35),
}


def get_scenario(scenario: str | Scenario) -> Scenario:
    """Look a scenario up by name, or pass a :class:`Scenario` through."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str) and scenario in SCENARIOS:
        return SCENARIOS[scenario]
    raise ValueError(f"unknown scenario {scenario!r}; choose one of {sorted(SCENARIOS)}")


@dataclass(frozen=True)
class RewardConfig:
    """Weights and shape of the dense reward.

    Each step pays ``-cost`` where ``cost = min(1, roll_weight * f(A_roll)
    + pitch_weight * f(A_pitch) + length_weight * f(|L - L_nom|)
    + effort_weight * action^2 + uncaptured_weight * [not captured])``.  With ``shape="linear"``, f(x) = x / scale
    (``amplitude_scale`` for the angles, ``length_scale`` for the length);
    with ``shape="log"``, f(x) = log(1 + x / bound) / log(1 + scale / bound)
    with the capture bound of that quantity (still 1 at the scale, but steep
    near capture, so the last centimetres of amplitude still pay).
    A termination charges the largest per-step cost for every step left in the
    horizon, so ending an episode never pays better than staying in it.

    ``objective="capture_time"`` replaces that cost (the weights above then do not apply): each step
    costs its duration in orbits, ``dt``, while the capture bounds do not hold, plus
    ``dt * (roll_cost * l(A_roll) + pitch_cost * l(A_pitch) + length_cost * l(|L - L_nom|))`` with
    ``l(x) = ln(max(x, b) / b)`` the log excess over that quantity's capture bound b, capped at its value
    at the angle limit (the length stops).  The return is then minus the time to capture in orbits, plus
    log-amplitude charges that keep pointing toward capture when the time alone says little.  A
    termination costs the largest per-step cost for this and every remaining step, plus
    ``termination_penalty`` orbits.
    """

    roll_weight: float = 0.5
    """Weight of the roll equivalent amplitude (-)."""
    pitch_weight: float = 0.3
    """Weight of the pitch equivalent amplitude (-)."""
    length_weight: float = 0.2
    """Weight of the length error (-)."""
    effort_weight: float = 0.0
    """Weight of the squared normalized action (-)."""
    amplitude_scale: float = 0.2
    """Amplitude that costs one weight unit (rad)."""
    length_scale: float = 100.0
    """Length error that costs one weight unit (m)."""
    uncaptured_weight: float = 0.0
    """Cost of every step outside the capture bounds (-): a direct charge on
    the time to capture."""
    shape: str = "linear"
    """"linear" or "log" (see above)."""
    objective: str = "amplitude"
    """"amplitude" (the cost above; ``TetherLibration-v0``) or "capture_time" (see above;
    ``TetherLibrationCapture-v0``)."""
    roll_cost: float = 0.0
    """"capture_time": weight of the log excess of the roll equivalent amplitude (-)."""
    pitch_cost: float = 0.0
    """"capture_time": weight of the log excess of the pitch equivalent amplitude (-)."""
    length_cost: float = 0.0
    """"capture_time": weight of the log excess of the length error (-)."""
    termination_penalty: float = 0.0
    """"capture_time": extra cost of a termination (slack tether, length stop, angle limit) (orbits)."""
    safety_tension_share: float = 0.25
    """The safety margin of ``info["cost"]``, as a share of the static tension at rest at the nominal length,
    3 omega^2 L_nom (-): the cost is the step's lowest tension's shortfall below the margin, over the margin
    (0 while comfortably taut, 1 at slack).  Not part of the reward: for constrained RL."""

    def __post_init__(self) -> None:
        _require_finite(self)
        for name in ("roll_weight", "pitch_weight", "length_weight", "effort_weight", "uncaptured_weight",
                     "roll_cost", "pitch_cost", "length_cost", "termination_penalty"):  # fmt: skip
            _require(getattr(self, name) >= 0, f"RewardConfig.{name} must be >= 0")
        _require(0 < self.safety_tension_share <= 1, "RewardConfig.safety_tension_share must be in (0, 1]")
        _require(
            self.objective in ("amplitude", "capture_time"),
            f"RewardConfig.objective must be 'amplitude' or 'capture_time', got {self.objective!r}",
        )
        _require(self.amplitude_scale > 0, "RewardConfig.amplitude_scale must be > 0 rad")
        _require(self.length_scale > 0, "RewardConfig.length_scale must be > 0 m")
        _require(self.shape in ("linear", "log"), f"RewardConfig.shape must be 'linear' or 'log', got {self.shape!r}")


#: Control steps in the default horizon (used for the registration).
DEFAULT_MAX_EPISODE_STEPS: int = TetherParams().max_episode_steps


def params_of(env: Any) -> TetherParams:
    """The :class:`TetherParams` of an env, found through any stack of wrappers.

    Takes a single env (``gym.make`` wrappers included), a vector env (wrapped or not),
    a Stable-Baselines3 VecEnv over one (``venv``), anything with a ``params`` attribute
    holding TetherParams, or TetherParams themselves.  ValueError if there are none.
    """
    seen: set[int] = set()
    candidate = env
    while candidate is not None and id(candidate) not in seen:
        seen.add(id(candidate))
        if isinstance(candidate, TetherParams):
            return candidate
        params = getattr(candidate, "params", None)
        if isinstance(params, TetherParams):
            return params
        unwrapped = getattr(candidate, "unwrapped", None)
        params = getattr(unwrapped, "params", None)
        if isinstance(params, TetherParams):
            return params
        candidate = getattr(candidate, "env", None) or getattr(candidate, "venv", None)
    raise ValueError(
        f"cannot find TetherParams on {type(env).__name__}: pass a TetherLibration-v0 env, its vector env, "
        "an SB3 VecEnv over one, or a TetherParams"
    )
