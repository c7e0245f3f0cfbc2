"""The studies beyond the original one: force feedback, generalization, variance-aware gains.

1. Force feedback. The original study found that "the force feedback was helpful for grasping the
   cup without deforming it. This needs to be further evaluated." Here the operator's fingers are
   the emulator's closed-loop `Operator` model, reading the very motor PWM the firmware drives from
   the robot's fingertip forces: one operator stops closing when the vibration has lasted its
   reaction time, the other cannot feel it and closes as far as they meant to. Each trial is a
   teleoperated grasp and lift through the real firmware and client; measured are the fingertip
   forces (peak, mean while holding), a crush-force proxy and grasp success.

   Crush proxy: the simulated cup is rigid, so deformation is not simulated; what would deform a
   thin plastic cup is the squeeze, the sum of the fingertip normal forces. `CRUSH_FORCE_N` is the
   squeeze taken as denting such a cup (an assumption, stated in the report); the proxy is the
   impulse of the squeeze above it (N s) and the time spent above it.

2. Generalization. Cup A is moved (a ring of positions at `radius`); the reproduction either tracks
   the unconditioned ProMP mean, or the ProMP conditioned on the arm posture that puts the hand at
   the new grasp point (via points at the approach, the grasp and the lift).

3. Gains. The same reproduction with the controllers' own fixed gains, and with variance-aware
   gains from the ProMP: tracking error and contact forces.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from glove.calibration import Calibration
from glove.promp import ProMP, ViaPoint
from glove.robot.backend import MujocoBackend
from glove.robot.profile import LEARNED_JOINTS
from glove.robot.scene import WRIST_SITE
from glove.robot.task import StackPlan
from glove.teleop import Teleoperator

from .emulated import EmulatedGlove, EmulatedHand
from .operator import ScriptedOperator
from .reproduce import reproduce, variance_aware_gains

CRUSH_FORCE_N = 10.0    # total fingertip squeeze taken as denting a thin plastic cup (assumption)
HOLD_FORCE_N = 0.05     # a fingertip counts as touching above this


@dataclass
class GraspTrial:
    seed: int
    feels: bool
    success: bool            # lifted and still held at the end of the hold
    lift_height_cm: float
    peak_tip_force_N: float  # largest single fingertip force
    peak_squeeze_N: float    # largest total of the fingertip forces
    mean_squeeze_N: float    # mean total while holding the lifted cup
    crush_impulse_Ns: float  # integral of (squeeze - CRUSH_FORCE_N)+
    time_over_crush_s: float
    closed_flexion: float    # how far the operator's fingers closed (mean sensor flexion)
    stopped_on_feel: int     # fingers that stopped because they felt the vibration

    def row(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def grasp_trial(glove: EmulatedGlove, robot: MujocoBackend, calibration: Calibration, seed: int,
                feels: bool, hold_s: float = 1.0) -> GraspTrial:
    """One teleoperated grasp-and-lift through the emulated glove (robot reset first)."""
    robot.reset()
    op = ScriptedOperator(robot, seed=seed)
    duration = op.segment_times()["settle"][1] + hold_s
    clock = glove.clock(robot.control_period)
    hand = EmulatedHand(glove.emu, op.style, feels=feels, seed=seed)
    hand.schedule(op.hand_events, robot.time, glove.emu.time_s + clock.period_ms / 1000.0)
    clock.hooks.append(hand)
    z0 = robot.object_pose("cup_a")[0][2]
    tele = Teleoperator(robot, glove.client, calibration, clock)
    try:
        log = tele.run(duration, op)
    finally:
        clock.close()
        hand.open_all()
    squeeze = log.force.sum(1)
    dt = robot.control_period
    lift_t0 = op.segment_times()["lift"][1]
    holding = log.t - log.t[0] >= lift_t0
    lift = robot.object_pose("cup_a")[0][2] - z0
    cup = robot.config.cup
    held = bool(np.any(robot.touch_forces() > HOLD_FORCE_N))
    success = bool(lift > 0.8 * (cup.height + op.carry_clearance) and held)
    over = np.maximum(squeeze - CRUSH_FORCE_N, 0.0)
    return GraspTrial(
        seed=seed, feels=feels, success=success, lift_height_cm=float(100 * lift),
        peak_tip_force_N=float(log.force.max()), peak_squeeze_N=float(squeeze.max()),
        mean_squeeze_N=float(squeeze[holding].mean()) if holding.any() else float("nan"),
        crush_impulse_Ns=float(over.sum() * dt), time_over_crush_s=float((over > 0).sum() * dt),
        closed_flexion=float(np.mean([f.flexion for f in hand.fingers.values()])),
        stopped_on_feel=int(sum(f.stopped_at_s is not None for f in hand.fingers.values())))


def summarize_trials(trials: list[GraspTrial]) -> dict:
    out = {}
    for feels in (True, False):
        ts = [t for t in trials if t.feels == feels]
        if not ts:
            continue
        key = "with_feedback" if feels else "without_feedback"

        def stat(name):
            v = np.array([getattr(t, name) for t in ts], float)
            return {"mean": round(float(np.nanmean(v)), 3), "std": round(float(np.nanstd(v)), 3),
                    "max": round(float(np.nanmax(v)), 3)}
        out[key] = {
            "trials": len(ts), "success_rate": round(float(np.mean([t.success for t in ts])), 3),
            **{name: stat(name) for name in ("peak_tip_force_N", "peak_squeeze_N", "mean_squeeze_N",
                                              "crush_impulse_Ns", "time_over_crush_s", "closed_flexion")},
        }
    out["crush_force_N"] = CRUSH_FORCE_N
    return out


# -- generalization ---------------------------------------------------------------------------------

def ring_offsets(n: int, radius: float) -> list[tuple[float, float]]:
    """n cup displacements (dx, dy) evenly around a circle of `radius` m."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False) + np.pi / 8
    return [(float(radius * np.cos(x)), float(radius * np.sin(x))) for x in a]


