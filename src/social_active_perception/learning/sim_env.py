"""The "sim env" layer of openai_ros (thesis 3.1.5, Fig 3.6; there ``RobotGazeboEnv``).

openai_ros splits a training environment in three classes: the *Gazebo env* connects to the
simulator (reset, pause/unpause, step), the *robot env* knows the robot's sensors and actuators,
the *task env* defines actions, observations, reward and done. Here the same layering on the
gymnasium API (``reset(seed=...) -> (obs, info)``, ``step(a) -> (obs, reward, terminated,
truncated, info)``):

* :class:`SimEnv` (this module) - the gymnasium ``Env`` skeleton and the connection to a
  simulator through a :class:`SimBackend`. ``reset`` / ``step`` call the hooks of the subclasses
  like openai_ros does (``_set_init_pose``, ``_init_env_variables``, ``_set_action``,
  ``_get_obs``, ``_is_done``, ``_compute_reward``).
* ``robot_env.TiagoRobotEnv`` - scan, odometry, velocity commands (TIAGo limits), collision check.
* ``task_env.SocialActivePerceptionEnv`` - Table 5.4 state, four moves, Eq 5.20 + navigation
  reward, done conditions of 5.8.1.

Two back-ends with the same interface:

* :class:`InProcessBackend` steps the simulator core (:class:`sim.simulator.Simulator`) directly,
  as fast as the CPU allows (what training uses);
* ``social_active_perception.ros.learning_backend.RosBackend`` talks to ``stage_sim_node`` (or a real robot) through ``scan_raw``,
  ``mobile_base_controller/odom``, ``mobile_base_controller/cmd_vel`` and the node's ``~reset``,
  ``~pause``, ``~step``, ``~teleport`` services (lock-step: paused, stepped by the env).

Frames: robot and laser poses in ``map``, scans in ``base_laser_link``.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np

from social_active_perception.sim.simulator import SimConfig, Simulator


class SimBackend:
    """What the envs need from a simulator (or robot). All poses ``[x, y, yaw]`` in ``map``."""

    name = "base"
    laser_config: Any = None

    def reset(self, seed: Optional[int]) -> None:
        raise NotImplementedError

    def teleport(self, x: float, y: float, yaw: float) -> bool:
        """Place the robot (False if the back-end cannot)."""
        return False

    def advance(self, duration: float, v: float, w: float) -> bool:
        """Command ``(v, w)`` (base_footprint) for ``duration`` s of sim time; True if it collided."""
        raise NotImplementedError

    def scan(self) -> np.ndarray:
        """Latest ranges (n_beams,) in ``base_laser_link``."""
        raise NotImplementedError

    def robot_pose(self) -> np.ndarray:
        raise NotImplementedError

    def laser_pose(self) -> np.ndarray:
        raise NotImplementedError

    def odometry(self) -> Tuple[float, float, float, float, float]:
        """(x, y, yaw) in ``odom``, (v, w) measured."""
        raise NotImplementedError

    def people_truth(self) -> Optional[np.ndarray]:
        """Ground-truth people positions (N, 2) in ``map`` for scoring, None when unknown."""
        return None

    def sample_start(self, rng: np.random.Generator) -> Optional[np.ndarray]:
        """A random free start pose, None when the back-end has no map to sample from."""
        return None

    def time(self) -> float:
        raise NotImplementedError

    def close(self) -> None:
        pass


class InProcessBackend(SimBackend):
    """The simulator core in this process. ``physics_dt`` (default: the sim config's 0.05 s) is
    the integration step; an env step of ``duration`` s is ``round(duration / physics_dt)`` steps."""

    name = "inprocess"

    def __init__(self, world: str, config: Optional[SimConfig] = None, physics_dt: Optional[float] = None,
                 start_clearance: float = 0.8, people_clearance: float = 1.2) -> None:
        self.sim = Simulator.from_world(world, config, seed=0)
        self.laser_config = self.sim.laser.config
        self.physics_dt = float(physics_dt or self.sim.config.dt)
        if not self.physics_dt > 0:
            raise ValueError("physics_dt must be > 0")
        self.start_clearance = float(start_clearance)
        self.people_clearance = float(people_clearance)

    def reset(self, seed: Optional[int]) -> None:
        self.sim.reset(0 if seed is None else int(seed))

    def teleport(self, x: float, y: float, yaw: float) -> bool:
        self.sim.teleport(x, y, yaw)
        return True

    def advance(self, duration: float, v: float, w: float) -> bool:
        n = max(1, int(round(duration / self.physics_dt)))
        collided = False
        for _ in range(n):
            collided |= self.sim.step(self.physics_dt, v, w)
        return bool(collided)

    def scan(self) -> np.ndarray:
        return self.sim.scan()

    def robot_pose(self) -> np.ndarray:
        return self.sim.robot_pose

    def laser_pose(self) -> np.ndarray:
        return self.sim.laser_pose()

    def odometry(self):
        o = self.sim.odometry()
        return o.x, o.y, o.yaw, o.v, o.w

    def people_truth(self) -> Optional[np.ndarray]:
        return self.sim.people().positions

    def time(self) -> float:
        return float(self.sim.time)

    def sample_start(self, rng: np.random.Generator, tries: int = 50) -> Optional[np.ndarray]:
        """Uniform in the world bounds, >= ``start_clearance`` from walls/obstacles and
        ``people_clearance`` from every person (rejection sampling, 64 candidates per try)."""
        w = self.sim.world
        xmin, ymin, xmax, ymax = w.bounds
        people = self.sim.people().positions
        for _ in range(tries):
            cand = np.c_[rng.uniform(xmin, xmax, 64), rng.uniform(ymin, ymax, 64)]
            ok = w.clearance(cand) >= self.start_clearance
            if people.shape[0]:
                d = np.hypot(cand[:, None, 0] - people[None, :, 0], cand[:, None, 1] - people[None, :, 1])
                ok &= d.min(axis=1) >= self.people_clearance
            if ok.any():
                p = cand[int(np.argmax(ok))]
                return np.array([p[0], p[1], rng.uniform(-math.pi, math.pi)])
        return None


class SimEnv(gym.Env):
    """openai_ros' ``RobotGazeboEnv`` on gymnasium: reset/step skeleton over a :class:`SimBackend`.

    Subclasses implement the hooks; ``step`` = ``_set_action`` -> ``_get_obs`` -> ``_is_done`` ->
    ``_compute_reward``, ``reset`` = backend reset (seeded) -> ``_set_init_pose`` ->
    ``_init_env_variables`` -> ``_get_obs``.
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, backend: SimBackend) -> None:
        super().__init__()
        self.backend = backend
        self.episode_seed: Optional[int] = None

    # gymnasium API ------------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        # one integer per episode from the env's generator: reproducible after reset(seed=s)
        self.episode_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self.backend.reset(self.episode_seed)
        self._set_init_pose(options or {})
        self._init_env_variables()
        obs = self._get_obs()
        return obs, self._reset_info()

    def step(self, action):
        self._set_action(action)
        return self._finish_step()

    def _finish_step(self):
        obs = self._get_obs()
        terminated, truncated = self._is_done(obs)
        reward = self._compute_reward(obs, terminated)
        return obs, reward, terminated, truncated, self._step_info()

    def close(self) -> None:
        self.backend.close()

    # hooks (openai_ros names) -------------------------------------------------------------
    def _set_init_pose(self, options: Dict[str, Any]) -> None:
        raise NotImplementedError

    def _init_env_variables(self) -> None:
        raise NotImplementedError

    def _set_action(self, action) -> None:
        raise NotImplementedError

    def _get_obs(self) -> np.ndarray:
        raise NotImplementedError

    def _is_done(self, obs) -> Tuple[bool, bool]:
        raise NotImplementedError

    def _compute_reward(self, obs, done: bool) -> float:
        raise NotImplementedError

    def _reset_info(self) -> Dict[str, Any]:
        return {}

    def _step_info(self) -> Dict[str, Any]:
        return {}
