"""The robot's arm in pybullet: position motors, pybullet's inverse kinematics, a suction cup.

The arm is four revolute joints in the URDF (a yaw on the mast, then shoulder, elbow and wrist
pitch) ending in a suction cup. :meth:`PybulletArm.reach` solves the shoulder and elbow with
``calculateInverseKinematics`` for the wrist, and sets the wrist so the cup points straight
down. The suction holds only through contact, as Ravens models it: while it is on, a fruit the
cup touches is fixed to the cup where it touches; nothing is held at a distance, and a seal
under more than ``seal_n`` newtons breaks and lets the fruit fall.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim_world._pybullet import pybullet
from sim_world.interface import ArmState

ARM_JOINTS = ("arm_yaw_joint", "shoulder_joint", "elbow_joint", "wrist_joint")
WRIST_LINK = "wrist_link"
CUP_LINK = "suction_cup"
TIP_LINK = "suction_tip"
TIP_BELOW_WRIST_M = 0.08
"""From the wrist joint to the cup's face (the wrist link and the cup, as in the URDF)."""
ARM_LINKS = ("arm_yaw_link", "upper_arm", "forearm", WRIST_LINK, CUP_LINK, TIP_LINK)
STOW_TIP_M = (-0.04, 0.0, 0.30)
"""The stowed cup's face in the base frame: over the tray, behind the camera's view."""


@dataclass(frozen=True)
class ArmConfig:
    """The arm's motors and suction.

    Attributes:
        max_speed_radps: Joint speed limit of the position motors.
        max_torque_nm: Torque limit of each motor.
        reach_tolerance_m: A solution whose wrist misses the target by more is out of reach.
        moving_radps: A joint faster than this is moving.
        seal_n: A held fruit pulled harder than this falls (the seal breaks).
    """

    max_speed_radps: float = 1.2
    max_torque_nm: float = 25.0
    reach_tolerance_m: float = 0.01
    moving_radps: float = 0.03
    seal_n: float = 25.0