def _wrist_poses(robot: MujocoBackend, plan: StackPlan, operator_geometry) -> dict[str, np.ndarray]:
    """The wrist positions a demonstrator aims at for the cup where it stands in this scene."""
    cup = robot.config.cup
    rim = robot.object_pose("cup_a")[0] + [0, 0, cup.height]
    lift = cup.height + plan.carry_clearance + 0.004   # the demonstrators' mean clearance
    grasp = operator_geometry.wrist_for(rim)
    return {"approach": operator_geometry.wrist_for(rim + [0, 0, plan.approach_height]),
            "grasp": grasp, "lifted": grasp + [0, 0, lift]}


def _arm_postures(robot: MujocoBackend, poses: dict[str, np.ndarray], quat: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for name in ("approach", "grasp", "lifted"):   # in the order the arm gets there (IK warm starts)
        out[name] = robot.solve_wrist_ik(poses[name], quat, WRIST_SITE).q
    return out


def conditioned_promp(promp: ProMP, phases: dict[str, float], nominal: dict[str, np.ndarray],
                      moved: dict[str, np.ndarray], std: float = 1e-3, spacing: float = 0.035) -> ProMP:
    """The ProMP conditioned on reaching the moved cup: arm via points along the reach.

    The demonstrated reach is shifted by the change in arm posture that the IK gives for the moved
    grasp (moved - nominal, so any bias of the IK against the demonstrations cancels): the shift
    grows from nothing at the start of the approach to its full value over the cup, stays through
    the descent, the grasp and the lift, and fades out over the carry (cup B has not moved). Via
    points every `spacing` of phase on that stretch pin the arm joints; the hand joints are left to
    the ProMP's correlations. `phases` maps approach_start, approach, grasp, grasp_end, lifted and
    carry_end to phases.
    """
    d_app = moved["approach"] - nominal["approach"]
    d_grasp = moved["grasp"] - nominal["grasp"]
    d_lift = moved["lifted"] - nominal["lifted"]
    keys = [(phases["approach_start"], np.zeros(7)), (phases["approach"], d_app), (phases["grasp"], d_grasp),
            (phases["grasp_end"], d_grasp), (phases["lifted"], d_lift), (phases["carry_end"], np.zeros(7))]
    kz = np.array([k for k, _ in keys])
    kd = np.array([d for _, d in keys])
    z = np.arange(kz[0] + spacing, kz[-1], spacing)
    mean = promp.mean_trajectory(z)
    vias = []
    for zi, m in zip(z, mean):
        delta = np.array([np.interp(zi, kz, kd[:, j]) for j in range(7)])
        vias.append(ViaPoint(float(zi), m[:7] + delta, list(range(7)), std))
    try:
        return promp.condition_via(vias)
    except ValueError:   # the basis cannot bend that sharply within std: take the plain update
        return promp.condition_via(vias, within_std=False)


def place_replanner(phases: dict[str, float], plan: StackPlan, cup, clearance: float,
                    std: float = 1e-3) -> Callable:
    """A reproduce() replan hook: once the cup is lifted, look where it sits in the hand and condition
    the rest of the ProMP on arm postures that put it over cup B and then down into it (what the
    demonstrator did by eye). The current reference stays as it is, so the arm does not jump."""
    quat = np.asarray(plan.palm_quat, float)

    def replan(robot, promp: ProMP, z_now: float) -> ProMP:
        offset = robot.object_pose("cup_a")[0] - robot.site_pose(WRIST_SITE)[0]
        base = robot.object_pose("cup_b")[0]
        over = base + [0, 0, cup.height + clearance] - offset
        down = base + [0, 0, cup.nest_height + plan.release_above_nest] - offset
        q_over = robot.solve_wrist_ik(over, quat, WRIST_SITE).q
        q_down = robot.solve_wrist_ik(down, quat, WRIST_SITE).q
        now = promp.mean_trajectory(np.array([z_now]))[0][:7]
        arm = list(range(7))
        vias = [ViaPoint(z_now, now, arm, std),
                ViaPoint(phases["carry_end"], q_over, arm, std), ViaPoint(phases["lower"], q_over, arm, std),
                ViaPoint(phases["lower_end"], q_down, arm, std), ViaPoint(phases["open"], q_down, arm, std)]
        try:
            return promp.condition_via(vias)
        except ValueError:
            return promp.condition_via(vias, within_std=False)
    return replan


def generalization_study(promp: ProMP, phases: dict[str, float], offsets: list[tuple[float, float]],
                         base_config, model_cache=None, progress=None, duration_s: float = 15.0) -> list[dict]:
    """Reproduce with cup A displaced by each offset: unconditioned mean vs conditioned ProMP."""
    from .operator import _ScriptedGeometry

    plan = StackPlan()
    quat = np.asarray(plan.palm_quat, float)
    nominal_robot = MujocoBackend(base_config)
    nominal = _arm_postures(nominal_robot, _wrist_poses(nominal_robot, plan, _ScriptedGeometry(nominal_robot, plan,
                                                                                              base_config.cup)), quat)
    rows = []
    for dx, dy in offsets:
        x, y = base_config.cup_a_xy
        cfg = replace(base_config, cup_a_xy=(x + dx, y + dy))
        robot = MujocoBackend(cfg)
        geom = _ScriptedGeometry(robot, plan, cfg.cup)
        moved = _arm_postures(robot, _wrist_poses(robot, plan, geom), quat)
        cond = conditioned_promp(promp, phases, nominal, moved)
        row = {"dx_cm": round(100 * dx, 2), "dy_cm": round(100 * dy, 2)}
        replan = {phases["carry"]: place_replanner(phases, plan, cfg.cup, plan.carry_clearance + 0.004)}
        for name, model in (("mean", promp), ("conditioned", cond)):
            robot.reset()
            rep = reproduce(robot, model, duration_s, replan=replan if name == "conditioned" else None)
            row[name] = rep.success
            row[name + "_lift_cm"] = round(100 * rep.lift_height, 2)
            if progress:
                progress()
        rows.append(row)
    return rows


# -- gains ----------------------------------------------------------------------------------------

def gains_study(promp: ProMP, config, duration_s: float = 15.0, recorder_factory=None) -> dict:
    """Fixed controller gains vs variance-aware gains from the ProMP, same reproduction."""
    out = {}
    runs = {}
    for mode in ("fixed", "variance_aware"):
        robot = MujocoBackend(config)
        n = int(round(duration_s / robot.control_period)) + 1
        k = d = None
        if mode == "variance_aware":
            k, d = variance_aware_gains(promp, robot, n)
        rep = reproduce(robot, promp, duration_s, stiffness=k, damping=d)
        out[mode] = rep.summary()
        runs[mode] = rep
    return {"summary": out, "runs": runs}


def learned_names() -> list[str]:
    return list(LEARNED_JOINTS)
