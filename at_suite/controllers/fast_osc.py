"""Fast drop-in replacement for robosuite's per-substep OSC_POSE arm control.

robosuite (1.5.2) runs, for every physics substep, ``robot.control(action, policy_step)``, which goes
through the composite controller, the OSC part controller and the gripper part controller with a lot of
Python / numpy overhead (name lookups, freshly allocated Jacobians, ``np.linalg.pinv`` three times, property
recomputation of ``action_dim`` ...).  :class:`FastArmControl` computes *the same control law* as

* ``robosuite.robots.fixed_base_robot.FixedBaseRobot.control``
* ``robosuite.controllers.composite.composite_controller.CompositeController`` (``BASIC``)
* ``robosuite.controllers.parts.arm.osc.OperationalSpaceController`` (``OSC_POSE``: ``input_type='delta'``,
  ``impedance_mode='fixed'``, no interpolators, no position / orientation limits)
* ``robosuite.controllers.parts.gripper.simple_grip.SimpleGripController`` (no interpolator)

with all indices resolved once, preallocated buffers, MuJoCo functions called directly, and the whole
per-substep numerical work (Jacobian column gather, mass-matrix block, site velocities, operational-space
matrices, nullspace torques, gravity compensation, torque clipping, ``ctrl`` write) done in one numba kernel.

:meth:`FastArmControl.step_physics` runs a whole control step's physics substeps (``mj_step1``, control,
``mj_step2``, as robosuite's ``MujocoEnv.step`` loop) in one compiled loop that calls MuJoCo's C functions
through their addresses (:mod:`at_suite.controllers.native`): no Python per substep, the same calls in the same order, so the
same result bit for bit. at_suite's arm envs step through it (``ArmEnv.step``); :meth:`FastArmControl.control`
is the per-substep drop-in for robosuite's ``robot.control`` (:meth:`FastArmControl.install`).

Semantics replicated on purpose (robosuite quirks included):

* The goal is only updated when ``policy_step`` is True.  In ``'achieved'`` goal-update mode (robosuite's
  default) the new goal is ``current eef pose (in the controller's base frame) + scaled delta``; in
  ``'desired'`` mode it is ``previous goal + scaled delta``.  The delta rotation matrix is built with
  ``robosuite.utils.transform_utils.quat2mat`` which computes in **float32** - we call the very same function.
* Every substep the OSC goal (stored in the base frame when ``input_ref_frame='base'``) is mapped to world with
  the *current* base site pose (for a base welded to the world this is constant and computed once per policy
  step), the eef-site velocity is taken relative to the base site velocity (zero for a world-welded base).
* Gravity compensation is ``qfrc_bias`` of the arm dofs read at the current substep (robosuite's
  ``torque_compensation`` property is always live).
* robosuite's controllers cache their state with a ``new_update`` flag.  Right after a reset the controller was
  updated when it was constructed (inside ``robot.reset``), *before* e.g. the gripper joints were set to their
  initial positions, and the flag is False, so robosuite's very first control call after a reset uses that
  stale Jacobian / mass matrix / eef pose / joint state (only ``qfrc_bias`` and the base pose are live).  We snapshot
  the robosuite controller's cached state in :meth:`FastArmControl.reset` and use it for the first call.
* ``lite_physics=False`` controllers call ``sim.forward()`` in every state update; we do the same (``mj_forward``).
* Operational-space inverses: robosuite uses ``np.linalg.inv`` for the arm mass matrix and ``np.linalg.pinv``
  for the three Lambda matrices.  For SPD matrices with a sane condition number both are the exact inverse; we
  use a Cholesky inverse and fall back to ``np.linalg.pinv`` (robosuite's exact semantics, same numba/LAPACK
  routine) whenever the matrix is not numerically positive definite or its 1-norm condition number exceeds 1e10.
* The nullspace term ``N^T (M (kp_null (q0 - q) - kv_null qd))`` with ``kp_null=10``, ``kv_null=2 sqrt(10)`` and
  ``N = I - Jbar J`` is evaluated as ``v - J^T (Jbar^T v)`` (mathematically identical, fewer flops).

Not replicated (documented for the integrator):

* ``robot.recent_qpos / recent_actions / recent_torques / recent_ee_*`` history buffers are not pushed (they
  are only used by robosuite's ``Wipe`` env and by ``robot.js_energy`` / ``robot.ee_ft_integral``).
* The robosuite part controllers' own attributes (``goal_pos``, ``goal_ori``, ``torques``, ``ref_pos`` ...) are not
  updated; the stateful part of the *gripper model* (``gripper.current_action``, used by e.g. Robotiq grippers'
  ``format_action``) *is* kept in sync because we call ``gripper.format_action`` itself.
  The current goal is available as :attr:`FastArmControl.goal_pos` / :attr:`FastArmControl.goal_ori` (same frame
  convention as robosuite's OSC) and the last arm torques as :attr:`FastArmControl.torques`.
"""

from __future__ import annotations

import math
from typing import Optional

import mujoco
import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher
from robosuite.utils.transform_utils import quat2mat as _robosuite_quat2mat

from ..errors import ConfigError
from . import native
from .cholesky import cholesky

__all__ = [
    "FastArmControl",
    "FastControlUnsupported",
    "supports_fast_control",
    "unsupported_reason",
    "install_fast_control",
]

# robosuite's own quat2mat (compiled by robosuite unless its macros turn numba off), callable from a kernel
_quat2mat = _robosuite_quat2mat if isinstance(_robosuite_quat2mat, CPUDispatcher) else njit(_robosuite_quat2mat)
# robosuite.utils.control_utils.nullspace_torques default gains
_NULL_KP = 10.0
# above this 1-norm condition number the Cholesky inverse is replaced by robosuite's exact np.linalg.pinv
_COND_FALLBACK = 1e10
_ZERO3, _EYE3, _EYE4 = np.zeros(3), np.eye(3), np.eye(4)
for _a in (_ZERO3, _EYE3, _EYE4):
    _a.flags.writeable = False


