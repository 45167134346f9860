"""Plans one push cycle of the iiwa: pusher poses in B, then joint positions by IK.

A cycle (times after the latch, as the scripted pusher's, so the pile sees the same
contact phase): a joint-space approach (rest to rest) from the camera-clear home
posture to above the push start; lower, push along theta for the effective length at
constant speed, lift (these three exactly :meth:`PushCycle.pose`); a joint-space retreat
to home; hold.

The contact phase's joint positions come from Drake's ``InverseKinematics`` at
waypoints every ``dt_contact`` s, each seeded with and drawn towards the previous
solution, joined by a shape-preserving cubic in joint space. The bar stays *flat*: its bottom edge is level
and along the bar; the tool may pitch about that edge by up to ``max_pitch`` (a vertical
tool leaves no reach margin over a 0.5 m board). The bar is symmetric, so its heading is
taken as theta or theta + pi, whichever the arm reaches with less joint motion.

A push is *unreachable* when some waypoint has no IK solution within the joint limits,
or the joint path would exceed a velocity limit; the planner says which, and the caller
reports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve
from pydrake.trajectories import PiecewisePolynomial

from ..pile.actions import effective_length
from ..pile.params import PileParams
from ..pile.push_cycle import PushCycle
from ..pile.state import PusherPose, wrap_angle
from .config import ArmPushCycle


@dataclass
class PushPlan:
    """One cycle's joint trajectory (times after the latch) and what it was planned for."""

    action: np.ndarray | None
    heading: float
    trajectory: PiecewisePolynomial
    reachable: bool = True
    reason: str = ""
    ik_solves: int = 0

    def q(self, tau: float) -> np.ndarray:
        t = min(max(tau, self.trajectory.start_time()), self.trajectory.end_time())
        return self.trajectory.value(t).ravel()

    def v(self, tau: float) -> np.ndarray:
        return self._derivative(tau, 1)

    def a(self, tau: float) -> np.ndarray:
        return self._derivative(tau, 2)

    def _derivative(self, tau: float, order: int) -> np.ndarray:
        if tau <= self.trajectory.start_time() or tau >= self.trajectory.end_time():
            return np.zeros(self.trajectory.rows())
        return self.trajectory.EvalDerivative(tau, order).ravel()


def hold_plan(q: np.ndarray, heading: float, action=None, reason: str = "") -> PushPlan:
    q = np.asarray(q, dtype=float).reshape(-1, 1)
    return PushPlan(action, heading, PiecewisePolynomial(q), reachable=not reason, reason=reason)


