"""The cup-stacking task: a success check, and a scripted grasp-and-place through the backend.

The success check is what every run is judged by (teleoperated, scripted, or reproduced by the
ProMP): the moved cup rests nested in the other, upright, for at least a second.

The scripted task is a reference demonstration and a regression test of the whole robot stack
(IK, impedance control, contacts, the glove->hand profile): a sequence of wrist-pose waypoints,
followed at 200 Hz by IK, with the hand closed through the same profile teleoperation uses.
It re-plans from the measured cup pose before placing, since a grasped cup may sit a centimetre
off in the hand.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from glove.robot.backend import RobotBackend
from glove.robot.config import CupGeometry
from glove.robot.joints import HAND_JOINTS
from glove.robot.profile import hand_targets
from glove.robot.scene import WRIST_SITE

Tick = Callable[[RobotBackend], None]


@dataclass(frozen=True)
class StackingCriteria:
    """When one cup counts as nested in another."""

    max_axis_offset: float = 0.008     # m, horizontal distance between the two cups' axes
    max_tilt_deg: float = 10.0         # both cups' axes from vertical
    max_speed: float = 0.01            # m/s, the upper cup is at rest
    hold_time: float = 1.0             # s, continuously
    require_released: bool = True      # no fingertip touches anything (the hand let go)
    touch_threshold: float = 0.05      # N


def _axis(quat: np.ndarray) -> np.ndarray:
    """The body z axis (a cup's axis) for a quaternion w x y z."""
    w, x, y, z = quat
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def is_nested(upper: tuple[np.ndarray, np.ndarray], lower: tuple[np.ndarray, np.ndarray],
              cup: CupGeometry, criteria: StackingCriteria = StackingCriteria()) -> bool:
    """Geometric test: is the cup at pose `upper` inside the cup at pose `lower` (both upright)?

    Poses are (base position, quaternion). The upper cup's base must lie within the lower cup:
    above its floor and below half its height (a cup resting on the rim is not nested).
    """
    (p_up, q_up), (p_lo, q_lo) = upper, lower
    cos_tilt = np.cos(np.radians(criteria.max_tilt_deg))
    if _axis(q_up)[2] < cos_tilt or _axis(q_lo)[2] < cos_tilt:
        return False
    rel = np.asarray(p_up, float) - np.asarray(p_lo, float)
    if np.hypot(rel[0], rel[1]) > criteria.max_axis_offset:
        return False
    return cup.floor * 0.5 < rel[2] < 0.5 * cup.height


class StackingCheck:
    """Watches a run (call `update` every control tick) and reports when stacking succeeded."""

    def __init__(self, cup: CupGeometry, upper: str = "cup_a", lower: str = "cup_b",
                 criteria: StackingCriteria = StackingCriteria()):
        self.cup, self.upper, self.lower, self.criteria = cup, upper, lower, criteria
        self.held_for = 0.0
        self.success = False
        self._last: tuple[float, np.ndarray] | None = None

    def update(self, robot: RobotBackend) -> bool:
        """Advance the check by one observation; returns True once the cup has rested long enough."""
        up, lo = robot.object_pose(self.upper), robot.object_pose(self.lower)
        t = robot.time
        speed = np.inf
        if self._last is not None and t > self._last[0]:
            speed = float(np.linalg.norm(up[0] - self._last[1]) / (t - self._last[0]))
        dt = 0.0 if self._last is None else t - self._last[0]
        self._last = (t, up[0].copy())
        ok = is_nested(up, lo, self.cup, self.criteria) and speed <= self.criteria.max_speed
        if ok and self.criteria.require_released:
            ok = bool(np.all(robot.touch_forces() < self.criteria.touch_threshold))
        self.held_for = self.held_for + dt if ok else 0.0
        if self.held_for >= self.criteria.hold_time - 1e-9:
            self.success = True
        return self.success


@dataclass(frozen=True)
class StackPlan:
    """The scripted grasp-and-place. Lengths in m, times in s, flexions in [0, 1] per glove channel.

    The hand comes down palm-first over the cup (palm down, fingers forward), closes around the rim
    from outside, lifts it clear of the other cup, carries it over, lowers it until it is nested,
    opens and withdraws.
    """

    palm_quat: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)          # palm frame = world frame: palm down
    grasp_point: tuple[float, ...] = (-0.01, -0.015, -0.012)       # cup rim centre in the palm frame
    approach_height: float = 0.06
    carry_clearance: float = 0.025    # lowest point of the carried cup above the other's rim
    release_above_nest: float = 0.004
    open_flexion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    grasp_flexion: tuple[float, ...] = (0.8, 0.8, 0.8, 0.0, 0.8)
    move_time: float = 1.5
    close_time: float = 1.0
    settle_time: float = 0.3


_WRIST_IN_PALM = np.array([-0.09, 0.0, 0.01])   # WRIST_SITE's position in the palm frame (scene.py)


@dataclass
class StackResult:
    lifted: bool            # the grasped cup left the table with the hand
    lift_height: float      # m, the highest the cup got above its start
    success: bool           # the success check passed
    held_for: float         # s the check held at the end
    time: float             # s of robot time the script took


