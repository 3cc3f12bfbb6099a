"""Options of the minimum-time capture problem (:class:`OptimalParams`)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import Any

#: The flyable reference's margins (:meth:`OptimalParams.flyable`).
FLYABLE_TENSION_SHARE = 0.10
"""A tenth of the static tension kept at every node."""
FLYABLE_TERMINAL_MARGIN = 0.5
"""Half of each squared capture bound kept free at and after the capture node: the amplitudes end within
0.71 of their bounds."""


@dataclass(frozen=True)
class OptimalParams:
    """Options of :func:`~baselines.optimal.solve_min_time` (validated; a bad value is one ValueError).

    The problem is built on the env's own model and limits (its
    :class:`~tether_env.TetherParams`); these fields set only how it is
    discretized, searched and solved.
    """

    decision_steps: int = 6
    """Env control steps (10 s each) per decision interval: one control is held
    over them.  1 is the env's own grid; 6 (60 s) makes the NLP six times
    smaller and, on the one state measured, the optimum 4 % later than on the
    10-s grid (README, "The limit")."""
    substeps: int = 1
    """RK4 substeps per 10-s control step in the solver's model.  The env
    integrates at 10 (1-s substeps); the solver's default of 1 (10-s RK4
    steps) costs a tenth, and the two models differ by about 6e-8 of the
    state scales per 60-s interval, which the tracked actions absorb (the
    replay stayed within 4e-5 of the scales of the solver's nodes; measured:
    README, "The limit").  Tension and length are constrained at the solver's
    RK4 nodes; the replay checks the env's."""
    horizon_orbits: float = 2.5
    """Latest capture time the problem considers (orbits).  A state that needs
    longer is reported as ``"not_captured_in_horizon"``."""
    hold_orbits: float = 0.25
    """After the capture node the tether is held (action 0) and the capture
    bounds are required at every node of at least this long a window (orbits);
    the replay in the env checks them to the episode's end."""
    terminal_margin: float = 0.03
    """Fraction of each capture bound kept free at the capture node and in the
    hold window: the squared amplitudes must be at most (1 - margin) times the
    squared bounds (and the length error likewise), so that the small
    nonlinear and pitch-roll exchange of the equivalent amplitudes in a free
    libration (below 1 % at 0.01 rad, measured) cannot leave the bounds."""
    tension_margin: float = 1e-3
    """Lowest tension allowed at every RK4 node, in units of omega^2 L_nom
    (about 1e-6 N/kg at the defaults; the static tension is 3 units): room
    for the solver's constraint tolerance, so that the env never sees T < 0."""
    tension_share: float = 0.0
    """Share of the static tension ``3 omega^2 L`` (at each node's own length) that the tension must keep
    on top of ``tension_margin``: 0 rides the slack bound (the limit); :meth:`flyable` keeps 10 %, room
    that a feedback policy, a float32 action or a sensor error can use without going slack."""
    length_margin: float = 1.0
    """Distance kept from the length stops at every RK4 node (m)."""
    complementarity_weight: float = 1.0
    """Weight of the summed products of the deploy and brake shares in the
    objective: it makes the two-share control an env action (one share zero)."""
    max_solve_time_s: float = 60.0
    """CPU-time limit of one IPOPT solve (IPOPT's ``max_cpu_time``; CPU time, so that a loaded machine
    stops the same solves as an idle one)."""
    max_total_time_s: float = 300.0
    """CPU-time limit of the whole minimum-time search for one state (s)."""
    max_iterations: int = 1000
    """IPOPT iteration limit per solve."""
    tolerance: float = 1e-6
    """IPOPT's ``tol`` (scaled NLP)."""
    constraint_tolerance: float = 1e-8
    """IPOPT's ``constr_viol_tol``: constraint violation accepted at a solution
    (scaled units; 1e-8 of a 100-m length unit is 1 um)."""
    max_searches: int = 14
    """Most solves in the search over the capture node."""
    jit: bool = True
    """Compile the interval function and its derivatives to C with the system compiler (CasADi's
    ``shell`` compiler, ``gcc -O1``), once per process and model: the NLP of every capture node maps the
    same compiled function.  Measured on a benchmark state: an IPOPT iteration 5-8x faster (the
    Hessian of the Lagrangian 63 -> 6 ms), for about 35 s of compiling at the first solve of a
    process.  ``False`` evaluates CasADi's symbolic functions instead (no compiler needed)."""
    threads: int = 1
    """Threads for the mapped interval function (CasADi ``map(..., 'thread', n)``)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ("int", int):
                if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                    raise ValueError(f"OptimalParams.{f.name} must be an integer, got {value!r}")
            elif f.type in ("float", float):
                if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                    raise ValueError(f"OptimalParams.{f.name} must be a finite number, got {value!r}")
            elif f.type in ("bool", bool) and not isinstance(value, bool):
                raise ValueError(f"OptimalParams.{f.name} must be True or False, got {value!r}")
        positive = (
            "decision_steps",
            "substeps",
            "horizon_orbits",
            "hold_orbits",
            "tension_margin",
            "max_solve_time_s",
            "max_total_time_s",
            "max_iterations",
            "tolerance",
            "constraint_tolerance",
            "max_searches",
            "threads",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"OptimalParams.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.terminal_margin < 1.0:
            raise ValueError(f"OptimalParams.terminal_margin must be in [0, 1), got {self.terminal_margin!r}")
        if not 0.0 <= self.tension_share < 1.0:
            raise ValueError(f"OptimalParams.tension_share must be in [0, 1), got {self.tension_share!r}")
        if self.length_margin < 0 or self.complementarity_weight < 0:
            raise ValueError("OptimalParams.length_margin and complementarity_weight must be >= 0")

    @classmethod
    def flyable(cls, **changes: Any) -> OptimalParams:
        """The flyable reference's options: :data:`FLYABLE_TENSION_SHARE` of the static tension kept at every
        node and :data:`FLYABLE_TERMINAL_MARGIN` of each squared capture bound kept free, other fields as given.
        The limit is the default options (tension down to the slack bound, the end on the capture bound)."""
        return replace(cls(tension_share=FLYABLE_TENSION_SHARE, terminal_margin=FLYABLE_TERMINAL_MARGIN), **changes)