class FastControlUnsupported(ConfigError):
    """Raised when :class:`FastArmControl` is constructed for a robot/controller setup it cannot replicate."""


# ----------------------------------------------------------------------------------------------------------------
# support check
# ----------------------------------------------------------------------------------------------------------------
def unsupported_reason(robot) -> Optional[str]:
    """Return None if ``robot`` can use :class:`FastArmControl`, else a human-readable reason."""
    try:
        from robosuite.controllers.composite.composite_controller import CompositeController
        from robosuite.controllers.parts.arm.osc import OperationalSpaceController
        from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController
        from robosuite.robots.fixed_base_robot import FixedBaseRobot
    except Exception as e:  # pragma: no cover
        return f"robosuite import failed: {e!r}"

    if not isinstance(robot, FixedBaseRobot):
        return f"robot {type(robot).__name__} is not a robosuite FixedBaseRobot"
    arms = list(getattr(robot, "arms", []))
    if len(arms) != 1:
        return f"only single-arm robots are supported (arms={arms})"
    cc = getattr(robot, "composite_controller", None)
    if cc is None:
        return "robot has no composite controller (call env.reset() first)"
    if type(cc) is not CompositeController:
        return f"composite controller {type(cc).__name__} is not the BASIC CompositeController"
    arm = arms[0]
    pcs = robot.part_controllers
    grip_name = robot.get_gripper_name(arm)
    extra = [k for k in pcs.keys() if k not in (arm, grip_name)]
    if extra:
        return f"unsupported extra part controllers: {extra}"
    if arm not in pcs:
        return f"no part controller for arm '{arm}'"
    c = pcs[arm]
    if type(c) is not OperationalSpaceController:
        return f"arm controller is {type(c).__name__}, not OperationalSpaceController"
    if not c.use_ori:
        return "arm controller is OSC_POSITION (control_ori=False); only OSC_POSE is supported"
    if c.input_type != "delta":
        return f"OSC input_type={c.input_type!r}; only 'delta' is supported"
    if c.impedance_mode != "fixed":
        return f"OSC impedance_mode={c.impedance_mode!r}; only 'fixed' is supported"
    if c.interpolator_pos is not None or c.interpolator_ori is not None:
        return "OSC interpolators are not supported"
    if c.position_limits is not None or np.array(c.orientation_limits).any():
        return "OSC position/orientation limits are not supported"
    if c.input_ref_frame not in ("base", "world"):
        return f"OSC input_ref_frame={c.input_ref_frame!r} unsupported"
    if getattr(c, "num_ref_sites", 1) != 1:
        return "OSC with several reference sites is not supported"
    if getattr(c, "_goal_update_mode", "achieved") not in ("achieved", "desired"):
        return f"goal update mode {c._goal_update_mode!r} unsupported"
    if not robot._enabled_parts.get(arm, False):
        return "arm part is disabled"
    if grip_name in pcs:
        g = pcs[grip_name]
        if type(g) is not SimpleGripController:
            return f"gripper controller is {type(g).__name__}, not SimpleGripController"
        if g.interpolator is not None:
            return "gripper interpolator is not supported"
    return None


def supports_fast_control(robot) -> bool:
    """True for single-arm fixed-base robots with an OSC_POSE arm controller (delta input, fixed impedance,
    no interpolator / limits) under the BASIC composite controller, and a SimpleGripController gripper (or none)."""
    return unsupported_reason(robot) is None


# ----------------------------------------------------------------------------------------------------------------
# numba kernels
# ----------------------------------------------------------------------------------------------------------------
@njit(cache=True)
def _norm1(A):
    n = A.shape[0]
    best = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        if s > best:
            best = s
    return best


@njit(cache=True)
def _spd_inv(A, L, Li, inv):
    """Inverse of a symmetric positive-definite matrix via Cholesky into ``inv`` (``L``, ``Li``: scratch of
    A's shape); returns False, ``inv`` undefined, when A is not numerically positive definite."""
    n = A.shape[0]
    if not cholesky(A, L):
        return False
    for i in range(n):
        Li[i, i] = 1.0 / L[i, i]
        for j in range(i):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Li[k, j]
            Li[i, j] = s / L[i, i]
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(j, n):
                s += Li[k, i] * Li[k, j]
            inv[i, j] = s
            inv[j, i] = s
    return True


@njit(cache=True)
def _inv_like_pinv(A, L, Li, inv):
    """``inv`` = np.linalg.pinv(A) for an SPD A: the Cholesky inverse when well conditioned, else the real pinv."""
    if _spd_inv(A, L, Li, inv):
        if _norm1(A) * _norm1(inv) < _COND_FALLBACK:
            return
    inv[:, :] = np.linalg.pinv(A)


def _workspace(n: int) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """The kernel's scratch for an arm of ``n`` dofs (see :func:`_osc_kernel`): its matrices and vectors."""
    shapes = ((n, n), (n, n), (n, n), (6, n), (6, 6), (6, 6), (6, 6), (6, 6), (3, 3), (3, 3), (3, 3), (3, 3),
              (3, 3))
    return tuple(np.zeros(shape) for shape in shapes), tuple(np.zeros(k) for k in (6, 6, 6, n, n, n))


