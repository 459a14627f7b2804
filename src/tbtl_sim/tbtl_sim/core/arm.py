"""A 7-joint arm carries the end-effector: the KUKA LBR iiwa of ``pybullet_data`` behind the same API.

Pure core. :class:`ArticulatedArmWorld` is an :class:`~tbtl_sim.core.physics.ArmWorld` whose
end-effector is the arm's flange (link 7) instead of an ideal point: the same scenes (cup, string,
ball), the same commands (Cartesian accelerations in the x-z task plane) and the same state (the
flange's *measured* position and velocity in ``tbtl_home``), so the policy node, the episode
recorder and the learners run on it unchanged (``PhysicsConfig(arm="iiwa")``, sim-node parameter
``arm``).

Placement: the arm's base is ``ARM_BASE`` (behind the task plane y = 0, below home); at home the
flange is at the task frame's origin, pointing +y, in the joint configuration found by the URDF's
inverse kinematics from ``REST_POSE`` and refined by damped least squares to 1e-9 m.

Controller, every physics step (joint motion by damped least squares):

1. The reference: the commanded acceleration, clamped and integrated exactly as the ideal
   end-effector integrates it (same acceleration, speed and workspace limits): x_r, v_r.
2. The task-space velocity wanted at the flange: v_d = v_r + ``POSITION_GAIN`` (x_r - x) in the
   plane, -``POSITION_GAIN`` y out of it (the plane is held), and w_d = ``ORIENTATION_GAIN`` e_R
   (e_R the rotation vector from the flange's orientation to its home orientation: held).
3. Joint velocities: qdot = J^T (J J^T + lambda^2 I)^-1 [v_d; w_d], J the flange's 6 x 7 Jacobian
   (pybullet ``calculateJacobian``) with its orientation rows (and w_d) weighted by
   ``ORIENTATION_WEIGHT`` (the position gives way last), lambda = ``DAMPING``; then scaled as a
   whole into the URDF's velocity limits and clamped so that q + qdot h stays within its position
   limits.
4. The joints' motors (``VELOCITY_CONTROL``) drive them to qdot with at most the URDF's effort.

The cup of ball-in-cup rides on the flange (moved with it every step, upright: the controller holds
the orientation, and the orientation error is measured); the string pulls at the flange; the arm's
links collide with the ball and the fixed cups, not with the cup it carries. The watchdog's safe
stop (:meth:`ArticulatedArmWorld.brake`) brakes in joint space: every joint's motor to velocity 0 at
its effort limit, the reference following the flange. Per episode the world keeps the tracking
error (flange against reference, 3-D) and the joint extremes.

``ARM_BASE`` and ``ORIENTATION_WEIGHT`` were chosen among 7 placements and 3 weights by the success
of the imitation policies of source variants 0-7 of each family on the arm (not the study's
targets): reach 8/8, throw 1/8, ball-in-cup 6/8, casting 7/8 at these values. Throws need the
workspace's far upper corner at speed, which this arm cannot reach from any placement tried.

The URDF of pybullet_data allows 10 rad/s and 300 N m on every joint; the real LBR iiwa 7 R800
allows 1.7-3.1 rad/s and 40-176 N m, so this arm is faster and stronger than the real one
(``JOINT_LIMIT_SCALE`` scales the URDF's velocity and effort limits; 1 = the URDF as shipped).
"""

from __future__ import annotations

import math

import numpy as np

from tbtl_sim.core.physics import HOME_HEIGHT, ArmWorld, PhysicsConfig, SceneSpec

ARM_URDF = "kuka_iiwa/model.urdf"  # in pybullet_data
ARM_BASE = (0.0, -0.55, HOME_HEIGHT - 0.5)  # m, world: 0.55 m behind the task plane, 0.5 m below home
REST_POSE = (0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0)  # rad, where the home pose's inverse kinematics starts
FLANGE = 6  # link index of lbr_iiwa_link_7
HOME_ORIENTATION_EULER = (-math.pi / 2, 0.0, 0.0)  # the flange's z axis along world +y (towards the plane)
POSITION_GAIN = 60.0  # 1/s, task-space position feedback
ORIENTATION_GAIN = 30.0  # 1/s, orientation feedback
ORIENTATION_WEIGHT = 0.1  # weight of the orientation rows in the least squares (1: as the position rows)
DAMPING = 0.02  # lambda of the damped least squares
JOINT_LIMIT_SCALE = 1.0  # multiplies the URDF's velocity and effort limits
REST_JOINT_SPEED = 1e-3  # rad/s: the arm is at rest when every joint is slower (the watchdog's braking ends)


