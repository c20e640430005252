"""Resolved-rate control of two arms as an absolute and a relative frame (seed
``000_d62a6d0bedc103ee.txt``: "Absolute and relative Jacobian matrices are used for inverse
kinematics to obtain joint angles for both arms simultaneously", after Nemec, Likar, Gams, Ude
2017).

Every control step, for each environment, the stacked Jacobian ``J = [J_a; J_r]`` of the two
TCPs (``J_a = (J_1 + J_2) / 2``, ``J_r = J_2 - J_1`` in the world frame, over the joints of
both arms) maps joint velocities to the absolute frame's and the relative frame's twists. The
commanded twist is the feed-forward velocity of the absolute target plus a proportional
correction of the absolute pose and of the relative posture (held fixed); the joint velocities
are the damped least-squares solution, the relative rows weighted above the absolute ones (the
posture between the grippers has priority). Joint speeds and accelerations are then limited
to the arm's datasheet values by scaling the whole joint-velocity vector (its direction, and
so the TCP path, is kept), and the joints are integrated.

Written by hand rather than with mink's QP tasks (:mod:`clothlab.robots.ik`) because it runs
every frame for every environment of a batch (a small dense solve, no QP) and
is exactly the seed's formulation; :class:`clothlab.robots.ik.AbsoluteRelativeTask` is the
same task for mink's solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from clothlab.checks import require_fields
from clothlab.robots.scene import RobotScene


@dataclass(frozen=True)
class BimanualGains:
    """Gains of the resolved-rate controller.

    Attributes:
        position_gain: Proportional gain on the position errors [1/s].
        rotation_gain: Proportional gain on the orientation errors [1/s].
        relative_weight: Weight of the relative rows over the absolute ones [-].
        damping: Damping of the least-squares solve [-] (in units of the weighted twist).
        braking_acceleration: The position corrections are capped at the speed from which
            the TCPs can stop at this deceleration before the target, ``sqrt(2 a |e|)``
            [m/s^2]: with the joints' acceleration limits a plain proportional correction
            overshoots and the lag grows into an oscillation.
    """

    position_gain: float = 20.0
    rotation_gain: float = 10.0
    relative_weight: float = 4.0
    damping: float = 0.02
    braking_acceleration: float = 1.5

    def __post_init__(self) -> None:
        require_fields(
            self,
            positive=(
                "position_gain",
                "rotation_gain",
                "relative_weight",
                "damping",
                "braking_acceleration",
            ),
        )

    def correction(self, error: np.ndarray) -> np.ndarray:
        """Corrective velocity of a position error [m] -> [m/s], shape (3,): the
        proportional correction, capped at the braking speed."""
        size = float(np.linalg.norm(error))
        if size == 0.0:
            return np.zeros(3)
        speed = min(self.position_gain * size, np.sqrt(2.0 * self.braking_acceleration * size))
        return error * (speed / size)


def _rotation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector taking ``current`` to ``target`` (small-angle form of the log map,
    exact in direction), shape (3,)."""
    delta = target @ current.T
    return 0.5 * np.array(
        [delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], delta[1, 0] - delta[0, 1]]
    )