@njit(cache=True)
def _osc_kernel(
    live,
    qM,
    m_index,
    dof,
    qpos_idx,
    jacp,
    jacr,
    qpos,
    qvel,
    qfrc_bias,
    site_xpos,
    site_xmat,
    sid,
    M,
    J,
    ref,
    q,
    qd,
    dwp,
    dwo,
    base_vel,
    kp,
    kd,
    q0,
    uncouple,
    lo,
    hi,
    ctrl,
    act_idx,
    grip_out,
    grip_idx,
    tau,
    mats,
    vecs,
):
    """One OSC_POSE control substep.  ``ref`` = [pos(3), mat(9), vel_pos(3), vel_ori(3)] (buffer).
    If ``live`` the state buffers (M, J, ref, q, qd) are (re)filled from the sim arrays (the arm's mass
    matrix block from the sparse ``qM``: ``M[a, b] = qM[m_index[a, b]]``, 0 where ``m_index`` is -1, the
    values ``mj_fullM`` copies), otherwise the values already in the buffers (robosuite's stale cached
    state) are used.  ``mats``, ``vecs``: scratch matrices and vectors (:func:`_workspace`)."""
    n = dof.shape[0]
    nv = qvel.shape[0]
    if live:
        for a in range(n):
            da = dof[a]
            for b in range(n):
                k = m_index[a, b]
                M[a, b] = qM[k] if k >= 0 else 0.0
            for r in range(3):
                J[r, a] = jacp[r, da]
                J[3 + r, a] = jacr[r, da]
            q[a] = qpos[qpos_idx[a]]
            qd[a] = qvel[da]
        for r in range(3):
            ref[r] = site_xpos[sid, r]
        for r in range(9):
            ref[3 + r] = site_xmat[sid, r]
        for r in range(3):
            vp = 0.0
            vr = 0.0
            for k in range(nv):
                vp += jacp[r, k] * qvel[k]
                vr += jacr[r, k] * qvel[k]
            ref[12 + r] = vp
            ref[15 + r] = vr

    # --- scratch (preallocated: no allocation per call) ---------------------------------------------------------
    Ln, Lin, Minv, A, L6, Li6, Li, Lf, L3, Li3, Lp, Lo, Lb = (mats[0], mats[1], mats[2], mats[3], mats[4], mats[5],
                                                           mats[6], mats[7], mats[8], mats[9], mats[10],
                                                           mats[11], mats[12])
    F, W, jm, e, v, mv = vecs[0], vecs[1], vecs[2], vecs[3], vecs[4], vecs[5]

    # --- task-space errors --------------------------------------------------------------------------------------
    for r in range(3):
        pos_err = dwp[r] - ref[r]
        vel_err = -(ref[12 + r] - base_vel[r])
        F[r] = pos_err * kp[r] + vel_err * kd[r]
    # orientation_error(desired, current) = 0.5 * sum_i cross(current[:, i], desired[:, i])
    ex = 0.0
    ey = 0.0
    ez = 0.0
    for i in range(3):
        c0 = ref[3 + i]
        c1 = ref[3 + 3 + i]
        c2 = ref[3 + 6 + i]
        d0 = dwo[0, i]
        d1 = dwo[1, i]
        d2 = dwo[2, i]
        ex += c1 * d2 - c2 * d1
        ey += c2 * d0 - c0 * d2
        ez += c0 * d1 - c1 * d0
    ori = (0.5 * ex, 0.5 * ey, 0.5 * ez)
    for r in range(3):
        vel_err = -(ref[15 + r] - base_vel[3 + r])
        F[3 + r] = ori[r] * kp[3 + r] + vel_err * kd[3 + r]

    # --- operational space matrices -----------------------------------------------------------------------------
    if not _spd_inv(M, Ln, Lin, Minv):
        Minv[:, :] = np.linalg.inv(M)
    for r in range(6):  # A = J Minv
        for b in range(n):
            s = 0.0
            for k in range(n):
                s += J[r, k] * Minv[k, b]
            A[r, b] = s
    for r in range(6):  # Li = J Minv J^T
        for c in range(6):
            s = 0.0
            for k in range(n):
                s += A[r, k] * J[c, k]
            Li[r, c] = s
    _inv_like_pinv(Li, L6, Li6, Lf)

    if uncouple:
        for r in range(3):
            for c in range(3):
                Lb[r, c] = Li[r, c]
        _inv_like_pinv(Lb, L3, Li3, Lp)
        for r in range(3):
            for c in range(3):
                Lb[r, c] = Li[3 + r, 3 + c]
        _inv_like_pinv(Lb, L3, Li3, Lo)
        for r in range(3):
            sp = 0.0
            so = 0.0
            for c in range(3):
                sp += Lp[r, c] * F[c]
                so += Lo[r, c] * F[3 + c]
            W[r] = sp
            W[3 + r] = so
    else:
        for r in range(6):
            s = 0.0
            for c in range(6):
                s += Lf[r, c] * F[c]
            W[r] = s

    # --- nullspace: N^T v,  v = M (kp (q0 - q) - kv qd),  N = I - Jbar J,  Jbar = Minv J^T Lf ------------------
    kv = math.sqrt(_NULL_KP) * 2.0
    for a in range(n):
        e[a] = _NULL_KP * (q0[a] - q[a]) - kv * qd[a]
    for a in range(n):
        s = 0.0
        for b in range(n):
            s += M[a, b] * e[b]
        v[a] = s
    # Jbar^T v = Lf^T (J (Minv^T v))
    for a in range(n):
        s = 0.0
        for b in range(n):
            s += Minv[b, a] * v[b]
        mv[a] = s
    for r in range(6):
        s = 0.0
        for a in range(n):
            s += J[r, a] * mv[a]
        jm[r] = s
    for r in range(6):
        s = 0.0
        for c in range(6):
            s += Lf[c, r] * jm[c]
        W[r] -= s  # J^T (W - Jbar^T v) + v  ==  J^T W + N^T v

    # --- torques = J^T W + bias + v, clipped to ctrlrange, written to ctrl --------------------------------------
    for a in range(n):
        s = 0.0
        for r in range(6):
            s += J[r, a] * W[r]
        t = s + qfrc_bias[dof[a]] + v[a]
        tau[a] = t
        if t < lo[a]:
            t = lo[a]
        elif t > hi[a]:
            t = hi[a]
        ctrl[act_idx[a]] = t
    for g in range(grip_idx.shape[0]):
        ctrl[grip_idx[g]] = grip_out[g]


