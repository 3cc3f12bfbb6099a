"""The note's yo-yo libration-damping law as a scripted policy.

This is the whole "Control Logic" of the note ("Libration Damping of a
Tethered Satellite by Yo-Yo Control with Angle Measurement"), read as
read where the note is ambiguous as follows: the missing Eq. 8 is the
commanded deployment ``Lddot = (1.5 omega)^2 L`` (75 % of the zero-libration
tension limit ``3 omega^2 L``, "the coefficient 2.25"), and Eqs. 9-11 are taken in
their exact cosh form.

* **Roll pump-down.**  While the roll metric ``E_phi = phi_dot^2 + 4 omega^2
  phi^2`` (Eq. 12a) exceeds the barrier ``E_b = 4 omega^2 phi_m^2`` (Eq. 12b),
  the tether is deployed toward the upper limit (1,050 m) as it passes the
  local vertical and retracted toward the lower limit (950 m) at the maximum
  roll angle.  Pitch and length control are bypassed.
* **One-stroke pitch control.**  Once ``E_phi < E_b``, a pitch libration is
  removed by one length change started just before the pitch angle crosses
  zero, at ``theta_start = 0.222 (theta_dot / omega)^(3/2)`` (Eq. 13), of the
  size that conserves the pitch angular momentum (Eq. 6; Eq. 7 is its
  linearization ``2 omega dL = L theta_dot``).  A retraction that would raise
  the roll rate (``L^2 phi_dot`` conserved) past the desired maximum
  ``2 omega phi_m`` is not started; pitch control is then delayed half a pitch
  cycle, where the same libration calls for a deployment instead.
* **Final length control** in two equal steps half a pitch period apart: the
  first is commanded here, the second is done by the pitch control, which is
  bypassed while ``theta * theta_dot > 0`` (the pitch motion the first step
  creates).  Length control is locked out while pitch control acts, and a
  length retraction is inhibited while it would raise the roll rate past the
  desired maximum.
* **Tension-safe profiles.**  A deployment starts from rest at the commanded
  acceleration ``Lddot = (1.5 omega)^2 L`` (the reading of the missing Eq. 8:
  the normalized action ``(1.5 omega)^2 / (c omega^2)``, 1.0 for c = 2.25),
  i.e. the exact profile ``L = L0 cosh(1.5 omega t)``,
  ``Ldot = 1.5 omega sqrt(L^2 - L0^2)`` (not the series of Eq. 9), and is
  nulled fast at the end by the reel brake.  A retraction is its time
  reverse: the retraction rate is brought up fast (at up to the brake limit,
  it cannot jump) onto the curve ``Ldot = -1.5 omega sqrt(L^2 - L_f^2)`` and
  then slowed by the bounded acceleration ``(1.5 omega)^2 L`` so that it
  arrives at ``L_f`` at rest (the exact form of Eqs. 10-11).

Sampling.  The note's event thresholds (``|phi| < 0.001 rad``,
``|phi_dot| < 0.001 omega``) assume near-continuous sampling.  At roll
amplitude A they hold for ``+-0.001 / (2 omega A)`` s around the vertical and
``+-0.001 / (4 omega A)`` s around the extreme: +-2.6 s and +-1.3 s at 0.2 rad,
so with the environment's 10-s control interval (``phi`` moves about 0.004 rad
per step near the vertical) they are stepped over in most samples at large
amplitude, and a missed event breaks the deploy/retract alternation (measured
by ``tether-rl reproduce``: with the thresholds alone at 10 s, 12 of 17 runs
of the note's cases end slack).  With ``robust_events=True`` (default) an event is also taken
(a) at the sample nearest to it, when the linear prediction puts the zero of
``phi`` (or of ``phi_dot``, with ``phi_ddot`` from Eq. 5) less than half an
interval ahead, and (b) late, when ``phi`` (or ``phi_dot``) has changed sign
since the previous sample without an event.  Events alternate (vertical,
extreme, vertical, ...), so one crossing never fires twice.  At a 1-s
interval the note's thresholds themselves catch nearly every event.  The
pitch start is handled the same way: the stroke starts at the sample nearest
to ``|theta| = theta_start``.

Stroke timing under the zero-order hold.  The action is held for the whole
control interval ``h``, so the end of a deployment is planned: the brake phase
is ``m`` whole intervals of constant deceleration ``D = v / (m h) <= B``, and
the interval before it (the "approach") uses the one constant acceleration
that puts the state exactly on that landing, ``d = v m h / 2``.  A
deployment therefore ends at its target with ``Ldot = 0`` (to round-off) at
any control interval.  The retraction's ramp lands on the cosh curve at an
interval boundary in the same way, and its last interval uses the fraction
of ``(1.5 omega)^2 L`` that brings ``Ldot`` to zero.

Between manoeuvres any residual length rate is nulled (brake, or a fraction of
the commanded acceleration); a stroke found at rest well short of its target
(an action that was not applied) starts over.

Stretch limits (the elastic tether).  On ``TetherParams(tether_model="elastic")`` the
note's law goes slack at its first stroke (Harman's finding: its reel steps, up to the 0.1 m/s^2
brake, swing the tension by (1 + rho) times the step).  There ``YoYoPolicy(env)`` plans its strokes
and governs every command under the limits of the 1-D stretch model (:mod:`baselines.limited_strokes`:
each rise of the reel acceleration capped so that the swing, with the ringing left by earlier
changes, stays above a tenth of the static tension; strokes that accelerate while a governed slowing
can still land, then land at rest on the target); the events, targets and manoeuvres are the note's.
``YoYoPolicy(env, stretch_limits=False)`` is the note's law unchanged; ``stretch_limits=True`` applies
the limits on the rigid tether too.  The limits' memory (the reel's acceleration and the ringing its
changes left) can follow a reel that something else drives (:meth:`YoYoPolicy.applied`) and survive a
fresh start of the law's strokes (:meth:`YoYoPolicy.take_over`): the hybrid hands the law a moving reel.

The policy sees only the observation (converted with
:func:`tether_env.observation_to_state`) and the environment's
:class:`~tether_env.TetherParams`; it acts only through the normalized action.
Its mode is kept per episode, for one env or for every sub-env of a vector env
(arrays of shape ``(N,)``); the law itself is a numba kernel over the batch.
"""