def _rot(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class ScriptedStacker:
    """Runs a StackPlan on any RobotBackend. `on_tick(robot)` is called after every control step."""

    def __init__(self, robot: RobotBackend, plan: StackPlan = StackPlan(), cup: CupGeometry = CupGeometry(),
                 on_tick: Tick | None = None):
        self.robot, self.plan, self.cup, self.on_tick = robot, plan, cup, on_tick
        self.quat = np.asarray(plan.palm_quat, float)
        self._offset = _rot(self.quat) @ (np.asarray(plan.grasp_point) - _WRIST_IN_PALM)
        self._flexion = np.asarray(plan.open_flexion, float)

    # primitives ---------------------------------------------------------------------------
    def tick(self) -> None:
        self.robot.step()
        if self.on_tick is not None:
            self.on_tick(self.robot)

    def wrist_for(self, rim_centre: np.ndarray) -> np.ndarray:
        """Wrist target that puts the plan's grasp point at a cup-rim centre."""
        return np.asarray(rim_centre, float) - self._offset

    def move_wrist(self, target: np.ndarray, duration: float) -> None:
        """Minimum-jerk straight line of the wrist to `target`, IK at every control tick."""
        start = self.robot.site_pose(WRIST_SITE)[0]
        n = max(1, int(round(duration / self.robot.control_period)))
        for i in range(1, n + 1):
            s = i / n
            s = s * s * s * (10 - 15 * s + 6 * s * s)
            self.robot.set_wrist_target(start + s * (target - start), self.quat, WRIST_SITE)
            self.tick()

    def move_hand(self, flexion: np.ndarray, duration: float) -> None:
        """Close or open the hand through the glove profile, linearly in flexion."""
        start, flexion = self._flexion, np.asarray(flexion, float)
        n = max(1, int(round(duration / self.robot.control_period)))
        for i in range(1, n + 1):
            self._flexion = start + (i / n) * (flexion - start)
            self.robot.set_joint_targets(hand_targets(self._flexion), HAND_JOINTS)
            self.tick()

    def hold(self, duration: float) -> None:
        for _ in range(int(round(duration / self.robot.control_period))):
            self.tick()

    # the task -----------------------------------------------------------------------------
    def grasp(self, cup_name: str = "cup_a") -> tuple[bool, float]:
        """Pick the cup up; returns (lifted, lift height in m)."""
        p, cup = self.plan, self.cup
        start = self.robot.object_pose(cup_name)[0]
        rim = start + [0, 0, cup.height]
        self.move_hand(p.open_flexion, 0.2)
        self.move_wrist(self.wrist_for(rim + [0, 0, p.approach_height]), p.move_time)
        self.move_wrist(self.wrist_for(rim), p.move_time * 0.7)
        self.move_hand(p.grasp_flexion, p.close_time)
        # lift so the cup's bottom clears the other cup's rim
        lift = cup.height + p.carry_clearance
        self.move_wrist(self.robot.site_pose(WRIST_SITE)[0] + [0, 0, lift], p.move_time)
        self.hold(p.settle_time)
        height = float(self.robot.object_pose(cup_name)[0][2] - start[2])
        return height > 0.8 * lift, height

    def place(self, cup_name: str = "cup_a", onto: str = "cup_b") -> None:
        """Carry the held cup over `onto`, lower it in until nested, let go and withdraw."""
        p, cup = self.plan, self.cup
        target_base = self.robot.object_pose(onto)[0]
        # Re-plan from the measured cup pose: where the cup sits in the hand now.
        held = self.robot.object_pose(cup_name)[0]
        wrist = self.robot.site_pose(WRIST_SITE)[0]
        cup_from_wrist = held - wrist
        over = target_base + [0, 0, cup.height + p.carry_clearance]
        self.move_wrist(over - cup_from_wrist, p.move_time)
        self.hold(p.settle_time)
        # correct the residual offset once more before going down
        held = self.robot.object_pose(cup_name)[0]
        wrist = self.robot.site_pose(WRIST_SITE)[0]
        cup_from_wrist = held - wrist
        down = target_base + [0, 0, cup.nest_height + p.release_above_nest]
        self.move_wrist(down - cup_from_wrist, p.move_time)
        self.hold(p.settle_time)
        self.move_hand(p.open_flexion, p.close_time * 0.6)
        self.move_wrist(self.robot.site_pose(WRIST_SITE)[0] + [0, 0, p.approach_height], p.move_time * 0.7)

    def run(self, upper: str = "cup_a", lower: str = "cup_b",
            criteria: StackingCriteria = StackingCriteria()) -> StackResult:
        """Grasp `upper`, stack it into `lower`, then watch the success check (up to hold time + 2 s)."""
        t0 = self.robot.time
        lifted, height = self.grasp(upper)
        check = StackingCheck(self.cup, upper, lower, criteria)
        if lifted:
            self.place(upper, lower)
            for _ in range(int(round((criteria.hold_time + 2.0) / self.robot.control_period))):
                self.tick()
                if check.update(self.robot):
                    break
        return StackResult(lifted, height, check.success, check.held_for, self.robot.time - t0)


def scripted_stack(robot: RobotBackend, plan: StackPlan = StackPlan(), on_tick: Tick | None = None,
                   cup: CupGeometry | None = None) -> StackResult:
    """Pick up cup_a and stack it into cup_b; the one call a demo needs.

    `on_tick(robot)` runs after every 200 Hz control step (record frames or a demonstration there).
    """
    if cup is None:
        cup = getattr(getattr(robot, "config", None), "cup", CupGeometry())
    return ScriptedStacker(robot, plan, cup, on_tick).run()