@njit(cache=True)
def _goal_kernel(action, a0, arm_const, ref_pos, ref_ori, base_frame, achieved, has_goal, origin_pos, origin_ori,
                 origin_inv, goal_pos, goal_ori, dwp, dwo):
    """The arm's part of robosuite's ``CompositeController.set_goal`` (OSC_POSE, delta input): the action
    clipped and scaled (``arm_const`` rows: input min, max, centre, scale, output centre, per arm input), the goal in the controller's frame (``goal_pos``, ``goal_ori``: updated in place;
    ``has_goal`` False: started from the current pose, as robosuite's first goal) and in the world
    (``dwp``, ``dwo``). The same operations as :meth:`FastArmControl._set_goal` ran on numpy before: the
    4x4 and 3x3 products through ``np.dot`` (BLAS), the delta rotation through robosuite's own compiled
    ``quat2mat`` (float32 inside)."""
    scaled = np.empty(6)
    for i in range(6):
        x = action[a0 + i]
        if x < arm_const[0, i]:  # np.minimum(np.maximum(x, lo), hi): NaN stays NaN
            x = arm_const[0, i]
        if x > arm_const[1, i]:
            x = arm_const[1, i]
        scaled[i] = (x - arm_const[2, i]) * arm_const[3, i] + arm_const[4, i]
    if base_frame:
        pose = np.eye(4)
        for r in range(3):
            pose[r, 3] = ref_pos[r]
        cur = np.dot(origin_inv, pose)[:3, 3].copy()
        for r in range(3):
            for c in range(3):
                pose[r, c] = ref_ori[r, c]
        cur_ori = np.dot(origin_inv, pose)[:3, :3].copy()
    else:
        cur = ref_pos.copy()
        cur_ori = ref_ori.copy()
    if not has_goal:
        goal_pos[:] = cur
        goal_ori[:, :] = cur_ori
    dori = scaled[3:6].copy()
    angle = math.sqrt(np.dot(dori, dori))  # robosuite's axisangle2quat: np.linalg.norm, then cos / sin
    quat = np.zeros(4)
    if angle == 0.0:  # math.isclose(angle, 0.0)
        quat[3] = 1.0
    else:
        quat[3] = np.cos(angle / 2.0)
        sin_half = np.sin(angle / 2.0)
        for r in range(3):
            quat[r] = (dori[r] / angle) * sin_half
    rot = _quat2mat(quat)
    start = cur_ori if achieved else goal_ori.copy()
    new_ori = np.dot(rot, np.ascontiguousarray(start))
    for r in range(3):
        goal_pos[r] = (cur[r] if achieved else goal_pos[r]) + scaled[r]
    goal_ori[:, :] = new_ori
    if base_frame:
        wp = np.dot(origin_ori, goal_pos)
        for r in range(3):
            dwp[r] = origin_pos[r] + wp[r]
        dwo[:, :] = np.dot(origin_ori, goal_ori)
    else:
        dwp[:] = goal_pos
        dwo[:, :] = goal_ori


@njit(cache=True)
def _grip_kernel(ga, scaling, g_const, g_map, out):
    """The gripper's part of ``set_goal`` (SimpleGripController, no interpolator) into ``out``: the formatted
    action ``ga`` clipped and scaled (``g_const`` rows: input min, max, centre, scale, output centre, per
    action entry) when ``scaling``, mapped to the actuators' control range (``g_map`` rows: bias, weight, low,
    high, per actuator; ``ga`` of one entry or one per actuator, numpy's broadcasting)."""
    single = ga.shape[0] == 1
    for j in range(out.shape[0]):
        k = 0 if single else j
        x = ga[k]
        if scaling:
            if x < g_const[0, k]:  # np.minimum(np.maximum(.)): NaN stays NaN
                x = g_const[0, k]
            if x > g_const[1, k]:
                x = g_const[1, k]
            x = (x - g_const[2, k]) * g_const[3, k] + g_const[4, k]
            x = g_map[0, j] + g_map[1, j] * x
        if x < g_map[2, j]:
            x = g_map[2, j]
        if x > g_map[3, j]:
            x = g_map[3, j]
        out[j] = x


