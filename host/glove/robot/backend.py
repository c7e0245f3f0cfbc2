"""The robot as teleoperation sees it: an abstract backend, and its MuJoCo implementation.

Teleoperation, recording and ProMP reproduction talk to the robot only through `RobotBackend`: send
joint targets (or a wrist pose, solved by IK), read joints and fingertip touch, advance one control
period. A YARP or ROS 2 bridge to the real iCub implements the same methods (targets become
position-direct/impedance commands, `step` waits for the next 200 Hz tick, touch comes from the
fingertip skin, object poses from a tracker) and nothing above it changes.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import mujoco
import numpy as np

from glove.robot.config import SceneConfig
from glove.robot.ik import ArmIK, IkConfig, IkResult
from glove.robot.joints import ARM_JOINTS, FINGERTIPS, HAND_JOINTS, ROBOT_JOINTS
from glove.robot.scene import CUP_NAMES, GRASP_SITE, WRIST_SITE, build_model
from glove.robot.touch import TouchFeedback


class SimulationError(RuntimeError):
    """The physics diverged (NaN, or MuJoCo reported an unstable state)."""


class RobotBackend(ABC):
    """A robot with a 7-joint arm and the mk3 hand, commanded at a fixed control rate.

    Joint vectors are in `joint_names` order (ROBOT_JOINTS: arm then hand); every method that takes
    joint values also accepts a subset with `names=`.
    """

    joint_names: tuple[str, ...] = ROBOT_JOINTS
    arm_joints: tuple[str, ...] = ARM_JOINTS
    hand_joints: tuple[str, ...] = HAND_JOINTS
    fingertips: tuple[str, ...] = tuple(FINGERTIPS)

    def __init__(self, touch_feedback: TouchFeedback = TouchFeedback()):
        self.touch_feedback = touch_feedback
        self._index_cache: dict[tuple[str, ...] | None, np.ndarray] = {}

    # --- what an implementation provides -------------------------------------------------------
    @property
    @abstractmethod
    def control_period(self) -> float:
        """Seconds between control ticks (5 ms at 200 Hz)."""

    @property
    @abstractmethod
    def time(self) -> float:
        """Robot time in seconds (simulated time, or the robot's clock)."""

    @abstractmethod
    def joint_positions(self) -> np.ndarray:
        """Measured joint angles (rad), shape (18,)."""

    @abstractmethod
    def joint_velocities(self) -> np.ndarray:
        """Measured joint velocities (rad/s), shape (18,)."""

    @abstractmethod
    def joint_targets(self) -> np.ndarray:
        """The commanded joint targets (rad), shape (18,)."""

    @abstractmethod
    def _command(self, q: np.ndarray) -> None:
        """Send a full, already clipped, target vector to the joint impedance controllers."""

    @abstractmethod
    def touch_forces(self) -> np.ndarray:
        """Fingertip normal forces (N), shape (4,), in `fingertips` order."""

    @abstractmethod
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint limits (rad), each shape (18,)."""

    @abstractmethod
    def solve_wrist_ik(self, pos: np.ndarray, quat: np.ndarray | None, site: str) -> IkResult:
        """Arm angles putting `site` (WRIST_SITE or GRASP_SITE) at the pose."""

    @abstractmethod
    def site_pose(self, site: str) -> tuple[np.ndarray, np.ndarray]:
        """Measured position (3,) and quaternion (4, w x y z) of a hand site."""

    @abstractmethod
    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Position and quaternion of a tracked object (a cup); a tracker's job on a real robot."""

    @abstractmethod
    def step(self) -> None:
        """Advance one control period with the current targets."""

    # --- shared behaviour ----------------------------------------------------------------------
    def set_joint_targets(self, q: np.ndarray, names: Sequence[str] | None = None) -> None:
        """Command joint targets; with `names`, only those joints (the others keep their targets)."""
        q = np.asarray(q, dtype=float)
        index = self._indices(names)
        if q.shape != (len(index),):
            raise ValueError(f"expected {len(index)} joint targets, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("joint targets must be finite")
        full = self.joint_targets().copy()
        lo, hi = self.joint_limits()
        full[index] = np.clip(q, lo[index], hi[index])
        self._command(full)

    def set_wrist_target(self, pos: np.ndarray, quat: np.ndarray | None = None,
                         site: str = WRIST_SITE) -> IkResult:
        """Solve the arm IK for a wrist (or grasp-site) pose and command the arm there."""
        quat = None if quat is None else np.asarray(quat, float)
        result = self.solve_wrist_ik(np.asarray(pos, float), quat, site)
        self.set_joint_targets(result.q, self.arm_joints)
        return result

    def tactile_pwm(self) -> np.ndarray:
        """The five glove motor duties (uint8) for the current fingertip forces."""
        return self.touch_feedback.pwm(self.touch_forces())

    def run(self, seconds: float) -> None:
        """Hold the current targets for a while."""
        for _ in range(int(round(seconds / self.control_period))):
            self.step()

    def close(self) -> None:
        """Release the robot (a bridge closes its ports)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _indices(self, names: Sequence[str] | None) -> np.ndarray:
        key = None if names is None else tuple(names)
        cache = self._index_cache
        if key not in cache:   # called every tick with the same few name lists: look them up once
            if key is None:
                cache[key] = np.arange(len(self.joint_names))
            else:
                unknown = [n for n in key if n not in self.joint_names]
                if unknown:
                    raise ValueError(f"unknown joint(s) {unknown}; joints are {list(self.joint_names)}")
                cache[key] = np.array([self.joint_names.index(n) for n in key], dtype=int)
        return cache[key]


class MujocoBackend(RobotBackend):
    """The simulated iCub of `glove.robot.scene`, controlled at `config.control_hz`.

    Each `step` holds the targets for one control period, i.e. `config.substeps` physics steps;
    the impedance law itself is evaluated by MuJoCo at every physics step, as iCub's joint boards
    run it at 1 kHz under a slower position stream.

    `model` lets several backends share one compiled scene (compiling takes about a second); it
    must have been built from the same `config`.
    """

    def __init__(self, config: SceneConfig = SceneConfig(), touch_feedback: TouchFeedback = TouchFeedback(),
                 ik_config: IkConfig = IkConfig(), model: mujoco.MjModel | None = None):
        super().__init__(touch_feedback)
        self.config = config
        self.model = build_model(config) if model is None else model
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._qadr = np.array([m.joint(j).qposadr[0] for j in ROBOT_JOINTS])
        self._vadr = np.array([m.joint(j).dofadr[0] for j in ROBOT_JOINTS])
        self._act = np.array([m.actuator(j).id for j in ROBOT_JOINTS])
        self._lower = np.array([m.joint(j).range[0] for j in ROBOT_JOINTS])
        self._upper = np.array([m.joint(j).range[1] for j in ROBOT_JOINTS])
        self._touch_adr = np.array([m.sensor_adr[m.sensor(f"touch_{f}").id] for f in FINGERTIPS])
        home = np.asarray(config.home_arm, float)
        self._ik = {site: ArmIK(m, site, ARM_JOINTS, ik_config, rest=home)
                    for site in (WRIST_SITE, GRASP_SITE)}
        self._last_ik: dict[str, np.ndarray] = {}
        self.reset()

    def reset(self) -> None:
        """Back to the initial scene: arm at the home posture, hand open, cups on the table."""
        mujoco.mj_resetData(self.model, self.data)
        q = np.zeros(len(ROBOT_JOINTS))
        q[: len(ARM_JOINTS)] = self.config.home_arm
        q = np.clip(q, self._lower, self._upper)
        self.data.qpos[self._qadr] = q
        self.data.ctrl[self._act] = q
        self._last_ik.clear()
        mujoco.mj_forward(self.model, self.data)

    # RobotBackend ---------------------------------------------------------------------------
    @property
    def control_period(self) -> float:
        return self.config.control_period

    @property
    def time(self) -> float:
        return float(self.data.time)

    def joint_positions(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self._vadr].copy()

    def joint_targets(self) -> np.ndarray:
        return self.data.ctrl[self._act].copy()

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self._lower.copy(), self._upper.copy()

    def _command(self, q: np.ndarray) -> None:
        self.data.ctrl[self._act] = q

    def touch_forces(self) -> np.ndarray:
        return self.data.sensordata[self._touch_adr].copy()

    def solve_wrist_ik(self, pos: np.ndarray, quat: np.ndarray | None, site: str = WRIST_SITE) -> IkResult:
        if site not in self._ik:
            raise ValueError(f"IK is available for the sites {list(self._ik)}, not {site!r}")
        # The first target is solved fully from the measured joints; later ones take one DLS step
        # from the previous solution (at 200 Hz consecutive targets are millimetres apart), which
        # is cheap and never jumps between IK branches.
        ik = self._ik[site]
        if site in self._last_ik:
            result = ik.track(pos, quat, self._last_ik[site])
            if result.position_error > 0.03:   # a jump, not a stream: solve it properly
                result = ik.solve(pos, quat, self._last_ik[site])
        else:
            result = ik.solve(pos, quat, self.data.qpos[self._qadr[: len(ARM_JOINTS)]])
        self._last_ik[site] = result.q
        return result

    def site_pose(self, site: str) -> tuple[np.ndarray, np.ndarray]:
        sid = self.model.site(site).id
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[sid])
        return self.data.site_xpos[sid].copy(), quat

    def object_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        if name not in CUP_NAMES:
            raise ValueError(f"unknown object {name!r}; the scene has {list(CUP_NAMES)}")
        body = self.data.body(name)
        return body.xpos.copy(), body.xquat.copy()

    def step(self) -> None:
        for _ in range(self.config.substeps):
            mujoco.mj_step(self.model, self.data)
        self.check_stable()

    # Simulation only --------------------------------------------------------------------------
    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (name -> count); empty when the run was clean."""
        return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(self.data.warning) if w.number}

    def check_stable(self) -> None:
        bad = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        if bad or not np.all(np.isfinite(self.data.qpos)):
            raise SimulationError(f"simulation diverged at t={self.time:.3f} s (warnings: {self.warnings()})")
