"""Null-space posture for OSC_POSE: an arm configuration that reaches the current waypoint's pose.

robosuite's OSC pulls its null space towards the configuration at reset. Far from it (a tilted goal
low in the box) that pull holds a joint on its limit and stalls the arm; the configuration that
reaches the goal inside the limits can be a different one (docs/experiments.md, the servo-failure analysis).
:class:`PostureSolver` finds that configuration by damped least squares, so the environment can hand
it to OSC as its null-space target when a waypoint becomes current.

The iteration runs in a numba kernel (:mod:`.posture_kernel`) over the site's chain of hinge joints,
read from the MuJoCo model, every start in one call; ``backend='reference'`` runs the same iteration
with MuJoCo's own kinematics and Jacobian (``mj_kinematics``, ``mj_jacSite``) in Python, about a
hundred times slower, and is what the kernel is tested against. An IK library was not used: ``mink``,
made for MuJoCo, needs mujoco >= 3.10 in its current releases, and the project pins mujoco < 3.4.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .. import geometry as geo
from ..errors import ConfigError
from .posture_kernel import Chain, chain_of, fold_chain, solve_starts

__all__ = ["BACKENDS", "PostureSolver"]

BACKENDS = ("auto", "kernel", "reference")
"""``PostureSolver(backend=...)``: ``'kernel'`` (numba), ``'reference'`` (MuJoCo in Python) or ``'auto'``
(the kernel where the site's chain is one it handles: hinge arm joints below any other joint)."""

_UNLIMITED_SPAN = np.pi
"""Random restarts of a joint without limits are drawn in [-pi, pi]."""


class PostureSolver:
    """Arm configurations inside the joint limits that put a site at a world-frame pose.

    Damped least squares from the current configuration and from ``restarts`` random ones (by default
    drawn once from a fixed seed, so the solver is a deterministic function of its inputs; a caller
    may pass its own, see :meth:`draw_restarts`); joints clipped to their limits after every step;
    self-collisions not checked. A start stops after ``iterations`` steps, when both errors are below
    ``tolerance`` (m and rad), or, unconverged, when no joint moves by more than ``stall`` (rad) in a
    step: the step is then blocked by the limits or the residual is out of the Jacobian's range, a
    stationary point it does not leave (while unconverged, a free step is about half the error, above
    ``tolerance / 2``); ``stall=0``: only an exact fixed point, None: never. ``damping``: the damping of
    the least-squares step.
    ``backend``: one of :data:`BACKENDS` (``'auto'``: the kernel where it applies); :attr:`backend`
    is the one in use, :attr:`last_steps` the steps each start took in the kernel's last call.
    """

    def __init__(self, model: mujoco.MjModel, site_id: int, joint_ids: np.ndarray, qpos_idx: np.ndarray,
                 dof_idx: np.ndarray, *, restarts: int = 19, iterations: int = 300, tolerance: float = 1e-3,
                 damping: float = 1e-4, stall: float | None = 1e-10, backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ConfigError(f"backend: {backend!r} is not one of {', '.join(BACKENDS)}")
        self.model = model
        self.site_id = int(site_id)
        self.joint_ids = joint_ids = np.asarray(joint_ids, dtype=int)
        self.qpos_idx = np.asarray(qpos_idx, dtype=int)
        self.dof_idx = np.asarray(dof_idx, dtype=int)
        limited = model.jnt_limited[joint_ids].astype(bool)
        rng = model.jnt_range[joint_ids]
        self.lower = np.where(limited, rng[:, 0], -np.inf)
        self.upper = np.where(limited, rng[:, 1], np.inf)
        self.iterations = int(iterations)
        self.tolerance = float(tolerance)
        self.damping = float(damping)
        self.stall = None if stall is None else float(stall)
        self._restart_low = np.where(limited, rng[:, 0], -_UNLIMITED_SPAN)
        self._restart_high = np.where(limited, rng[:, 1], _UNLIMITED_SPAN)
        self.restarts = self.draw_restarts(np.random.default_rng(0), int(restarts))
        self._data = mujoco.MjData(model)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._chain: Chain | None = None if backend == "reference" else chain_of(model, self.site_id, joint_ids)
        if backend == "kernel" and self._chain is None:
            raise ConfigError("backend: 'kernel' needs the site's arm joints to be hinges below any other joint; "
                              "use 'reference' or 'auto'")
        self.backend = "kernel" if self._chain is not None else "reference"
        self.last_steps: np.ndarray | None = None

    def draw_restarts(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """``n`` (default: as many as :attr:`restarts`) random configurations, uniform inside the joint limits
        (in [-pi, pi] for a joint without), drawn from ``rng``."""
        n = len(self.restarts) if n is None else int(n)
        return rng.uniform(self._restart_low, self._restart_high, size=(n, len(self.qpos_idx)))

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
        found = self._run(qpos, np.asarray(q_start, dtype=float)[None], world_pos, world_R, first_only=True)
        return found[0] if found else None

    def first(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray, world_R: np.ndarray,
              restarts: np.ndarray | None = None) -> np.ndarray | None:
        """The first solution from ``q_start``, then from each restart in turn (``restarts``: these
        instead of :attr:`restarts`), or None."""
        found = self._run(qpos, self._starts(q_start, restarts), world_pos, world_R, first_only=True)
        return found[0] if found else None

    def solutions(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray,
                  world_R: np.ndarray, restarts: np.ndarray | None = None) -> list[np.ndarray]:
        """Every solution found from ``q_start`` and from each restart (duplicates kept; ``restarts``:
        these instead of :attr:`restarts`)."""
        return self._run(qpos, self._starts(q_start, restarts), world_pos, world_R, first_only=False)

    def nearest(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray,
                world_R: np.ndarray, restarts: np.ndarray | None = None) -> np.ndarray | None:
        """The solution nearest ``q_start`` in joint space (Euclidean; the first of equals), or None when
        none is found (``restarts``: these instead of :attr:`restarts`)."""
        found = self.solutions(qpos, q_start, world_pos, world_R, restarts)
        if not found:
            return None
        return min(found, key=lambda q: float(np.linalg.norm(q - q_start)))

    # -- the iteration --------------------------------------------------------------------------
    def _stall(self) -> float:
        """The kernel's ``stall`` (negative: never)."""
        return -1.0 if self.stall is None else self.stall

    def _starts(self, q_start: np.ndarray, restarts: np.ndarray | None) -> np.ndarray:
        restarts = self.restarts if restarts is None else np.asarray(restarts, dtype=float)
        return np.vstack([np.asarray(q_start, dtype=float)[None], restarts.reshape(-1, len(self.qpos_idx))])

    def _run(self, qpos: np.ndarray, starts: np.ndarray, world_pos: np.ndarray, world_R: np.ndarray,
             first_only: bool) -> list[np.ndarray]:
        """The solutions from ``starts`` in their order (``first_only``: the first one at most)."""
        world_pos = np.ascontiguousarray(world_pos, dtype=float)
        world_R = np.ascontiguousarray(world_R, dtype=float)
        if self._chain is None:
            found = []
            for start in starts:
                q = self._solve_reference(qpos, start, world_pos, world_R)
                if q is not None:
                    found.append(q)
                    if first_only:
                        break
            return found
        out, ok, self.last_steps = solve_starts(np.ascontiguousarray(starts), self.lower, self.upper,
                                                *self._chain_arrays(qpos), world_pos, world_R, self.iterations,
                                                self.tolerance, self.damping, self._stall(), first_only)
        return [out[i] for i in np.flatnonzero(ok)]

    def _chain_arrays(self, qpos: np.ndarray) -> tuple:
        """The kernel's view of the chain, read from the model now (and, below a joint that is not the
        arm's, the root body's pose at ``qpos``)."""
        m, c = self.model, self._chain
        if c.root == 0:
            root_R, root_p = np.eye(3), np.zeros(3)
        else:
            d = self._data
            d.qpos[:] = qpos
            mujoco.mj_kinematics(m, d)
            root_R, root_p = d.xmat[c.root].reshape(3, 3).copy(), d.xpos[c.root].copy()
        body_R = np.empty((len(c.bodies), 9))
        for i, b in enumerate(c.bodies):
            mujoco.mju_quat2Mat(body_R[i], m.body_quat[b])
        site_R = np.empty(9)
        mujoco.mju_quat2Mat(site_R, m.site_quat[self.site_id])
        fix_R, fix_p = fold_chain(root_R, root_p, body_R.reshape(-1, 3, 3), m.body_pos[c.bodies], c.joint_start,
                                  m.jnt_pos[c.joints], site_R.reshape(3, 3), m.site_pos[self.site_id].copy())
        return fix_R, fix_p, m.jnt_axis[c.joints], m.qpos0[m.jnt_qposadr[c.joints]], c.arm_index

    def _solve_reference(self, qpos: np.ndarray, q_start: np.ndarray, world_pos: np.ndarray,
                         world_R: np.ndarray) -> np.ndarray | None:
        """The iteration with MuJoCo's kinematics and Jacobian, one start."""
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
            q = d.qpos[self.qpos_idx]
            new = np.clip(q + 0.5 * step, self.lower, self.upper)
            if self.stall is not None and np.max(np.abs(new - q)) <= self.stall:
                return None
            d.qpos[self.qpos_idx] = new
        return None