@njit(cache=True)
def _substep_loop(functions, m, d, nsub, first_live, lite, forward_each, jacp_address, jacr_address, qM, m_index,
                  dof, qpos_idx, jacp, jacr, qpos, qvel, qfrc_bias, site_xpos, site_xmat, sid, M, J, ref, q, qd, dwp,
                  dwo, base_vel, kp, kd, q0, uncouple, lo, hi, ctrl, act_idx, grip_out, grip_idx, tau, mats, vecs,
                  action, a0, arm_const, base_frame, achieved, has_goal, origin_pos, origin_ori, origin_inv, goal_pos,
                  goal_ori, ga, g_kernel, g_scaling, g_const, g_map):
    """robosuite's substep loop with ``control(action, policy_step)`` as ``_pre_action``. Each substep:
    [step1 | forward], the controller's forward (``forward_each``, from the first substep on when
    ``first_live``), on the first substep the goal update (:func:`_goal_kernel`; the gripper command
    from the formatted gripper action ``ga`` by :func:`_grip_kernel` when ``g_kernel``, else left as it is),
    the site Jacobian, the OSC kernel, [step2 | step]. ``functions``: the addresses of ``mj_step``,
    ``mj_step1``, ``mj_step2``, ``mj_forward``, ``mj_jacSite`` (:data:`at_suite.controllers.native.ADDRESSES`);
    ``m``, ``d``, ``jacp_address``, ``jacr_address``: pointers."""
    f_step, f_step1, f_step2, f_forward, f_jac = functions
    for i in range(nsub):
        live = first_live or i > 0
        if lite:
            native.call_model_data(f_step1, m, d)
        else:
            native.call_model_data(f_forward, m, d)
        if forward_each and live:
            native.call_model_data(f_forward, m, d)
        if i == 0:
            if first_live:
                ref_pos, ref_ori = site_xpos[sid], site_xmat[sid].reshape((3, 3))
            else:
                ref_pos, ref_ori = ref[0:3], ref[3:12].reshape((3, 3))
            _goal_kernel(action, a0, arm_const, ref_pos, ref_ori, base_frame, achieved, has_goal, origin_pos,
                         origin_ori, origin_inv, goal_pos, goal_ori, dwp, dwo)
            if g_kernel:
                _grip_kernel(ga, g_scaling, g_const, g_map, grip_out)
        if live:
            native.call_jac_site(f_jac, m, d, jacp_address, jacr_address, sid)
        _osc_kernel(live, qM, m_index, dof, qpos_idx, jacp, jacr, qpos, qvel, qfrc_bias, site_xpos, site_xmat,
                    sid, M, J, ref, q, qd, dwp, dwo, base_vel, kp, kd, q0, uncouple, lo, hi, ctrl, act_idx,
                    grip_out, grip_idx, tau, mats, vecs)
        if lite:
            native.call_model_data(f_step2, m, d)
        else:
            native.call_model_data(f_step, m, d)


# ----------------------------------------------------------------------------------------------------------------
# controller
# ----------------------------------------------------------------------------------------------------------------
def _axisangle2quat(vec: np.ndarray) -> np.ndarray:
    """robosuite's ``transform_utils.axisangle2quat`` for a contiguous 3-vector, the same operations with
    less overhead (``np.linalg.norm`` of a vector is ``sqrt(v.dot(v))``)."""
    angle = math.sqrt(vec.dot(vec))
    if math.isclose(angle, 0.0):
        return np.array([0.0, 0.0, 0.0, 1.0])
    q = np.zeros(4)
    q[3] = np.cos(angle / 2.0)
    q[:3] = (vec / angle) * np.sin(angle / 2.0)
    return q


def _body_is_world_static(model, body_id: int) -> bool:
    """True if the body is welded to the world (no dofs on its path, no mocap body on its path)."""
    if int(model.body_weldid[body_id]) != 0:
        return False
    b = body_id
    while b != 0:
        if int(model.body_mocapid[b]) >= 0:
            return False
        b = int(model.body_parentid[b])
    return True