class ArmPushPlanner:
    """IK-based planner for one push cycle on the arm-and-tool ``plant`` (finalised, arm
    base at its world origin), with the board at ``X_WB``."""

    def __init__(
        self,
        plant,
        pusher_frame,
        X_WB: RigidTransform,
        cycle: PushCycle,
        arm_cycle: ArmPushCycle,
        pile_params: PileParams,
    ):
        arm_cycle.validate()
        self.plant = plant
        self.P = pusher_frame
        self.X_WB = RigidTransform(X_WB)
        self.cycle = cycle
        self.arm_cycle = arm_cycle
        self.pile_params = pile_params
        self.q_lower = plant.GetPositionLowerLimits()
        self.q_upper = plant.GetPositionUpperLimits()
        self.v_limit = plant.GetVelocityUpperLimits()
        # Elbow up, wrist over the board's near half, tool down: the IK's anchor, so every
        # push starts from the same family of configurations.
        self.q_nominal = np.array(arm_cycle.nominal_posture, dtype=float)
        self.q_home = self.home_configuration()

    # --- poses -------------------------------------------------------------------------
    def home_pose(self, heading: float) -> PusherPose:
        x, y, z = self.arm_cycle.home
        return PusherPose(x, y, heading, z)

    def pose(self, action, heading: float, tau: float) -> PusherPose:
        """The commanded pusher pose in B ``tau`` s after the latch, during the contact
        phase (``approach_time <= tau <= lift_end``): the scripted bar's
        (:meth:`PushCycle.pose`) with the bar heading ``heading`` (theta or theta + pi).
        Outside it the arm moves in joint space and has no Cartesian command."""
        p = self.cycle.pose(action, self.home_pose(heading), tau, self.pile_params)
        return PusherPose(p.x, p.y, heading, p.z)

    def lift_end(self, action) -> float:
        length = effective_length(action, self.pile_params.board, self.pile_params.bar_width, self.cycle.rim_margin)
        return self.cycle.push_start + length / self.cycle.speed + self.cycle.lift_time

    def X_WP(self, pose: PusherPose) -> RigidTransform:
        """The level pusher frame of ``pose`` in W (the commanded pose, zero pitch)."""
        return self.X_WB @ RigidTransform(RotationMatrix.MakeZRotation(pose.theta), [pose.x, pose.y, pose.z])

    def contact_times(self, action) -> np.ndarray:
        """IK waypoint times: every ``dt_contact`` s from the approach's end to the lift's."""
        start, end = self.cycle.approach_time, self.lift_end(action)
        return np.linspace(start, end, max(2, int(np.ceil((end - start) / self.arm_cycle.dt_contact)) + 1))

    # --- IK ------------------------------------------------------------------------------
    def solve_ik(self, pose: PusherPose, q_seed: np.ndarray, weight: float = 1.0):
        """Joint positions putting P at ``pose`` (bar flat, pitch <= max_pitch), near
        ``q_seed``; None when IK finds none within the joint limits."""
        plant, W = self.plant, self.plant.world_frame()
        X = self.X_WP(pose)
        p = X.translation()
        tol = self.arm_cycle.position_tolerance
        ik = InverseKinematics(plant, with_joint_limits=False)
        ik.AddPositionConstraint(self.P, np.zeros(3), W, p - tol, p + tol)
        ik.AddAngleBetweenVectorsConstraint(self.P, [0.0, 1.0, 0.0], W, X.rotation().col(1), 0.0, 1e-3)
        ik.AddAngleBetweenVectorsConstraint(
            self.P, [0.0, 0.0, 1.0], W, self.X_WB.rotation().col(2), 0.0, self.arm_cycle.max_pitch
        )
        prog = ik.get_mutable_prog()
        q = ik.q()
        # The joint limits less a margin, so the tracked arm never touches a limit.
        prog.AddBoundingBoxConstraint(
            self.q_lower + self.arm_cycle.joint_margin, self.q_upper - self.arm_cycle.joint_margin, q
        )
        prog.AddQuadraticErrorCost(weight * np.eye(len(q_seed)), q_seed, q)
        prog.SetInitialGuess(q, q_seed)
        result = Solve(prog)
        if not result.is_success():
            return None
        return np.clip(result.GetSolution(q), self.q_lower, self.q_upper)

    def plan(self, action, q_start, start_heading: float = 0.0, accept=None) -> PushPlan:
        """The joint trajectory of one push cycle from ``q_start`` (the arm at rest).

        Free motions (approach to above the start, retreat to ``q_home``) are smooth
        joint-space moves; the contact phase (lower, push, lift) follows the Cartesian path
        through IK waypoints. Of the two bar headings the one with the lower peak joint
        speed is taken. Unreachable pushes come back as a hold at ``q_start`` with
        ``reachable=False`` and the reason. ``accept(trajectory)``, when given, is one more
        check a plan must pass (None, or why not): against a real arm, the safety layer's."""
        action = np.asarray(action, dtype=float)
        q_start = np.asarray(q_start, dtype=float)
        lift_end = self.lift_end(action)
        contact = self.contact_times(action)
        reasons, best, solves = [], None, 0
        # Two bar headings (the bar is symmetric) x two anchors for the first IK (the
        # nominal posture, the current one): the feasible plan of least peak joint speed.
        for heading in (float(wrap_angle(action[2])), float(wrap_angle(action[2] + np.pi))):
            for seed in (self.q_nominal, q_start):
                qs = []
                for tau in contact:
                    q = self.solve_ik(
                        self.pose(action, heading, float(tau)), qs[-1] if qs else seed, weight=1.0 if qs else 0.1
                    )
                    solves += 1
                    if q is None:
                        pose = self.pose(action, heading, float(tau))
                        reasons.append(
                            f"heading {heading:+.2f}: no IK solution at tau={tau:.2f} s "
                            f"(bar at x={pose.x:+.3f}, y={pose.y:+.3f}, z={pose.z:.3f} m in B)"
                        )
                        break
                    qs.append(q)
                else:
                    traj = self._join(q_start, np.array(qs), contact, lift_end)
                    speed = self.max_speed_ratio(traj)
                    if speed > 1.0:
                        reasons.append(f"heading {heading:+.2f}: the joint path needs {speed:.2f}x a velocity limit")
                    elif best is None or speed < best[0]:
                        refused = accept(traj) if accept is not None else None
                        if refused:
                            reasons.append(f"heading {heading:+.2f}: {refused}")
                            continue
                        best = (speed, PushPlan(action, heading, traj, True, "", 0))
                        if speed < 0.8:
                            break  # comfortably within the limits: no need to try more
            if best is not None and best[0] < 0.8:
                break
        if best is not None:
            best[1].ik_solves = solves
            return best[1]
        plan = hold_plan(q_start, start_heading, action, "; ".join(reasons))
        plan.ik_solves = solves
        return plan

    def _join(self, q_start, q_contact, contact_taus, lift_end) -> PiecewisePolynomial:
        """Approach (rest to rest, cubic) + contact waypoints (shape-preserving cubic) +
        retreat to home (rest to rest, cubic), one trajectory in time after the latch."""
        c, a = self.cycle, self.arm_cycle
        zero = np.zeros((len(q_start), 1))
        approach = PiecewisePolynomial.CubicHermite(
            [0.0, c.approach_time], np.column_stack([q_start, q_contact[0]]), np.hstack([zero, zero])
        )
        contact = PiecewisePolynomial.CubicShapePreserving(contact_taus, q_contact.T, zero_end_point_derivatives=True)
        retreat = PiecewisePolynomial.CubicHermite(
            [lift_end, lift_end + a.retreat_time],
            np.column_stack([q_contact[-1], self.q_home]),
            np.hstack([zero, zero]),
        )
        approach.ConcatenateInTime(contact)
        approach.ConcatenateInTime(retreat)
        return approach

    def max_speed_ratio(self, traj: PiecewisePolynomial, samples: int = 400) -> float:
        ts = np.linspace(traj.start_time(), traj.end_time(), samples)
        v = np.abs(np.column_stack([traj.EvalDerivative(t, 1).ravel() for t in ts]))
        return float(np.max(v / self.v_limit[:, None]))

    def home_configuration(self, heading: float = 0.0) -> np.ndarray:
        """Joint positions with the bar at the home pose, near the nominal posture."""
        q = self.solve_ik(self.home_pose(heading), self.q_nominal, weight=0.01)
        if q is None:
            raise ValueError(f"the arm cannot reach its home pose {self.arm_cycle.home} (B)")
        return q
