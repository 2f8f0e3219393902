"""Null-space posture for OSC_POSE: an arm configuration that reaches the current waypoint's pose.

robosuite's OSC pulls its null space towards the configuration at reset. Far from it (a tilted goal
low in the box) that pull holds a joint on its limit and stalls the arm; the configuration that
reaches the goal inside the limits can be a different one (docs/experiments.md, the servo-failure analysis).
:class:`PostureSolver` finds that configuration by damped least squares, so the environment can hand
it to OSC as its null-space target when a waypoint becomes current.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .. import geometry as geo

__all__ = ["PostureSolver"]

_UNLIMITED_SPAN = np.pi
"""Random restarts of a joint without limits are drawn in [-pi, pi]."""


class PostureSolver:
    """Arm configurations inside the joint limits that put a site at a world-frame pose.

    Damped least squares from the current configuration and from ``restarts`` fixed random ones (drawn
    once from a fixed seed: the solver is a deterministic function of its inputs); joints clipped to
    their limits after every step; self-collisions not checked.
    """

    def __init__(self, model: mujoco.MjModel, site_id: int, joint_ids: np.ndarray, qpos_idx: np.ndarray,
                 dof_idx: np.ndarray, *, restarts: int = 19, iterations: int = 300, tolerance: float = 1e-3,
                 damping: float = 1e-4) -> None:
        self.model = model
        self.site_id = int(site_id)
        self.qpos_idx = np.asarray(qpos_idx, dtype=int)
        self.dof_idx = np.asarray(dof_idx, dtype=int)
        limited = model.jnt_limited[np.asarray(joint_ids, dtype=int)].astype(bool)
        rng = model.jnt_range[np.asarray(joint_ids, dtype=int)]
        self.lower = np.where(limited, rng[:, 0], -np.inf)
        self.upper = np.where(limited, rng[:, 1], np.inf)
        self.iterations = int(iterations)
        self.tolerance = float(tolerance)
        self.damping = float(damping)
        lo = np.where(limited, rng[:, 0], -_UNLIMITED_SPAN)
        hi = np.where(limited, rng[:, 1], _UNLIMITED_SPAN)
        self.restarts = np.random.default_rng(0).uniform(lo, hi, size=(int(restarts), len(self.qpos_idx)))
        self._data = mujoco.MjData(model)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def site_pose(self, qpos: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation matrix of the site with the arm at ``q`` (the rest from ``qpos``)."""
        d = self._data
        d.qpos[:] = qpos
        d.qpos[self.qpos_idx] = q
        mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self.site_id].copy(), d.site_xmat[self.site_id].reshape(3, 3).copy()

    def solve(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray,
              world_R: np.ndarray) -> np.ndarray | None:
        """One solution from ``q_start`` (the arm's joints; the rest of the state from ``qpos``), or None."""
        d, m = self._data, self.model
        d.qpos[:] = qpos
        d.qpos[self.qpos_idx] = np.clip(q_start, self.lower, self.upper)
        eye = np.eye(6)
        for _ in range(self.iterations):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            R = d.site_xmat[self.site_id].reshape(3, 3)
            e = np.concatenate([world_pos - d.site_xpos[self.site_id], geo.axis_angle(world_R @ R.T)])
            if np.linalg.norm(e[:3]) < self.tolerance and np.linalg.norm(e[3:]) < self.tolerance:
                return d.qpos[self.qpos_idx].copy()
            mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self.site_id)
            J = np.vstack([self._jacp[:, self.dof_idx], self._jacr[:, self.dof_idx]])
            step = J.T @ np.linalg.solve(J @ J.T + self.damping * eye, e)
            d.qpos[self.qpos_idx] = np.clip(d.qpos[self.qpos_idx] + 0.5 * step, self.lower, self.upper)
        return None

    def solutions(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray,
                  world_R: np.ndarray) -> list[np.ndarray]:
        """Every solution found from ``q_start`` and from each restart (duplicates kept)."""
        found = []
        for start in (q_start, *self.restarts):
            q = self.solve(qpos, start, world_pos, world_R)
            if q is not None:
                found.append(q)
        return found

    def nearest(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray,
                world_R: np.ndarray) -> np.ndarray | None:
        """The solution nearest ``q_start`` in joint space (Euclidean), or None when none is found."""
        found = self.solutions(qpos, q_start, world_pos, world_R)
        if not found:
            return None
        return min(found, key=lambda q: float(np.linalg.norm(q - q_start)))