class FastArmControl:
    """Fast replacement for ``env.robots[0].control(action, policy_step)`` (see module docstring).

    Usage::

        ctl = FastArmControl(env)          # env after reset
        ...                                # after every env reset (hard or soft):
        ctl.reset()
        ...                                # in _pre_action, every substep:
        ctl.control(action, policy_step)
        ...                                # or, in place of an env step's whole substep loop:
        ctl.step_physics(action, n_substeps, env.lite_physics)
    """

    def __init__(self, env, robot_index: int = 0):
        self.env = env
        self.robot_index = robot_index
        robot = env.robots[robot_index]
        reason = unsupported_reason(robot)
        if reason is not None:
            raise FastControlUnsupported(f"FastArmControl does not support this setup: {reason}")
        self.torques = None
        self.reset()

    # ------------------------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Re-resolve sim, indices, gains and controller state.  Call after every env reset (hard or soft)."""
        env = self.env
        robot = env.robots[self.robot_index]
        reason = unsupported_reason(robot)
        if reason is not None:
            raise FastControlUnsupported(f"FastArmControl does not support this setup: {reason}")
        sim = env.sim
        self.sim = sim
        self._m = m = sim.model._model
        self._d = d = sim.data._data
        self.robot = robot
        arm = robot.arms[0]
        self.arm = arm
        cc = robot.composite_controller
        c = robot.part_controllers[arm]
        self._arm_ctrl = c

        # --- indices ---
        dof = np.asarray(c.qvel_index, dtype=np.int64)
        self._dof = dof
        self._qpos_idx = np.asarray(c.qpos_index, dtype=np.int64)
        n = dof.shape[0]
        self._n = n
        self._act_idx = np.asarray(robot._ref_actuators_indexes_dict[arm], dtype=np.int64)
        if self._act_idx.shape[0] != n:
            raise FastControlUnsupported("number of arm actuators != number of arm dofs")
        self._lo = np.array(m.actuator_ctrlrange[self._act_idx, 0], dtype=np.float64)
        self._hi = np.array(m.actuator_ctrlrange[self._act_idx, 1], dtype=np.float64)
        self._sid = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, c.ref_name))
        base_site = f"{c.naming_prefix}{c.part_name}_center"
        self._base_sid = int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, base_site))
        if self._sid < 0 or self._base_sid < 0:
            raise FastControlUnsupported(f"sites {c.ref_name!r} / {base_site!r} not found")
        self._base_static = _body_is_world_static(m, int(m.site_bodyid[self._base_sid]))
        self._origin_static = None
        self._origin_inv_static = None

        a0, a1 = cc._action_split_indexes[arm]
        self._arm_slice = slice(a0, a1)
        self._action_dim = int(robot.action_dim)

        # --- arm gains / scaling (read from the live robosuite controller so they always match) ---
        self._kp = np.array(c.kp, dtype=np.float64)
        self._kd = np.array(c.kd, dtype=np.float64)
        self._q0 = np.array(c.initial_joint, dtype=np.float64)
        self._uncouple = bool(c.uncoupling)
        self._ref_frame = c.input_ref_frame
        self._goal_mode = getattr(c, "_goal_update_mode", "achieved")
        self._forward_each = not bool(c.lite_physics)
        self._in_min = np.asarray(c.input_min)
        self._in_max = np.asarray(c.input_max)
        self._out_min = np.asarray(c.output_min)
        self._out_max = np.asarray(c.output_max)
        # same expressions as robosuite Controller.scale_action
        self._scale = abs(self._out_max - self._out_min) / abs(self._in_max - self._in_min)
        self._out_t = (self._out_max + self._out_min) / 2.0
        self._in_t = (self._in_max + self._in_min) / 2.0
        self._arm_const = np.array([np.broadcast_to(x, (6,)) for x in (  # per arm input, for _goal_kernel
            self._in_min, self._in_max, self._in_t, self._scale, self._out_t)], dtype=np.float64)
        # the goal in the controller's frame (robosuite's goal_pos / goal_ori; none before its first set_goal)
        self._has_goal = c.goal_pos is not None and c.goal_ori is not None
        self._goal_pos = np.array(c.goal_pos, dtype=np.float64) if self._has_goal else np.zeros(3)
        self._goal_ori = np.array(c.goal_ori, dtype=np.float64) if self._has_goal else np.eye(3)

        # --- gripper ---
        self._g_kernel, self._g_scaling = False, False  # (no gripper: nothing to command)
        self._g_const, self._g_map = np.zeros((5, 1)), np.zeros((4, 0))
        gname = robot.get_gripper_name(arm)
        self._has_grip = gname in robot.part_controllers and bool(robot._enabled_parts.get(gname, False))
        if self._has_grip:
            g = robot.part_controllers[gname]
            self._grip_ctrl = g
            self._gripper = robot.gripper[arm]
            g0, g1 = cc._action_split_indexes[gname]
            self._grip_slice = slice(g0, g1)
            self._grip_idx = np.asarray(robot._ref_actuators_indexes_dict[gname], dtype=np.int64)
            self._g_lo = np.array(m.actuator_ctrlrange[self._grip_idx, 0], dtype=np.float64)
            self._g_hi = np.array(m.actuator_ctrlrange[self._grip_idx, 1], dtype=np.float64)
            self._g_scaling = bool(g.use_action_scaling)
            self._g_in_min = np.asarray(g.input_min)
            self._g_in_max = np.asarray(g.input_max)
            self._g_out_min = np.asarray(g.output_min)
            self._g_out_max = np.asarray(g.output_max)
            self._g_scale = abs(self._g_out_max - self._g_out_min) / abs(self._g_in_max - self._g_in_min)
            self._g_out_t = (self._g_out_max + self._g_out_min) / 2.0
            self._g_in_t = (self._g_in_max + self._g_in_min) / 2.0
            ctrl_range = np.stack([g.actuator_min, g.actuator_max], axis=-1)
            self._g_bias = 0.5 * (ctrl_range[:, 1] + ctrl_range[:, 0])
            self._g_weight = 0.5 * (ctrl_range[:, 1] - ctrl_range[:, 0])
            goal_qvel = g.goal_qvel
            # Only matters if control() is called with policy_step=False before any policy step.  robosuite's
            # reset_goal stores the gripper *joint* velocities (which has the wrong size for e.g. Jaco and would
            # make robosuite itself fail); None means robosuite would run set_goal(zeros) without format_action.
            if goal_qvel is None or np.shape(goal_qvel) != (g.control_dim,):
                goal_qvel = self._grip_scale(np.zeros(g.control_dim)) if self._g_scaling else np.zeros(g.control_dim)
            self._grip_out = self._grip_output(np.array(goal_qvel, dtype=np.float64))
            cdim, ng = int(g.control_dim), len(self._grip_idx)
            self._g_kernel = cdim in (1, ng)  # else numpy's broadcasting rules: the numpy path below
            if self._g_kernel:
                self._g_const = np.array([np.broadcast_to(x, (cdim,)) for x in (
                    self._g_in_min, self._g_in_max, self._g_in_t, self._g_scale, self._g_out_t)], dtype=np.float64)
                self._g_map = np.array([np.broadcast_to(x, (ng,)) for x in (
                    self._g_bias, self._g_weight, self._g_lo, self._g_hi)], dtype=np.float64)
        else:
            self._grip_idx = np.zeros(0, dtype=np.int64)
            self._grip_out = np.zeros(0)

        # --- sim array views (stable for the lifetime of this MjData) ---
        nv = m.nv
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._qM = d.qM
        self._qfrc_bias = d.qfrc_bias
        self._site_xpos = d.site_xpos
        self._site_xmat = d.site_xmat
        self._ctrl = d.ctrl
        self._eef_pos_view = d.site_xpos[self._sid]
        self._eef_mat_view = d.site_xmat[self._sid].reshape(3, 3)

        # --- where mj_fullM takes each entry of the arm's mass matrix block from (-1: a structural zero) ---
        numbered = np.arange(1, m.nM + 1, dtype=np.float64)
        full = np.zeros((nv, nv))
        mujoco.mj_fullM(m, full, numbered)
        self._m_index = np.ascontiguousarray(full[np.ix_(dof, dof)].astype(np.int64) - 1)

        # --- preallocated buffers ---
        self._mats, self._vecs = _workspace(n)
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._jacp_address, self._jacr_address = self._jacp.ctypes.data, self._jacr.ctypes.data
        self._bjacp = np.zeros((3, nv))
        self._bjacr = np.zeros((3, nv))
        self._M = np.zeros((n, n))
        self._J = np.zeros((6, n))
        self._ref = np.zeros(18)
        self._q = np.zeros(n)
        self._qd = np.zeros(n)
        self._tau = np.zeros(n)
        self._base_vel = np.zeros(6)
        self._dwp = np.zeros(3)
        self._dwo = np.eye(3)
        self.torques = self._tau

        # --- robosuite's controller caches its state behind `new_update`; reproduce a stale first update ---
        self._stale = not bool(c.new_update)
        if self._stale:
            self._M[:] = c.mass_matrix
            self._J[:] = c.J_full
            self._ref[0:3] = c.ref_pos
            self._ref[3:12] = np.asarray(c.ref_ori_mat).reshape(9)
            self._ref[12:15] = c.ref_pos_vel
            self._ref[15:18] = c.ref_ori_vel
            self._q[:] = c.joint_pos
            self._qd[:] = c.joint_vel
        # world-frame goal for the (possible) control call before any policy step
        if self._has_goal:
            self._update_world_goal()

    # ------------------------------------------------------------------------------------------------------------
    def _grip_scale(self, a):
        a = np.minimum(np.maximum(a, self._g_in_min), self._g_in_max)
        return (a - self._g_in_t) * self._g_scale + self._g_out_t

    def _grip_output(self, desired):
        vels = self._g_bias + self._g_weight * desired if self._g_scaling else np.array(desired)
        return np.minimum(np.maximum(vels, self._g_lo), self._g_hi).astype(np.float64)

    def _origin(self):
        """The base site's pose (read once per reset for a base welded to the world: it does not move)."""
        if self._origin_static is not None:
            return self._origin_static
        origin = (
            np.array(self._site_xpos[self._base_sid]),
            np.array(self._site_xmat[self._base_sid].reshape(3, 3)),
        )
        if self._base_static:
            self._origin_static = origin
        return origin

    def _origin_inv(self, origin_pos, origin_ori):
        """The inverse of the base site's pose (kept with :meth:`_origin`'s for a base welded to the world)."""
        import robosuite.utils.transform_utils as T

        if self._origin_inv_static is not None:
            return self._origin_inv_static
        origin_inv = T.pose_inv(T.make_pose(origin_pos, origin_ori))
        if self._base_static:
            self._origin_inv_static = origin_inv
        return origin_inv

    def _update_world_goal(self):
        if self._ref_frame == "base":
            origin_pos, origin_ori = self._origin()
            self._dwp[:] = origin_pos + np.dot(origin_ori, self._goal_pos)
            self._dwo[:] = np.dot(origin_ori, self._goal_ori)
        else:
            self._dwp[:] = self._goal_pos
            self._dwo[:] = self._goal_ori

    def _update_base_vel(self):
        if self._base_static:
            return  # zeros
        mujoco.mj_jacSite(self._m, self._d, self._bjacp, self._bjacr, self._base_sid)
        self._base_vel[:3] = self._bjacp @ self._qvel
        self._base_vel[3:] = self._bjacr @ self._qvel

    def _set_goal(self, action):
        """Replicates CompositeController.set_goal for the arm (OSC_POSE delta: :func:`_goal_kernel`) and the
        gripper."""
        action = np.asarray(action, dtype=np.float64)
        if self._stale:
            ref_pos, ref_ori = self._ref[0:3], self._ref[3:12].reshape(3, 3)
        else:
            ref_pos, ref_ori = self._eef_pos_view, self._eef_mat_view
        base_frame = self._ref_frame == "base"
        if base_frame:
            origin_pos, origin_ori = self._origin()
            origin_inv = self._origin_inv(origin_pos, origin_ori)
        else:
            origin_pos, origin_ori, origin_inv = _ZERO3, _EYE3, _EYE4  # not read
        _goal_kernel(action, self._arm_slice.start, self._arm_const, ref_pos, ref_ori, base_frame, self._goal_mode == "achieved", self._has_goal, origin_pos,
                     origin_ori, origin_inv, self._goal_pos, self._goal_ori, self._dwp, self._dwo)
        self._has_goal = True

        if self._has_grip:
            ga = self._gripper.format_action(action[self._grip_slice])
            if self._g_kernel:
                _grip_kernel(np.asarray(ga, dtype=np.float64), self._g_scaling, self._g_const, self._g_map,
                             self._grip_out)
            else:
                desired = self._grip_scale(ga) if self._g_scaling else np.array(ga)
                self._grip_out[:] = self._grip_output(desired)

    @property
    def goal_pos(self) -> np.ndarray | None:
        """The OSC goal position in the controller's frame (a copy; None before the first goal)."""
        return self._goal_pos.copy() if self._has_goal else None

    @property
    def goal_ori(self) -> np.ndarray | None:
        """The OSC goal orientation (rotation matrix) in the controller's frame (a copy; None before the first goal)."""
        return self._goal_ori.copy() if self._has_goal else None

    @property
    def nullspace_target(self) -> np.ndarray:
        """The arm configuration OSC's null-space term pulls towards (a copy)."""
        return self._q0.copy()

    def set_nullspace_target(self, q: np.ndarray) -> None:
        """The arm configuration OSC's null-space term pulls towards (robosuite: ``initial_joint``)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != self._q0.shape:
            raise ValueError(f"null-space target: expected {self._q0.shape[0]} joint values, got {q.shape}")
        self._q0[:] = q

    # ------------------------------------------------------------------------------------------------------------
    def control(self, action: np.ndarray, policy_step: bool) -> None:
        """Drop-in for ``robot.control(action, policy_step)``: writes arm torques and gripper commands to ctrl."""
        if len(action) != self._action_dim:
            raise AssertionError(
                f"environment got invalid action dimension -- expected {self._action_dim}, got {len(action)}"
            )
        m = self._m
        d = self._d
        live = not self._stale
        if live and self._forward_each:
            mujoco.mj_forward(m, d)
        if policy_step:
            self._set_goal(action)
        elif not self._base_static and self._ref_frame == "base":
            self._update_world_goal()
        if not self._base_static:
            self._update_base_vel()
        if live:
            mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self._sid)
        _osc_kernel(
            live,
            self._qM,
            self._m_index,
            self._dof,
            self._qpos_idx,
            self._jacp,
            self._jacr,
            self._qpos,
            self._qvel,
            self._qfrc_bias,
            self._site_xpos,
            self._site_xmat,
            self._sid,
            self._M,
            self._J,
            self._ref,
            self._q,
            self._qd,
            self._dwp,
            self._dwo,
            self._base_vel,
            self._kp,
            self._kd,
            self._q0,
            self._uncouple,
            self._lo,
            self._hi,
            self._ctrl,
            self._act_idx,
            self._grip_out,
            self._grip_idx,
            self._tau,
            self._mats,
            self._vecs,
        )
        self._stale = False

    @property
    def compiled_substeps(self) -> bool:
        """Whether :meth:`step_physics` runs the substeps in one compiled loop (MuJoCo's C library found,
        the arm's base welded to the world); else it calls :meth:`control` once per substep."""
        return self._base_static and native.ADDRESSES is not None

    def step_physics(self, action: np.ndarray, n_substeps: int, lite_physics: bool = True) -> None:
        """One control step's physics, exactly as robosuite's ``MujocoEnv.step`` runs its substeps with
        ``control(action, policy_step)`` as ``_pre_action`` (``policy_step`` on the first substep only):
        each substep ``mj_step1``, control, ``mj_step2`` (``lite_physics``; else ``mj_forward``, control,
        ``mj_step``). The gripper model formats its action here (robosuite's Python, its state); the substeps,
        the goal update on the first, run in one compiled loop (:attr:`compiled_substeps`): the same calls in the
        same order, so the same result."""
        if len(action) != self._action_dim:
            raise AssertionError(
                f"environment got invalid action dimension -- expected {self._action_dim}, got {len(action)}"
            )
        m = self._m
        d = self._d
        if not self.compiled_substeps:
            for i in range(n_substeps):
                if lite_physics:
                    mujoco.mj_step1(m, d)
                else:
                    mujoco.mj_forward(m, d)
                self.control(action, i == 0)
                if lite_physics:
                    mujoco.mj_step2(m, d)
                else:
                    mujoco.mj_step(m, d)
            return
        if n_substeps < 1:
            return
        action = np.asarray(action, dtype=np.float64)
        base_frame = self._ref_frame == "base"
        if base_frame:
            origin_pos, origin_ori = self._origin()
            origin_inv = self._origin_inv(origin_pos, origin_ori)
        else:
            origin_pos, origin_ori, origin_inv = _ZERO3, _EYE3, _EYE4  # not read
        g_kernel = self._has_grip and self._g_kernel
        if self._has_grip:  # robosuite's gripper model formats the action (its state, e.g. current_action)
            ga = np.asarray(self._gripper.format_action(action[self._grip_slice]), dtype=np.float64)
            if not g_kernel:
                desired = self._grip_scale(ga) if self._g_scaling else np.array(ga)
                self._grip_out[:] = self._grip_output(desired)
        else:
            ga = _ZERO3
        _substep_loop(
            native.ADDRESSES, m._address, d._address, n_substeps, not self._stale, bool(lite_physics),
            self._forward_each, self._jacp_address, self._jacr_address, self._qM, self._m_index, self._dof,
            self._qpos_idx, self._jacp, self._jacr, self._qpos, self._qvel, self._qfrc_bias, self._site_xpos,
            self._site_xmat, self._sid, self._M, self._J, self._ref, self._q, self._qd, self._dwp, self._dwo,
            self._base_vel, self._kp, self._kd, self._q0, self._uncouple, self._lo, self._hi, self._ctrl,
            self._act_idx, self._grip_out, self._grip_idx, self._tau, self._mats, self._vecs,
            action, self._arm_slice.start, self._arm_const, base_frame, self._goal_mode == "achieved",
            self._has_goal, origin_pos, origin_ori, origin_inv, self._goal_pos, self._goal_ori,
            ga, g_kernel, self._g_scaling, self._g_const, self._g_map,
        )
        self._has_goal = True
        self._stale = False

    # ------------------------------------------------------------------------------------------------------------
    @classmethod
    def install(cls, env, robot_index: int = 0) -> "FastArmControl":
        """Monkeypatch a stock robosuite env instance (single robot) to use the fast path.

        Replaces ``env._pre_action`` (action-dim assert + fast control) and wraps ``env.reset`` so that
        :meth:`reset` is called after every reset.  Undo with :meth:`uninstall`."""
        if len(env.robots) != 1:
            raise FastControlUnsupported("install() supports single-robot envs only")
        ctl = cls(env, robot_index)
        orig_reset = env.reset
        orig_pre_action = env.__dict__.get("_pre_action", None)

        def _pre_action(action, policy_step=False):
            ctl.control(action, policy_step)

        def reset(*args, **kwargs):
            out = orig_reset(*args, **kwargs)
            ctl.reset()
            return out

        env._pre_action = _pre_action
        env.reset = reset
        ctl._installed = (env, orig_reset, orig_pre_action)
        return ctl

    def uninstall(self) -> None:
        env, orig_reset, orig_pre_action = self._installed
        if orig_pre_action is None:
            env.__dict__.pop("_pre_action", None)
        else:
            env._pre_action = orig_pre_action
        if env.__dict__.get("reset") is not None:
            env.__dict__.pop("reset")
        del self._installed


def install_fast_control(env) -> FastArmControl:
    """Alias for :meth:`FastArmControl.install`."""
    return FastArmControl.install(env)