class BimanualController:
    """Drives the joints of two arms of a robot scene so that their TCPs' absolute frame
    follows a target while their relative posture stays fixed.

    Args:
        scene: The robot scene (one model for every environment).
        first: Arm of the first TCP.
        second: Arm of the second TCP.
        gains: Controller gains.
    """

    def __init__(
        self,
        scene: RobotScene,
        first: str = "left",
        second: str = "right",
        gains: BimanualGains | None = None,
    ) -> None:
        self.scene, self.gains = scene, gains or BimanualGains()
        model = scene.model
        arms = [scene.arm(first), scene.arm(second)]
        self.sites = [a.tcp_site for a in arms]
        self.qpos = np.concatenate([a.qpos for a in arms])
        joint_of_qpos = {int(model.jnt_qposadr[j]): j for j in range(model.njnt)}
        self.dofs = np.array([model.jnt_dofadr[joint_of_qpos[int(q)]] for q in self.qpos])
        self.max_speed = np.concatenate([np.full(len(a.qpos), a.spec.max_speed) for a in arms])
        self.max_acceleration = np.concatenate(
            [np.full(len(a.qpos), a.spec.max_acceleration) for a in arms]
        )
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        weight = np.ones(12)
        weight[6:] = self.gains.relative_weight
        self._weight = weight

    def tcp_poses(self, data: mujoco.MjData) -> tuple[np.ndarray, ...]:
        """Positions [m] and rotation matrices of both TCPs: ``(p1, R1, p2, R2)``."""
        (s1, s2) = self.sites
        return (
            data.site_xpos[s1].copy(),
            data.site_xmat[s1].reshape(3, 3).copy(),
            data.site_xpos[s2].copy(),
            data.site_xmat[s2].reshape(3, 3).copy(),
        )

    def _jacobian(self, data: mujoco.MjData) -> np.ndarray:
        """World-frame Jacobians of both TCPs over the two arms' joints, stacked as
        ``[J_a; J_r]``, shape (12, n)."""
        model = self.scene.model
        blocks = []
        for site in self.sites:
            mujoco.mj_jacSite(model, data, self._jacp, self._jacr, site)
            blocks.append(np.vstack([self._jacp[:, self.dofs], self._jacr[:, self.dofs]]))
        j1, j2 = blocks
        return np.vstack([0.5 * (j1 + j2), j2 - j1])

    def command(
        self,
        data: mujoco.MjData,
        absolute_target: np.ndarray,
        absolute_velocity: np.ndarray,
        rotations: tuple[np.ndarray, np.ndarray],
        relative_target: np.ndarray,
        previous: np.ndarray | None = None,
        dt: float | None = None,
        floor: float | None = None,
    ) -> np.ndarray:
        """Joint velocities [rad/s], shape (n,), that move the absolute frame towards
        ``absolute_target`` [m] (feed-forward ``absolute_velocity`` [m/s]) with the TCP
        orientations ``rotations`` and the relative position ``relative_target`` [m] (second
        minus first). ``data`` must hold the current joints with kinematics and
        ``mj_comPos`` computed.

        With ``previous`` (the last command) and ``dt`` [s] the damped least-squares solution
        is scaled into the speed and acceleration limits (:meth:`limit`), and then the
        posture rows (orientations and relative position) are solved again on top of it:
        when the arms cannot keep up, the absolute motion lags and the grippers keep their
        distance (the posture correction is small; joint speeds are clipped again after it).

        With ``floor`` [m] the absolute frame's downward speed is capped at the speed from
        which it can stop at ``braking_acceleration`` above that height (a virtual floor
        the TCPs do not cross even when the target drops faster than the arms can brake);
        like the posture, the cap is enforced after the acceleration limits.
        """
        p1, r1, p2, r2 = self.tcp_poses(data)
        g = self.gains
        e1 = _rotation_error(rotations[0], r1)
        e2 = _rotation_error(rotations[1], r2)
        twist = np.concatenate(
            [
                absolute_velocity + g.correction(absolute_target - 0.5 * (p1 + p2)),
                g.rotation_gain * 0.5 * (e1 + e2),
                g.correction(relative_target - (p2 - p1)),
                g.rotation_gain * (e2 - e1),
            ]
        )
        descent = -np.inf
        if floor is not None:
            height = max(0.5 * (p1[2] + p2[2]) - floor, 0.0)
            descent = -np.sqrt(2.0 * g.braking_acceleration * height)
            twist[2] = max(twist[2], descent)
        jacobian = self._jacobian(data) * self._weight[:, None]
        twist = twist * self._weight
        normal = jacobian @ jacobian.T + g.damping**2 * np.eye(12)
        velocity = jacobian.T @ np.linalg.solve(normal, twist)
        if previous is None or dt is None:
            return velocity
        velocity = self.limit(velocity, previous, dt)
        posture = jacobian[3:]
        residual = twist[3:] - posture @ velocity
        normal = posture @ posture.T + g.damping**2 * np.eye(9)
        velocity = velocity + posture.T @ np.linalg.solve(normal, residual)
        vertical = jacobian[2]  # the absolute frame's z row (weight 1)
        sinking = descent - vertical @ velocity
        if sinking > 0.0:  # the floor has priority over the acceleration limits too
            velocity = velocity + vertical * sinking / (vertical @ vertical + g.damping**2)
        return np.clip(velocity, -self.max_speed, self.max_speed)

    def limit(self, velocity: np.ndarray, previous: np.ndarray, dt: float) -> np.ndarray:
        """``velocity`` [rad/s] scaled so that no joint exceeds its speed limit and the change
        from ``previous`` no joint's acceleration limit over ``dt`` [s] (uniform scaling keeps
        the direction of each), shape (n,)."""
        speed = np.max(np.abs(velocity) / self.max_speed)
        if speed > 1.0:
            velocity = velocity / speed
        change = velocity - previous
        rate = np.max(np.abs(change) / (self.max_acceleration * dt))
        if rate > 1.0:
            velocity = previous + change / rate
        return velocity