def _rotation_vector(target, current) -> np.ndarray:
    """The rotation vector (world frame) that turns quaternion ``current`` (x, y, z, w) into ``target``."""
    x1, y1, z1, w1 = target
    x2, y2, z2, w2 = -current[0], -current[1], -current[2], current[3]
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    v = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    if w < 0.0:
        v, w = -v, -w
    norm = float(np.linalg.norm(v))
    return v if norm < 1e-12 else v * (2.0 * math.atan2(norm, w) / norm)


class ArticulatedArmWorld(ArmWorld):
    """:class:`ArmWorld` with the KUKA LBR iiwa as the end-effector's mover (module docstring)."""

    def __init__(self, config: PhysicsConfig | None = None, scene_cache: int = 64) -> None:
        super().__init__(config, scene_cache)
        import pybullet_data

        self._urdf = f"{pybullet_data.getDataPath()}/{ARM_URDF}"
        self._arms: dict[int, int] = {}  # pybullet client -> the arm's body id
        self._home_q: np.ndarray | None = None
        self._home_orientation: tuple | None = None
        self.joint_names: list[str] = []
        self.joint_lower = self.joint_upper = self.joint_velocity_limit = self.joint_effort_limit = np.zeros(0)
        self.joint_positions = np.zeros(0)
        self.joint_velocities = np.zeros(0)
        self.joint_efforts = np.zeros(0)
        self._reset_statistics()

    # ----------------------------------------------------------------------------- building
    def _add_bodies(self, client: int, cup: int | None) -> None:
        p = self._p
        arm = p.loadURDF(self._urdf, ARM_BASE, (0.0, 0.0, 0.0, 1.0), useFixedBase=True, physicsClientId=client)
        joints = range(p.getNumJoints(arm, physicsClientId=client))
        if not self.joint_names:
            info = [p.getJointInfo(arm, j, physicsClientId=client) for j in joints]
            self.joint_names = [i[1].decode() for i in info]
            self.joint_lower = np.array([i[8] for i in info])
            self.joint_upper = np.array([i[9] for i in info])
            self.joint_effort_limit = np.array([i[10] for i in info]) * JOINT_LIMIT_SCALE
            self.joint_velocity_limit = np.array([i[11] for i in info]) * JOINT_LIMIT_SCALE
        if self._home_q is None:
            self._home_q = self._solve_home(arm, client)
        for j, q in zip(joints, self._home_q):
            p.resetJointState(arm, j, float(q), 0.0, physicsClientId=client)
        p.setJointMotorControlArray(arm, list(joints), p.VELOCITY_CONTROL, targetVelocities=[0.0] * len(self._home_q),
                                    forces=self.joint_effort_limit.tolist(), physicsClientId=client)
        if cup is not None:
            for link in range(-1, len(self._home_q)):
                p.setCollisionFilterPair(arm, cup, link, -1, 0, physicsClientId=client)
        self._arms[client] = arm

    def _solve_home(self, arm: int, client: int) -> np.ndarray:
        """Joint angles that put the flange at home in its home orientation (IK, then damped least squares)."""
        p = self._p
        n = len(self.joint_names)
        target = (0.0, 0.0, HOME_HEIGHT)
        orientation = p.getQuaternionFromEuler(HOME_ORIENTATION_EULER)
        self._home_orientation = orientation
        for j, q in enumerate(REST_POSE):
            p.resetJointState(arm, j, q, physicsClientId=client)
        q = np.array(p.calculateInverseKinematics(
            arm, FLANGE, target, orientation, lowerLimits=self.joint_lower.tolist(),
            upperLimits=self.joint_upper.tolist(), jointRanges=(self.joint_upper - self.joint_lower).tolist(),
            restPoses=list(REST_POSE), maxNumIterations=500, residualThreshold=1e-10, physicsClientId=client))
        for _ in range(200):
            for j in range(n):
                p.resetJointState(arm, j, float(q[j]), physicsClientId=client)
            state = p.getLinkState(arm, FLANGE, computeForwardKinematics=1, physicsClientId=client)
            error = np.concatenate([np.subtract(target, state[4]), _rotation_vector(orientation, state[5])])
            if np.abs(error).max() < 1e-10:
                break
            linear, angular = p.calculateJacobian(arm, FLANGE, [0.0, 0.0, 0.0], q.tolist(), [0.0] * n, [0.0] * n,
                                                  physicsClientId=client)
            jacobian = np.vstack([linear, angular])
            q = q + jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-8 * np.eye(6), error)
        return q

    def reset(self, scene: SceneSpec) -> None:
        super().reset(scene)
        self._read_flange()
        self._reference = (0.0, 0.0, 0.0, 0.0)  # x_r, z_r, vx_r, vz_r
        self._reset_statistics()

    def _reset_statistics(self) -> None:
        self._tracking_squares = 0.0
        self._tracking_max = 0.0
        self._tracking_steps = 0
        self.orientation_error_max = 0.0  # rad, largest orientation error of the flange this episode
        self.joint_min = np.full(len(self.joint_names), np.inf)
        self.joint_max = np.full(len(self.joint_names), -np.inf)
        self.velocity_limited_steps = 0  # physics steps at which some joint ran at its velocity limit
        self.position_limited_steps = 0  # physics steps at which some joint was held at a position limit

    @property
    def tracking_rms(self) -> float:
        """m, RMS distance (3-D) of the flange from the reference over this episode's physics steps."""
        return math.sqrt(self._tracking_squares / self._tracking_steps) if self._tracking_steps else 0.0

    @property
    def tracking_max(self) -> float:
        """m, largest distance of the flange from the reference this episode."""
        return self._tracking_max

    # ----------------------------------------------------------------------------- state
    def _read_flange(self) -> None:
        p, c = self._p, self._client
        arm = self._arms[c]
        state = p.getLinkState(arm, FLANGE, computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId=c)
        self._flange_position, self._flange_orientation, self._flange_velocity = state[4], state[5], state[6]
        self._orientation_error = _rotation_vector(self._home_orientation, state[5])  # read once per step
        joints = p.getJointStates(arm, range(len(self.joint_names)), physicsClientId=c)
        self.joint_positions = np.array([j[0] for j in joints])
        self.joint_velocities = np.array([j[1] for j in joints])
        self.joint_efforts = np.array([j[3] for j in joints])  # N m, the motors' torques of the last step
        x, _, z = self._flange_position
        vx, _, vz = self._flange_velocity
        self.ee_position = np.array([x, z - HOME_HEIGHT])
        self.ee_velocity = np.array([vx, vz])

    def link_positions(self) -> np.ndarray:
        """(8, 3) m, tbtl_home frame (x, y, z): the arm's base and each link's frame, base to flange."""
        p, c = self._p, self._client
        arm = self._arms[c]
        states = p.getLinkStates(arm, range(len(self.joint_names)), computeForwardKinematics=1, physicsClientId=c)
        points = np.array([ARM_BASE, *(s[4] for s in states)])
        points[:, 2] -= HOME_HEIGHT
        return points

    @property
    def reference_position(self) -> np.ndarray:
        """m, tbtl_home (x, z): where the commanded motion has the end-effector now (what the arm tracks)."""
        return np.array(self._reference[:2])

    @property
    def flange_y(self) -> float:
        """m, the flange's distance from the task plane."""
        return float(self._flange_position[1])

    @property
    def at_rest(self) -> bool:
        return bool(np.all(np.abs(self.joint_velocities) < REST_JOINT_SPEED))

    # ----------------------------------------------------------------------------- stepping
    @property
    def tracks_in_floats(self) -> bool:
        """Never: the arm's joints are pybullet bodies that every tick steps."""
        return False

    def step(self, acceleration: np.ndarray) -> np.ndarray:
        """One control tick: the reference follows ``acceleration`` (clamped, as the ideal end-effector)
        and the arm tracks it (module docstring); returns the acceleration commanded to the reference."""
        a = self.clamp_command(acceleration)
        self._advance(float(a[0]), float(a[1]))
        return a

    def brake(self) -> np.ndarray:
        """One tick of the joint-space safe stop; returns the flange's mean acceleration over the tick."""
        before = self.ee_velocity.copy()
        self._advance(None, None)
        return (self.ee_velocity - before) / self.config.control_period

    def _advance(self, ax: float | None, az: float | None) -> None:
        built = self._built
        if built is None:
            raise RuntimeError("reset() the world before stepping it")
        p, c = self._p, built.client
        arm = self._arms[c]
        n = len(self.joint_names)
        joints = list(range(n))
        zeros = [0.0] * n
        h = self.config.physics_period
        limits = self.config.limits
        x_low, x_high = limits.workspace_x
        z_low, z_high = limits.workspace_z
        vmax = limits.max_speed
        xr, zr, vxr, vzr = self._reference
        ball, cup, scene = built.ball, built.cup, self.scene
        held_until = scene.ball_held_until if scene.ball_held_until is not None else -math.inf
        k, damping = self.config.string.stiffness, self.config.string.damping
        identity = (0.0, 0.0, 0.0, 1.0)
        efforts = self.joint_effort_limit.tolist()
        for _ in range(self.config.substeps):
            (fx, fy, fz), (fvx, fvy, fvz) = self._flange_position, self._flange_velocity
            if ax is None:  # braking: every joint to rest; the reference follows the flange
                target = np.zeros(n)
                xr, zr, vxr, vzr = fx, fz - HOME_HEIGHT, fvx, fvz
            else:
                vxr = min(max(vxr + ax * h, -vmax), vmax)
                vzr = min(max(vzr + az * h, -vmax), vmax)
                xr += vxr * h
                zr += vzr * h
                if xr < x_low or xr > x_high:
                    xr, vxr = min(max(xr, x_low), x_high), 0.0
                if zr < z_low or zr > z_high:
                    zr, vzr = min(max(zr, z_low), z_high), 0.0
                wanted = np.array([vxr + POSITION_GAIN * (xr - fx), -POSITION_GAIN * fy,
                                   vzr + POSITION_GAIN * (zr + HOME_HEIGHT - fz),
                                   *(ORIENTATION_GAIN * self._orientation_error)])
                linear, angular = p.calculateJacobian(arm, FLANGE, [0.0, 0.0, 0.0], self.joint_positions.tolist(),
                                                      self.joint_velocities.tolist(), zeros, physicsClientId=c)
                jacobian = np.vstack([linear, ORIENTATION_WEIGHT * np.asarray(angular)])
                wanted[3:] *= ORIENTATION_WEIGHT
                target = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + DAMPING ** 2 * np.eye(6), wanted)
                excess = float(np.max(np.abs(target) / self.joint_velocity_limit))
                limited = target / excess if excess > 1.0 else target  # scaled as a whole: the direction is kept
                self.velocity_limited_steps += excess > 1.0
                q = self.joint_positions
                target = np.clip(limited, (self.joint_lower - q) / h, (self.joint_upper - q) / h)
                self.position_limited_steps += bool(np.any(target != limited))
            p.setJointMotorControlArray(arm, joints, p.VELOCITY_CONTROL, targetVelocities=target.tolist(),
                                        forces=efforts, physicsClientId=c)
            if ball is not None:
                if cup is not None:
                    p.resetBasePositionAndOrientation(cup, (fx, fy, fz), identity, physicsClientId=c)
                    p.resetBaseVelocity(cup, (fvx, fvy, fvz), (0.0, 0.0, 0.0), physicsClientId=c)
                if self.time < held_until - 1e-12:
                    p.resetBasePositionAndOrientation(ball, (fx, fy, fz), identity, physicsClientId=c)
                    p.resetBaseVelocity(ball, (fvx, fvy, fvz), (0.0, 0.0, 0.0), physicsClientId=c)
                elif scene.string_length is not None:
                    self._pull_ball(ball, c, (fx, fz - HOME_HEIGHT), (fvx, fvz), scene.string_length, k, damping)
            p.stepSimulation(physicsClientId=c)
            self.time += h
            self._read_flange()
            if ball is not None:
                self._read_ball(ball, c)
            error = math.dist((xr, 0.0, zr + HOME_HEIGHT), self._flange_position)
            self._tracking_squares += error * error
            self._tracking_max = max(self._tracking_max, error)
            self._tracking_steps += 1
            self.orientation_error_max = max(self.orientation_error_max, float(np.linalg.norm(self._orientation_error)))
            self.joint_min = np.minimum(self.joint_min, self.joint_positions)
            self.joint_max = np.maximum(self.joint_max, self.joint_positions)
        self._reference = (xr, zr, vxr, vzr)
        self.tick += 1
        self.time = self.tick * self.config.control_period
        if scene.string_length is not None:
            self._update_stretch()

    def _pull_ball(self, ball: int, c: int, effector, effector_velocity, rest_length: float, k: float,
                   damping: float) -> None:
        """The one-sided spring-damper string between the flange and the ball (as in ArmWorld.step)."""
        bx, bz = self.ball_position
        bvx, bvz = self.ball_velocity
        dx, dz = effector[0] - bx, effector[1] - bz
        distance = math.hypot(dx, dz)
        if distance - rest_length <= 0.0:
            return
        ux, uz = dx / distance, dz / distance
        tension = k * (distance - rest_length) + damping * (ux * (effector_velocity[0] - bvx)
                                                            + uz * (effector_velocity[1] - bvz))
        if tension > 0.0:
            self._p.applyExternalForce(ball, -1, (tension * ux, 0.0, tension * uz),
                                       (float(bx), 0.0, float(bz) + HOME_HEIGHT), self._p.WORLD_FRAME,
                                       physicsClientId=c)

    def _read_ball(self, ball: int, c: int) -> None:
        (bx, _, bz), _ = self._p.getBasePositionAndOrientation(ball, physicsClientId=c)
        (bvx, _, bvz), _ = self._p.getBaseVelocity(ball, physicsClientId=c)
        self.ball_position = np.array([bx, bz - HOME_HEIGHT])
        self.ball_velocity = np.array([bvx, bvz])