from __future__ import annotations

from dataclasses import asdict, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from baselines.law_params import YoYoParams, stroke_params
from baselines.law_params import law_params as compile_law
from baselines.policy import BatchedPolicy
from baselines.strokes import stroke_batch
from baselines.yoyo_kernel import (
    EVENT_EXTREME,
    EVENT_NONE,
    EVENT_VERTICAL,
    F_TARGET,
    I_EVENT,
    I_EVSRC,
    I_LSTAGE,
    I_STROKE,
    SOURCE_LATE,
    SOURCE_NONE,
    SOURCE_PREDICTED,
    SOURCE_THRESHOLD,
    STROKE_LENGTH,
    STROKE_NAMES,
    STROKE_NONE,
    STROKE_PITCH,
    STROKE_ROLL,
    new_memory,
    record_commands,
    reel_memory,
    yoyo_batch,
)
from tether_env import observation_to_state


class YoYoPolicy(BatchedPolicy):
    """The note's yo-yo law (see the module docstring) for a single env or a vector env.

    ``YoYoPolicy(env, **law_params)`` or ``YoYoPolicy(env, params=YoYoParams(...))``;
    ``env`` is a ``TetherLibration-v0`` env (wrapped or not), its vector env, or a
    :class:`~tether_env.TetherParams`.  Keyword arguments override fields of
    :class:`YoYoParams` (``stretch_limits=False``: the note's law on an elastic tether too).
    """

    def __init__(self, env: Any, params: YoYoParams | None = None, **law_params: Any) -> None:
        super().__init__(env)
        base = params if params is not None else YoYoParams()
        unknown = set(law_params) - {f.name for f in fields(YoYoParams)}
        if unknown:
            raise ValueError(f"unknown yo-yo parameters {sorted(unknown)}; see YoYoParams")
        self.params = replace(base, **law_params) if law_params else base
        self.kernel_params = compile_law(self.params, self.env_params)
        """The law's compiled parameters (:class:`~baselines.law_params.LawParams`)."""
        self.deploy_action = self.kernel_params.stroke.deploy_action
        """The normalized action of the commanded deployment acceleration (f omega)^2 L."""
        self._fmem, self._imem = new_memory(0)

    def _allocate(self, n: int) -> None:
        self._fmem, self._imem = new_memory(n)

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        if mask is None:
            self._fmem[:] = 0.0
            self._imem[:] = 0
            return
        m = np.asarray(mask, dtype=np.bool_).reshape(-1)
        if m.shape != (self.num_envs,):
            raise ValueError(f"mask must have {self.num_envs} entries, got shape {np.shape(mask)}")
        self._fmem[m] = 0.0
        self._imem[m] = 0

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        state = np.stack(observation_to_state(obs, self.env_params), axis=1)
        yoyo_batch(state, self._fmem, self._imem, self._out, self.kernel_params)

    # -- when something else drives the reel (the hybrid's hand-over) -------------------------

    def applied(self, observation: npt.ArrayLike, actions: npt.ArrayLike) -> None:
        """Tell the law the actions (normalized, ``(N, 1)``) actually applied after its last
        :meth:`predict` from ``observation``, where they differ from its own (a cap, another
        controller's).  Its stretch limits then follow the reel actually driven: under a slew limit the
        reel's acceleration is modelled from the commands.  Without the limits this does nothing."""
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, 6)
        act = np.asarray(actions, dtype=np.float64).reshape(-1)
        if obs.shape[0] != self.num_envs or act.shape != (self.num_envs,):
            raise ValueError(f"applied needs {self.num_envs} observations and actions, got {obs.shape}, {act.shape}")
        state = np.stack(observation_to_state(obs, self.env_params), axis=1)
        record_commands(state, act, self._fmem, self.kernel_params)

    def take_over(self, mask: npt.ArrayLike) -> None:
        """Start the law afresh on the envs where ``mask`` is True, as :meth:`reset` does, but keeping the
        stretch limits' memory of the reel: the law takes over a reel that may be accelerating, with the
        axial ringing its earlier changes left (run the law's :meth:`predict` and :meth:`applied` on every
        step before, so that the memory followed the reel).  A new number of envs starts fresh."""
        m = np.asarray(mask, dtype=np.bool_).reshape(-1)
        self._ensure(m.shape[0])  # a law new to these envs has no memory of their reel to keep
        self._fmem[m], self._imem[m] = reel_memory(self._fmem[m], self._imem[m])

    def reel_memory(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """Per env, the memory a law taking over now would start with (``(fmem, imem)`` copies, see
        :meth:`take_over`): for running the law elsewhere from here (the hybrid's simulated finish)."""
        return reel_memory(self._fmem, self._imem)

    # -- read-only views of the mode, for plots and analysis ---------------------------------

    @property
    def stroke_kind(self) -> npt.NDArray[np.int64]:
        """Per env: the manoeuvre in progress (STROKE_NONE, _ROLL, _PITCH, _LENGTH)."""
        return self._imem[:, I_STROKE].copy()

    @property
    def stroke_target(self) -> npt.NDArray[np.float64]:
        """Per env: target length of the manoeuvre in progress (m; meaningless without one)."""
        return self._fmem[:, F_TARGET].copy()

    @property
    def last_roll_event(self) -> npt.NDArray[np.int64]:
        """Per env: the roll event taken at the last call (EVENT_NONE, _VERTICAL, _EXTREME)."""
        return self._imem[:, I_EVENT].copy()

    @property
    def last_event_source(self) -> npt.NDArray[np.int64]:
        """Per env: how the last call's roll event was detected (SOURCE_THRESHOLD, _PREDICTED, _LATE)."""
        return self._imem[:, I_EVSRC].copy()

    @property
    def length_stage(self) -> npt.NDArray[np.int64]:
        """Per env: 1 between the first length step and the pitch stroke that completes it."""
        return self._imem[:, I_LSTAGE].copy()

    def describe(self) -> dict[str, Any]:
        """The law's parameters and the environment constants it uses (for records)."""
        e = self.env_params
        return {
            **asdict(self.params),
            "deploy_action": self.deploy_action,
            "stretch_limits_applied": bool(self.kernel_params.reel.enabled),
            "orbit_rate": e.orbit_rate,
            "control_interval": e.control_interval,
            "brake_accel_limit": e.brake_accel_limit,
            "deploy_accel_coeff": e.deploy_accel_coeff,
        }


class LengthStrokePolicy(BatchedPolicy):
    """One tension-safe length stroke per env to ``target`` (m), with the yo-yo law's profiles.

    Used to time the note's "100 m in about 250 s"; the stroke then holds still.
    """

    def __init__(self, env: Any, target: float | npt.ArrayLike, deploy_rate_factor: float = 1.5) -> None:
        super().__init__(env)
        e = self.env_params
        self.target = np.asarray(target, dtype=np.float64)
        self.deploy_action = float(min(1.0, (deploy_rate_factor * e.orbit_rate) ** 2 / e.deploy_accel_gain))
        self._stroke = stroke_params(e, self.deploy_action)
        self._imem = np.zeros((0, 3), dtype=np.int64)

    def _allocate(self, n: int) -> None:
        self._imem = np.zeros((n, 3), dtype=np.int64)

    def reset(self, mask: npt.ArrayLike | None = None) -> None:
        if mask is None:
            self._imem[:] = 0
        else:
            self._imem[np.asarray(mask, dtype=np.bool_).reshape(-1)] = 0

    @property
    def done(self) -> npt.NDArray[np.bool_]:
        """Per env: the stroke has ended."""
        return self._imem[:, 2] != 0

    def _act(self, obs: npt.NDArray[np.float32]) -> None:
        s = observation_to_state(obs, self.env_params)
        target = np.ascontiguousarray(np.broadcast_to(self.target, (obs.shape[0],)), dtype=np.float64)
        stroke_batch(
            np.ascontiguousarray(s.length), np.ascontiguousarray(s.length_dot), target, self._imem, self._out,
            self._stroke,
        )  # fmt: skip


__all__ = [
    "EVENT_EXTREME",
    "EVENT_NONE",
    "EVENT_VERTICAL",
    "SOURCE_LATE",
    "SOURCE_NONE",
    "SOURCE_PREDICTED",
    "SOURCE_THRESHOLD",
    "STROKE_LENGTH",
    "STROKE_NAMES",
    "STROKE_NONE",
    "STROKE_PITCH",
    "STROKE_ROLL",
    "LengthStrokePolicy",
    "YoYoParams",
    "YoYoPolicy",
]
