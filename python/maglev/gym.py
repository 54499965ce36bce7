"""A Gymnasium environment: levitate the vehicle of a scenario by its coil voltages.

Needs ``gymnasium`` (``pip install maglev[gym]``); the rest of the package does not.

The environment is the scenario's open-loop plant (the vehicle, its magnets and stops, from
the scenario's start; no controller, no drive and no timeline): every step holds the action's
voltages on the coils for one controller sample of the scenario
(``controller.sample_frequency``) and integrates the plant over it. A load is carried from the
start of every episode if one is given (``load=``, a dict as a state file's: ``mass`` [kg],
``position`` [m] and ``inertia`` [kg m^2] about its own mass centre, body axes), or for one
episode by ``reset(options={"load": ...})`` (``None``: the empty vehicle): a designed
controller must take it up with its integrator, a learned one must too.

- **Action**: one coil voltage per head [V], within the amplifier's limit
  (``controller.voltage_limit``): ``Box(-U, U, (heads,))``. Voltages beyond it are clipped.
- **Observation**: the air gaps [m] as the gap sensors see them, their rates [m/s] and the
  coil currents [A], head by head: ``Box(-inf, inf, (3 heads,))`` as
  ``[gaps..., rates..., currents...]``. The scenario's sensor noise
  (``controller.gap_noise_rms``, ``current_noise_rms``) is added from the environment's
  random generator, so a run is the same under the same seed.
- **Reward** per step: ``-mean(((gap - w) / 1 mm)^2) - 0.01 mean((u / U)^2)`` with w the set
  point (``controller.set_point``): the squared distance from the set point in millimetres,
  and a little for the voltage spent.
- **Termination**: a magnet touches the rail's upper stop (its gap at or below
  ``stops.upper_gap``), or the plant cannot go on (the state diverged, a magnet left its
  model), each with a reward of -100. **Truncation**: at ``episode_time``. A step after
  either is refused until the next ``reset``.

:func:`state_controller` makes the policy of the designed state controller (Fig. 7, without
the sampling delay): a baseline, and the test that the environment levitates.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, Optional, Tuple, Union

import gymnasium
import numpy as np
from gymnasium import spaces

from . import Scenario, SimulationError, _input_error, _native, _scenario, design


class LevitationEnv(gymnasium.Env):
    """The levitation of one scenario (module documentation)."""

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scenario: Union[Scenario, str, Dict[str, Any]],
        *,
        episode_time: float = 2.0,
        load: Optional[Dict[str, Any]] = None,
    ) -> None:
        super().__init__()
        self.scenario = _scenario(scenario)
        if not episode_time > 0:
            raise _input_error("episode_time", "", f"{episode_time} is not a duration (> 0) [s]")
        self.episode_time = float(episode_time)
        self.design = design(self.scenario)
        controller = self.design.controller
        self.set_point: float = controller["set_point"]
        self.voltage_limit: float = controller["voltage_limit"]
        self.dt: float = 1.0 / controller["sample_frequency"]
        self.gap_noise: float = controller["gap_noise_rms"]
        self.current_noise: float = controller["current_noise_rms"]
        self.upper_gap: float = self.scenario.get("/stops/upper_gap", 0.0015)
        self._plant = _native.Plant(self.scenario._native)
        self.load = load
        self._plant.set_load(load)  # checked now, not at the first reset
        self.heads = list(self._plant.head_names)
        n = len(self.heads)
        self.action_space = spaces.Box(-self.voltage_limit, self.voltage_limit, (n,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (3 * n,), np.float64)
        self._ended = True

    @property
    def time(self) -> float:
        """The plant's time since the reset [s]."""
        return self._plant.time

    @property
    def turns(self) -> float:
        """Turns of a coil (current linkage = turns x current)."""
        return self._plant.turns

    def _observe(self) -> np.ndarray:
        gaps, rates, currents = self._plant.observe()
        self._true_gaps = gaps
        n = len(self.heads)
        if self.gap_noise > 0:
            gaps = gaps + self.np_random.normal(0.0, self.gap_noise, n)
        if self.current_noise > 0:
            currents = currents + self.np_random.normal(0.0, self.current_noise, n)
        return np.concatenate([gaps, rates, currents])

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"load"}
        if unknown:
            raise ValueError(f"reset options: unknown {sorted(unknown)}; the option is 'load'")
        self._plant.set_load(options.get("load", self.load))
        self._plant.reset()
        self._ended = False
        return self._observe(), {"time": 0.0}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        if self._ended:
            raise RuntimeError("the episode has ended (or not begun): call reset() first")
        voltages = np.asarray(action, dtype=np.float64)
        if voltages.shape != self.action_space.shape:
            raise ValueError(
                f"action: expected shape {self.action_space.shape} (a voltage per head: "
                f"{', '.join(self.heads)}), got {voltages.shape}"
            )
        if not np.all(np.isfinite(voltages)):
            raise ValueError(f"action: {voltages} holds a value that is not a finite voltage")
        voltages = np.clip(voltages, -self.voltage_limit, self.voltage_limit)
        self._plant.set_voltages(np.ascontiguousarray(voltages))
        try:
            self._plant.advance(self.dt)
        except SimulationError as e:
            self._ended = True
            observation = np.zeros(self.observation_space.shape)
            return observation, -100.0, True, False, {"time": self.time, "failure": str(e)}
        observation = self._observe()
        gaps = observation[: len(self.heads)]
        error = (gaps - self.set_point) / 1e-3
        reward = -float(np.mean(error**2)) - 0.01 * float(np.mean((voltages / self.voltage_limit) ** 2))
        info: Dict[str, Any] = {"time": self.time}
        # The true gaps, not the noisy ones: a magnet touches the stop or it does not.
        terminated = bool(np.any(self._true_gaps <= self.upper_gap))
        if terminated:
            reward = -100.0
            info["failure"] = "a magnet touched the upper stop"
        truncated = self.time >= self.episode_time - 0.5 * self.dt
        self._ended = terminated or truncated
        return observation, reward, terminated, truncated, info


def state_controller(env: LevitationEnv) -> Callable[[np.ndarray], np.ndarray]:
    """The designed state controller of every head as a policy: u = u_ff + k_w w_f - k_s .
    [gap, gap rate, current linkage] + k_r x_I, with T_i x_I' = w_f - gap and the set point
    filtered by the design's P-T1 (``controller.filter_time``) from the first gap it sees;
    the gains are ``maglev.design``'s. It keeps its integrators and filters between calls:
    make a new one for every episode."""
    gains = env.design.gains
    k_s = np.array(gains["k_s"])
    k_r, k_w = gains["k_r"], gains["k_w"]
    u_ff, integral_time = gains["feed_forward"], gains["integral_time"]
    filter_time = env.design.controller["filter_time"]
    n = len(env.heads)
    state: Dict[str, Any] = {"filtered": None, "integral": np.zeros(n)}

    def policy(observation: np.ndarray) -> np.ndarray:
        gaps, rates, currents = observation[:n], observation[n : 2 * n], observation[2 * n :]
        if state["filtered"] is None:
            state["filtered"] = gaps.copy()
        w_f = state["filtered"]
        w_f += (env.set_point - w_f) * (env.dt / max(filter_time, env.dt))
        state["integral"] += (w_f - gaps) * env.dt / integral_time
        linkage = currents * env.turns
        u = u_ff + k_w * w_f - k_s[0] * gaps - k_s[1] * rates - k_s[2] * linkage
        u = u + k_r * state["integral"]
        return np.clip(u, -env.voltage_limit, env.voltage_limit)

    return policy