class PybulletArm:
    """The arm of a :class:`sim_world.robot.PybulletRobot` (made by it).

    Args:
        client: The world's BulletClient.
        body: The robot's body id.
        joints: The robot's joint indices by URDF name.
        links: The robot's link indices by URDF name.
        clock: Callable returning the simulated time.
        config: Motors and suction.

    Raises:
        ValueError: If the URDF lacks an arm joint or link.
    """

    def __init__(self, client: Any, body: int, joints: dict[str, int], links: dict[str, int],
                 clock: Callable[[], float], config: ArmConfig | None = None) -> None:
        self._p, self.body, self._clock = client, body, clock
        self.config = config or ArmConfig()
        try:
            self._joints = [joints[name] for name in ARM_JOINTS]
            self._wrist, self._cup, self._tip = links[WRIST_LINK], links[CUP_LINK], links[TIP_LINK]
        except KeyError as e:
            raise ValueError(f"robot URDF lacks {e.args[0]!r}; the arm needs joints "
                             f"{', '.join(ARM_JOINTS)} and links {WRIST_LINK}, {CUP_LINK}, "
                             f"{TIP_LINK}") from e
        movable = [j for j in range(client.getNumJoints(body))
                   if client.getJointInfo(body, j)[3] > -1]
        self._dof = [movable.index(j) for j in self._joints]  # where IK puts each arm joint
        info = [client.getJointInfo(body, j) for j in movable]
        self._lower = [i[8] if i[8] < i[9] else -math.pi for i in info]
        self._upper = [i[9] if i[8] < i[9] else math.pi for i in info]
        self.links = frozenset(links[name] for name in ARM_LINKS)
        self._inertial = client.getDynamicsInfo(body, -1)[3:5]
        self.suction_on = False
        self.held: tuple[int, int] | None = None
        """(fruit body, constraint) while the cup holds a fruit (world-side)."""
        self._target = self.stow_angles()
        for joint, angle in zip(self._joints, self._target, strict=True):
            client.resetJointState(body, joint, angle)
        self._command()

    # ------------------------------------------------------------------ commands

    def reach(self, x_m: float, y_m: float, z_m: float) -> bool:
        """Aim the cup's face at a base-frame point, pointing down; False if out of reach."""
        angles = self._solve((x_m, y_m, z_m))
        if angles is None:
            return False
        self._target = angles
        self._command()
        return True

    def stow(self) -> None:
        """Fold back over the tray."""
        self._target = self.stow_angles()
        self._command()

    def set_suction(self, on: bool) -> None:
        """Suction on or off; off lets go of what is held."""
        self.suction_on = on
        if not on:
            self.release()

    def state(self) -> ArmState:
        """The arm's sensors: the tip by forward kinematics, motion, contact, vacuum."""
        states = self._p.getJointStates(self.body, self._joints)
        moving = any(abs(s[1]) > self.config.moving_radps for s in states)
        tip = self._p.getLinkState(self.body, self._tip, computeForwardKinematics=True)[4]
        touching = any(c[1] == self.body and c[3] == self._cup and c[2] != self.body
                       for c in self._p.getContactPoints(bodyA=self.body, linkIndexA=self._cup))
        return ArmState(self.to_base(tip), moving, touching or self.held is not None,
                        self.held is not None, float(self._clock()))

    # ------------------------------------------------------------------ world-side

    def stow_angles(self) -> list[float]:
        """Joint angles of the stowed arm (analytic, in the arm's vertical plane)."""
        return self._planar(STOW_TIP_M)

    def touched(self, candidates: set[int]) -> int | None:
        """The first of ``candidates`` (bodies) the cup touches now, or None."""
        for c in self._p.getContactPoints(bodyA=self.body, linkIndexA=self._cup):
            if int(c[2]) in candidates:
                return int(c[2])
        return None

    def attach(self, fruit: int) -> None:
        """Fix a touching fruit to the cup where it is (the suction's seal)."""
        cup_pos, cup_orn = self._p.getLinkState(self.body, self._cup)[:2]
        fruit_pos, fruit_orn = self._p.getBasePositionAndOrientation(fruit)
        inv_pos, inv_orn = self._p.invertTransform(cup_pos, cup_orn)
        rel_pos, rel_orn = self._p.multiplyTransforms(inv_pos, inv_orn, fruit_pos, fruit_orn)
        constraint = self._p.createConstraint(
            self.body, self._cup, fruit, -1, pybullet.JOINT_FIXED, (0, 0, 0),
            parentFramePosition=rel_pos, childFramePosition=(0, 0, 0),
            parentFrameOrientation=rel_orn)
        self._p.changeConstraint(constraint, maxForce=4 * self.config.seal_n)
        # The arm's links are boxes thicker than an arm's tubes: a held fruit passes them.
        for link in self.links:
            self._p.setCollisionFilterPair(self.body, fruit, link, -1, 0)
        self.held = (fruit, constraint)

    def release(self) -> int | None:
        """Let go of the held fruit; returns its body, or None."""
        if self.held is None:
            return None
        fruit, constraint = self.held
        self._p.removeConstraint(constraint)
        for link in self.links:
            self._p.setCollisionFilterPair(self.body, fruit, link, -1, 1)
        self.held = None
        return fruit

    def seal_force_n(self) -> float:
        """The force on the held fruit's seal now (0 holding nothing)."""
        if self.held is None:
            return 0.0
        return float(np.linalg.norm(self._p.getConstraintState(self.held[1])[:3]))

    def to_base(self, world_xyz: Any) -> tuple[float, float, float]:
        """A world point in the base frame (base_link, on the floor)."""
        pos, orn = self._base_pose()
        inv_pos, inv_orn = self._p.invertTransform(pos, orn)
        x, y, z = self._p.multiplyTransforms(inv_pos, inv_orn, world_xyz, (0, 0, 0, 1))[0]
        return float(x), float(y), float(z)

    # ------------------------------------------------------------------ internals

    def _base_pose(self) -> tuple[Any, Any]:
        com_pos, com_orn = self._p.getBasePositionAndOrientation(self.body)
        inv_pos, inv_orn = self._p.invertTransform(*self._inertial)
        return self._p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)

    def _command(self) -> None:
        cfg = self.config
        for joint, angle in zip(self._joints, self._target, strict=True):
            self._p.setJointMotorControl2(self.body, joint, pybullet.POSITION_CONTROL,
                                          targetPosition=angle, force=cfg.max_torque_nm,
                                          maxVelocity=cfg.max_speed_radps)

    def _solve(self, tip_base: tuple[float, float, float]) -> list[float] | None:
        """Solve with pybullet's IK for the wrist over the tip, from the arching seed.

        None where it misses.

        pybullet iterates from the body's joint state, so the arm is set to the seed for the
        solve and put back as it was (angles and speeds) before any physics step.
        """
        seed = self._planar(tip_base)
        if not seed:
            return None
        pos, orn = self._base_pose()
        wrist_base = (tip_base[0], tip_base[1], tip_base[2] + TIP_BELOW_WRIST_M)
        wrist_world = self._p.multiplyTransforms(pos, orn, wrist_base, (0, 0, 0, 1))[0]
        was = self._p.getJointStates(self.body, self._joints)
        for joint, angle in zip(self._joints, seed, strict=True):
            self._p.resetJointState(self.body, joint, angle)
        solution = self._p.calculateInverseKinematics(
            self.body, self._wrist, wrist_world, maxNumIterations=200, residualThreshold=1e-5)
        for joint, state in zip(self._joints, was, strict=True):
            self._p.resetJointState(self.body, joint, state[0], state[1])
        yaw, shoulder, elbow = (_wrap(float(solution[d])) for d in self._dof[:3])
        angles = [yaw, shoulder, elbow, _wrap(math.pi / 2 - shoulder - elbow)]
        if _planar_miss_m((yaw, shoulder, elbow), wrist_base) > self.config.reach_tolerance_m:
            return None
        limits = zip(angles, (self._lower[d] for d in self._dof),
                     (self._upper[d] for d in self._dof), strict=True)
        return angles if all(lo <= a <= hi for a, lo, hi in limits) else None

    def _planar(self, tip_base: tuple[float, float, float]) -> list[float]:
        """Closed-form angles, elbow up, for a tip in the base frame; [] if out of reach."""
        wx, wy, wz = (tip_base[0] - SHOULDER_M[0], tip_base[1] - SHOULDER_M[1],
                      tip_base[2] + TIP_BELOW_WRIST_M - SHOULDER_M[2])
        yaw = math.atan2(wy, wx) if math.hypot(wx, wy) > 1e-6 else 0.0
        r = math.hypot(wx, wy)
        if wx < 0:  # behind the shoulder: reach back over it, yaw straight
            yaw, r = 0.0, -r
        d = math.hypot(r, wz)
        if not abs(UPPER_M - FORE_M) < d < UPPER_M + FORE_M:
            return []
        down = math.atan2(-wz, r)  # pitch is positive downwards
        bend = math.acos(max(-1.0, min(1.0, (d * d - UPPER_M**2 - FORE_M**2)
                                       / (2 * UPPER_M * FORE_M))))
        branches = []
        for elbow in (bend, -bend):
            shoulder = down - math.atan2(FORE_M * math.sin(elbow),
                                         UPPER_M + FORE_M * math.cos(elbow))
            branches.append((-math.sin(shoulder), _wrap(shoulder), elbow))
        _, shoulder, elbow = max(branches)  # the elbow higher: the arm arches over
        return [yaw, shoulder, elbow, _wrap(math.pi / 2 - shoulder - elbow)]

SHOULDER_M = (0.14, 0.0, 0.5)
"""The yaw and shoulder joints in the base frame (the URDF's arm_yaw_joint)."""
UPPER_M = 0.32
FORE_M = 0.32


def _planar_miss_m(angles: tuple[float, float, float], wrist_base: tuple[float, float, float]
                   ) -> float:
    """How far the wrist of (yaw, shoulder, elbow) lies from ``wrist_base`` (forward kinematics)."""
    yaw, shoulder, elbow = angles
    r = UPPER_M * math.cos(shoulder) + FORE_M * math.cos(shoulder + elbow)
    z = SHOULDER_M[2] - UPPER_M * math.sin(shoulder) - FORE_M * math.sin(shoulder + elbow)
    x, y = SHOULDER_M[0] + r * math.cos(yaw), SHOULDER_M[1] + r * math.sin(yaw)
    return math.dist((x, y, z), wrist_base)


def _wrap(angle_rad: float) -> float:
    return math.remainder(angle_rad, math.tau)
