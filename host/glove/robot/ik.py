"""Damped-least-squares inverse kinematics of the arm, from a wrist (or grasp) pose target.

Solves for the seven arm joints that put a site of the hand at a target position and, optionally,
orientation. Each iteration takes the step dq = J^T (J J^T + lambda^2 I)^-1 e: the damping keeps
the step bounded near singularities (the stretched arm, aligned wrist axes), where a plain
pseudo-inverse would command huge joint jumps. Joint limits are enforced by clipping every iterate,
and a small null-space pull towards a rest posture keeps the redundant seventh degree of freedom
from drifting.

The solver has its own MjData, so it never disturbs a running simulation; a real-robot backend can
use it unchanged with the same model, because kinematics only needs the geometry.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from glove.robot.joints import ARM_JOINTS


@dataclass(frozen=True)
class IkConfig:
    """Solver tunables. `rotation_weight` (m/rad) trades orientation error against position error."""

    damping: float = 0.02
    rotation_weight: float = 0.1
    max_iterations: int = 100
    position_tolerance: float = 2e-4
    rotation_tolerance: float = 5e-3
    max_step: float = 0.25        # rad per iteration, per joint
    nullspace_gain: float = 0.02
    stall: float = 1e-7           # stop when an iteration improves the error by less (m)


@dataclass(frozen=True)
class IkResult:
    q: np.ndarray               # arm joint angles (7,)
    position_error: float       # m
    rotation_error: float       # rad (0 when no orientation was asked)
    iterations: int
    converged: bool


class ArmIK:
    """DLS IK for `joints` (the left arm) driving `site` to a pose."""

    def __init__(self, model: mujoco.MjModel, site: str, joints: tuple[str, ...] = ARM_JOINTS,
                 config: IkConfig = IkConfig(), rest: np.ndarray | None = None):
        self.model = model
        self.config = config
        self.data = mujoco.MjData(model)
        self.site_id = model.site(site).id
        self.qpos_adr = np.array([model.joint(j).qposadr[0] for j in joints])
        self.dof_adr = np.array([model.joint(j).dofadr[0] for j in joints])
        self.lower = np.array([model.joint(j).range[0] for j in joints])
        self.upper = np.array([model.joint(j).range[1] for j in joints])
        self.rest = (self.lower + self.upper) / 2 if rest is None else np.asarray(rest, float)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Site position (3,) and orientation quaternion (4, w x y z) for arm angles q."""
        self.data.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.site_id])
        return self.data.site_xpos[self.site_id].copy(), quat

    def solve(self, target_pos: np.ndarray, target_quat: np.ndarray | None = None,
              q0: np.ndarray | None = None, max_iterations: int | None = None) -> IkResult:
        """Arm angles that reach the target, starting from q0 (default: the rest posture).

        With target_quat None only the position is solved. Returns the best iterate even when it
        did not converge (an unreachable target): check `converged` or the errors.
        """
        cfg = self.config
        target_pos = np.asarray(target_pos, float)
        q = np.clip(self.rest if q0 is None else np.asarray(q0, float), self.lower, self.upper).copy()
        iterations = cfg.max_iterations if max_iterations is None else max_iterations
        best = None
        for it in range(iterations + 1):
            pos, quat = self.forward(q)
            e_pos = target_pos - pos
            e_rot = np.zeros(3)
            if target_quat is not None:
                mujoco.mju_subQuat(e_rot, np.asarray(target_quat, float), quat)
            perr, rerr = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            score = perr + cfg.rotation_weight * rerr
            if best is not None and score > best[0] - cfg.stall:
                if score < best[0]:
                    best = (score, q.copy(), perr, rerr, it)
                break  # no more progress: a limit or the reach boundary
            best = (score, q.copy(), perr, rerr, it)
            if perr < cfg.position_tolerance and rerr < cfg.rotation_tolerance:
                return IkResult(q, perr, rerr, it, True)
            if it == iterations:
                break
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.site_id)
            if target_quat is None:
                jac, err = self._jacp[:, self.dof_adr], e_pos
            else:
                w = cfg.rotation_weight
                jac = np.vstack([self._jacp[:, self.dof_adr], w * self._jacr[:, self.dof_adr]])
                err = np.concatenate([e_pos, w * e_rot])
            jjt = jac @ jac.T + cfg.damping ** 2 * np.eye(jac.shape[0])
            dq = jac.T @ np.linalg.solve(jjt, err)
            # Null-space pull towards the rest posture (does not disturb the task to first order).
            pinv = jac.T @ np.linalg.inv(jjt)
            dq += (np.eye(len(q)) - pinv @ jac) @ (cfg.nullspace_gain * (self.rest - q))
            dq = np.clip(dq, -cfg.max_step, cfg.max_step)
            q = np.clip(q + dq, self.lower, self.upper)
        _, q, perr, rerr, it = best
        return IkResult(q, perr, rerr, it, False)
