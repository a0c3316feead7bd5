"""The pybullet scene: Pepper (``pepper.urdf``) and a recorded human's right arm facing it.

Frames. The world frame is on the floor under Pepper's torso, x forward (Pepper faces +x),
y to Pepper's left, z up. A human recording (NuiSI) is in the person's own body frame:
x forward, y to the person's left, z up, origin at the right collar. :class:`HumanPlacement`
puts that frame in the world facing Pepper: rotated by 180 degrees about z, its origin at
``(distance, lateral, collar_height + height_offset)``. So a body-frame point (x, y, z) is at
world ``(distance - x, lateral - y, collar_height + height_offset + z)``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pybullet

from hsmm_study.data.pepper import (
    PALM_OFFSET,
    REST_POSE,
    RIGHT_ARM_JOINTS,
    RIGHT_ARM_LIMITS,
    SHOULDER_OFFSET,
    TORSO_HEIGHT,
)
from hsmm_study.sim.kinematics import arm_chain, palm_position

logger = logging.getLogger(__name__)

#: Pepper's left-arm joints, mirroring ``RIGHT_ARM_JOINTS``.
LEFT_ARM_JOINTS = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll")
#: The right wrist's joint: ``sim.hand_link`` must be its child link or a link below it.
WRIST_JOINT = "RWristYaw"
#: How far (m) a loaded model's right-arm joint frames may be from the numpy chain.
CHAIN_TOLERANCE = 1e-3
#: Right-arm angles (4, radians) and wrist yaw at which a loaded model is compared with the
#: numpy chain: the rest pose and three poses spread over the limits.
CHECK_POSES = (
    (*REST_POSE, 0.0),
    (0.3, -0.8, 1.2, 1.0, 0.5),
    (-1.0, -0.2, -1.5, 0.4, -1.2),
    (1.8, -1.4, 0.5, 1.4, 1.6),
)
#: The package's own Pepper model (torso, head and both arms from primitive shapes).
URDF_NAME = "pepper.urdf"
#: The human's palm centre beyond the wrist (m): half an adult palm length of about 0.1 m.
HUMAN_PALM_OFFSET = 0.05
#: Radius (m) of the human hand's collision sphere around its palm centre.
HUMAN_HAND_RADIUS = 0.04
#: The links of Pepper's right hand (contact with the human's hand) and of its body (the
#: arm's self-collision); a link absent from a model is skipped.
HAND_LINKS = ("r_wrist", "r_hand", "r_palm")
ARM_LINKS = ("RBicep", "RElbow", "RForeArm", "r_wrist", "r_hand")
BODY_LINKS = ("base_link", "torso", "head",
              # qibullet's Pepper: its lower body and head
              "Tibia", "Pelvis", "Hip", "Neck", "Head")


def urdf_path() -> str:
    """File path of the packaged ``pepper.urdf``."""
    return str(resources.files("hsmm_study.sim").joinpath(URDF_NAME))


@dataclass(frozen=True)
class HumanPlacement:
    """Where the human's body frame sits in the world (metres).

    ``collar_height`` is the natural height of the right collar above the floor for a
    standing adult; ``height_offset`` is added to it (negative lowers the arm to suit Pepper's
    1.2 m height; 0 keeps the natural height). ``palm_offset`` places the human's hand point,
    the palm centre, beyond the wrist along the forearm (the recordings end at the wrist):
    half an adult's palm length of about 0.1 m. Pepper's hand point is its palm centre too
    (:data:`hsmm_study.data.pepper.PALM_OFFSET` beyond its wrist).
    """

    distance: float = 0.85
    lateral: float = -0.08
    collar_height: float = 1.45
    height_offset: float = -0.55
    palm_offset: float = HUMAN_PALM_OFFSET

    def __post_init__(self):
        for name in ("distance", "lateral", "collar_height", "height_offset", "palm_offset"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise ValueError(f"HumanPlacement.{name} must be finite, found {value!r}")
        if self.palm_offset < 0:
            raise ValueError(f"HumanPlacement.palm_offset must be >= 0, found {self.palm_offset}")

    @property
    def origin(self) -> np.ndarray:
        """World position of the human's right collar (the body frame's origin)."""
        return np.array([self.distance, self.lateral, self.collar_height + self.height_offset])

    def to_world(self, points) -> np.ndarray:
        """Body-frame points (..., 3) in the world frame (facing Pepper)."""
        points = np.asarray(points, dtype=float)
        if points.shape[-1] != 3:
            raise ValueError(f"expected points with a last axis of 3, found shape {points.shape}")
        return points * np.array([-1.0, -1.0, 1.0]) + self.origin

    def to_body(self, points) -> np.ndarray:
        """World points (..., 3) in the human's body frame (the inverse of :meth:`to_world`)."""
        points = np.asarray(points, dtype=float)
        if points.shape[-1] != 3:
            raise ValueError(f"expected points with a last axis of 3, found shape {points.shape}")
        return (points - self.origin) * np.array([-1.0, -1.0, 1.0])

    def hand_point(self, elbow, wrist) -> np.ndarray:
        """The human's palm centre (..., 3): ``palm_offset`` beyond the wrist along the forearm.

        Works in either frame (the placement is rigid); both arguments in the same frame.
        """
        elbow = np.asarray(elbow, dtype=float)
        wrist = np.asarray(wrist, dtype=float)
        forearm = wrist - elbow
        norm = np.linalg.norm(forearm, axis=-1, keepdims=True)
        direction = np.divide(forearm, norm, out=np.zeros_like(forearm), where=norm > 1e-9)
        return wrist + self.palm_offset * direction


def _links_from(joint: int, parents: dict[int, int], link_index: dict[str, int]) -> set[str]:
    """Names of the child link of ``joint`` and of every link below it."""
    names = {index: name for name, index in link_index.items()}
    below = {joint}
    for j in sorted(parents):  # pybullet lists a joint after its parent link's joint
        if parents[j] in below:
            below.add(j)
    return {names[j] for j in below}


def _rotation_matrix(quaternion) -> np.ndarray:
    """3x3 rotation matrix of a pybullet quaternion (x, y, z, w)."""
    return np.array(pybullet.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


def _quaternion_z_to(direction: np.ndarray) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) rotating +z onto ``direction``."""
    norm = np.linalg.norm(direction)
    if norm < 1e-9:
        return (0.0, 0.0, 0.0, 1.0)
    d = direction / norm
    axis = np.cross([0.0, 0.0, 1.0], d)
    s = np.linalg.norm(axis)
    angle = np.arctan2(s, d[2])
    if s < 1e-9:
        return (0.0, 0.0, 0.0, 1.0) if d[2] > 0 else (1.0, 0.0, 0.0, 0.0)
    axis = axis / s * np.sin(angle / 2)
    return (float(axis[0]), float(axis[1]), float(axis[2]), float(np.cos(angle / 2)))


class PepperScene:
    """A pybullet world with Pepper on a fixed base and a kinematic human arm.

    ``gui=False`` (the default) uses DIRECT mode, which needs no display. The human arm is
    visual only (no collision shapes), so it never pushes the robot; it is moved with
    :meth:`set_human_arm`. Use as a context manager, or call :meth:`close`.

    ``urdf`` loads another Pepper model instead of the packaged one (e.g. qibullet's, for
    users who have its meshes installed); it must have Pepper's right-arm joint names and
    a link named ``hand_link`` (the hand point of the metrics: the palm centre ``r_palm`` in
    the packaged model). A missing URDF or mesh file is a ``ValueError`` naming the files.

    Self-collision is on between Pepper's right arm (upper arm to hand) and its body (base,
    torso, head) (``self_collision``), so the arm cannot pass through the body;
    :meth:`self_penetration` measures what the solver still lets through.
    """

    def __init__(
        self,
        physics_rate_hz: float = 240.0,
        gui: bool = False,
        gravity: float = -9.81,
        urdf: str | None = None,
        hand_link: str = "r_palm",
        self_collision: bool = True,
    ):
        if not physics_rate_hz > 0:
            raise ValueError(f"physics_rate_hz must be > 0, found {physics_rate_hz!r}")
        self.physics_rate_hz = float(physics_rate_hz)
        self.client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        if self.client < 0:
            raise ValueError(f"could not connect to pybullet (gui={gui})")
        p = self._call
        p(pybullet.resetSimulation)
        p(pybullet.setGravity, 0.0, 0.0, gravity)
        p(pybullet.setTimeStep, 1.0 / self.physics_rate_hz)
        floor = p(pybullet.createCollisionShape, pybullet.GEOM_PLANE)
        floor_visual = p(
            pybullet.createVisualShape,
            pybullet.GEOM_BOX,
            halfExtents=[3.0, 3.0, 0.001],
            rgbaColor=[0.82, 0.8, 0.76, 1.0],
        )
        p(pybullet.createMultiBody, 0.0, floor, floor_visual, [0.0, 0.0, 0.0])
        path = urdf_path() if urdf is None else str(urdf)
        try:
            check_urdf_files(path)
        except ValueError:
            self.close()
            raise
        flags = (
            pybullet.URDF_USE_SELF_COLLISION | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
            if self_collision
            else 0
        )
        try:
            self.robot = p(pybullet.loadURDF, path, [0.0, 0.0, 0.0], useFixedBase=True, flags=flags)
        except pybullet.error as exc:
            self.close()
            raise ValueError(f"pybullet could not load the robot model {path}: {exc}") from exc
        self.joint_index = {}
        self.link_index = {}
        #: per joint: the URDF's velocity limit (rad/s) and effort limit (N m), the motor
        #: settings of every position-controlled joint
        self.velocity_limits = {}
        self.effort_limits = {}
        parents = {}
        revolute = []
        for j in range(p(pybullet.getNumJoints, self.robot)):
            info = p(pybullet.getJointInfo, self.robot, j)
            name = info[1].decode()
            self.joint_index[name] = j
            self.link_index[info[12].decode()] = j
            self.velocity_limits[name] = float(info[11])
            self.effort_limits[name] = float(info[10])
            parents[j] = info[16]
            if info[2] == pybullet.JOINT_REVOLUTE:
                revolute.append(name)
        missing = [n for n in (*RIGHT_ARM_JOINTS, WRIST_JOINT) if n not in self.joint_index]
        if missing:
            self.close()
            raise ValueError(
                f"robot model {path} lacks Pepper's right-arm joints {missing}; it has joints "
                f"{sorted(self.joint_index)}"
            )
        self.arm_joints = [self.joint_index[name] for name in RIGHT_ARM_JOINTS]
        self.hand_links = _links_from(self.joint_index[WRIST_JOINT], parents, self.link_index)
        if hand_link not in self.hand_links:
            self.close()
            raise ValueError(
                f"sim.hand_link: {hand_link!r} is not a link of the right hand of {path}; "
                f"expected a link on the right arm's chain after the wrist ({WRIST_JOINT}): "
                f"{sorted(self.hand_links)}"
            )
        self.hand_link = self.link_index[hand_link]
        self._align_shoulder(path)
        try:
            self._check_chain(path, hand_link)
        except ValueError:
            self.close()
            raise
        self.link_index.setdefault("base_link", -1)
        self._hand_links = {self.link_index[n] for n in (*HAND_LINKS, hand_link)
                            if n in self.link_index}
        self._arm_links = {self.link_index[n] for n in ARM_LINKS if n in self.link_index}
        self._body_links = {self.link_index[n] for n in BODY_LINKS if n in self.link_index}
        if self_collision:
            # only the right arm against the body: the arm's own links touch near the elbow
            # at poses inside the limits (the primitive shapes are coarse), the left arm rests
            links = range(-1, p(pybullet.getNumJoints, self.robot))
            for i in links:
                for j in links:
                    if j <= i:
                        continue
                    wanted = (i in self._arm_links and j in self._body_links) or (
                        j in self._arm_links and i in self._body_links
                    )
                    if not wanted:
                        p(pybullet.setCollisionFilterPair, self.robot, self.robot, i, j, 0)
        # every other revolute joint is held by its motor (URDF effort and velocity limits):
        # the left arm at the mirrored rest pose, the wrists (and any other joint) at 0
        left_rest = dict(zip(LEFT_ARM_JOINTS, REST_POSE * np.array([1.0, -1.0, -1.0, -1.0]),
                             strict=True))
        for name in revolute:
            if name in RIGHT_ARM_JOINTS:
                continue
            self._hold(name, float(left_rest.get(name, 0.0)))
        self._human: list[int] = []
        self._human_lengths: tuple[float, float] | None = None

    def _align_shoulder(self, path: str) -> None:
        """Move the fixed base so that the right shoulder-pitch joint sits where the numpy
        chain has it (``TORSO_HEIGHT`` + ``SHOULDER_OFFSET``): models differ in where their
        torso frame is (qibullet's is 0.139 m lower, above a base 0.681 m below it)."""
        p = self._call
        shoulder = self.arm_joints[0]  # a child link's frame is its joint's frame
        found = np.array(p(pybullet.getLinkState, self.robot, shoulder,
                           computeForwardKinematics=1)[4])
        expected = SHOULDER_OFFSET + np.array([0.0, 0.0, TORSO_HEIGHT])
        shift = expected - found
        if np.linalg.norm(shift) > 1e-6:
            position, orientation = p(pybullet.getBasePositionAndOrientation, self.robot)
            p(pybullet.resetBasePositionAndOrientation, self.robot,
              (np.asarray(position) + shift).tolist(), orientation)
            logger.info("robot model %s moved by (%.6f, %.6f, %.6f) m to put its right "
                        "shoulder at %s m", path, *shift, expected.tolist())

    def _check_chain(self, path: str, hand_link: str) -> None:
        """``ValueError`` naming the first right-arm joint whose frame (origin or axis) is
        more than :data:`CHAIN_TOLERANCE` from the numpy chain (:mod:`hsmm_study.sim.
        kinematics`, which the IK, the contact states and the jerk measure use) at any of
        :data:`CHECK_POSES`; the palm centre (``PALM_OFFSET`` along the wrist frame's x) is
        checked as the wrist's. A hand link away from the palm centre is logged."""
        p = self._call
        names = (*RIGHT_ARM_JOINTS, WRIST_JOINT)
        joints = [self.joint_index[n] for n in names]
        worst: dict[str, tuple[float, tuple]] = {}
        hand_offset = 0.0
        for pose in CHECK_POSES:
            angles, wrist_yaw = np.asarray(pose[:4]), pose[4]
            for j, q in zip(joints, pose, strict=True):
                p(pybullet.resetJointState, self.robot, j, float(q), 0.0)
            chain = arm_chain(angles, wrist_yaw=wrist_yaw)
            for i, (name, j) in enumerate(zip(names, joints, strict=True)):
                state = p(pybullet.getLinkState, self.robot, j, computeForwardKinematics=1)
                position, rotation = np.array(state[4]), _rotation_matrix(state[5])
                axis = rotation @ np.asarray(p(pybullet.getJointInfo, self.robot, j)[13])
                error = max(float(np.linalg.norm(position - chain.origins[i])),
                            float(np.linalg.norm(axis - chain.axes[i])))
                if name == WRIST_JOINT:
                    palm = position + rotation @ np.array([PALM_OFFSET, 0.0, 0.0])
                    expected = palm_position(angles, wrist_yaw=wrist_yaw)
                    error = max(error, float(np.linalg.norm(palm - expected)))
                    hand = np.array(p(pybullet.getLinkState, self.robot, self.hand_link,
                                      computeForwardKinematics=1)[4])
                    hand_offset = max(hand_offset, float(np.linalg.norm(hand - expected)))
                if error > worst.get(name, (-1.0,))[0]:
                    worst[name] = (error, tuple(pose))
        for name in names:
            error, pose = worst[name]
            if error > CHAIN_TOLERANCE:
                raise ValueError(
                    f"robot model {path}: the frame of joint {name} is {error * 1000:.1f} mm "
                    f"from the package's kinematic chain (hsmm_study.data.pepper) at angles "
                    f"{np.round(pose, 3).tolist()} rad (allowed {CHAIN_TOLERANCE * 1000:g} mm; "
                    f"the IK, contact states and jerk measure use that chain); give the arm "
                    f"Pepper's published joint origins and axes"
                )
        if hand_offset > CHAIN_TOLERANCE:
            logger.warning(
                "robot model %s: the hand link %r is up to %.1f mm from the palm centre of the "
                "numpy chain, the IK's target point; the metrics use the hand link",
                path, hand_link, hand_offset * 1000)
        for j, q in zip(joints, (*REST_POSE, 0.0), strict=True):
            p(pybullet.resetJointState, self.robot, j, float(q), 0.0)

    def _hold(self, name: str, angle: float) -> None:
        """Reset joint ``name`` to ``angle`` and hold it there with its URDF motor limits."""
        j = self.joint_index[name]
        self._call(pybullet.resetJointState, self.robot, j, angle, 0.0)
        self._call(pybullet.setJointMotorControl2, self.robot, j, pybullet.POSITION_CONTROL,
                   targetPosition=angle, force=self.effort_limits[name],
                   maxVelocity=self.velocity_limits[name])

    def _call(self, fn, *args, **kwargs):
        return fn(*args, physicsClientId=self.client, **kwargs)

    # -- lifetime -------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect from pybullet (idempotent)."""
        if self.client is not None and self.client >= 0:
            pybullet.disconnect(physicsClientId=self.client)
        self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- robot ----------------------------------------------------------------------------
    def reset_arm(self, angles) -> None:
        """Set the right arm to ``angles`` (4,) instantly, at zero velocity (and hold it)."""
        angles = self._check_arm(angles)
        for j, q in zip(self.arm_joints, angles, strict=True):
            self._call(pybullet.resetJointState, self.robot, j, float(q), 0.0)
        self.command_arm(angles)

    def command_arm(self, angles) -> None:
        """Position-control the right arm towards ``angles`` (4,) with the URDF's motor
        limits: each joint's effort limit (N m) as the motor force and its velocity limit
        (rad/s) as the largest speed."""
        angles = self._check_arm(angles)
        for name, j, q in zip(RIGHT_ARM_JOINTS, self.arm_joints, angles, strict=True):
            self._call(
                pybullet.setJointMotorControl2,
                self.robot,
                j,
                pybullet.POSITION_CONTROL,
                targetPosition=float(q),
                force=self.effort_limits[name],
                maxVelocity=self.velocity_limits[name],
            )

    def arm_angles(self) -> np.ndarray:
        """The executed right-arm angles (4,)."""
        states = self._call(pybullet.getJointStates, self.robot, self.arm_joints)
        return np.array([s[0] for s in states])

    def hand_position(self) -> np.ndarray:
        """World position (3,) of Pepper's right hand frame."""
        state = self._call(
            pybullet.getLinkState, self.robot, self.hand_link, computeForwardKinematics=1
        )
        return np.array(state[4])

    def link_position(self, link_name: str) -> np.ndarray:
        """World position (3,) of a named link frame of the robot."""
        if link_name not in self.link_index:
            raise ValueError(f"unknown link {link_name!r}; links are {sorted(self.link_index)}")
        state = self._call(
            pybullet.getLinkState,
            self.robot,
            self.link_index[link_name],
            computeForwardKinematics=1,
        )
        return np.array(state[4])

    def set_joint(self, name: str, angle: float) -> None:
        """Reset any named joint (e.g. a left-arm or wrist joint) to ``angle``."""
        if name not in self.joint_index:
            raise ValueError(f"unknown joint {name!r}; joints are {sorted(self.joint_index)}")
        self._call(pybullet.resetJointState, self.robot, self.joint_index[name], float(angle), 0.0)

    def step(self) -> None:
        """Advance the physics by one step of ``1 / physics_rate_hz`` seconds."""
        self._call(pybullet.stepSimulation)

    @staticmethod
    def _check_arm(angles) -> np.ndarray:
        angles = np.asarray(angles, dtype=float)
        if angles.shape != (len(RIGHT_ARM_JOINTS),) or not np.isfinite(angles).all():
            raise ValueError(
                f"expected {len(RIGHT_ARM_JOINTS)} finite right-arm angles {RIGHT_ARM_JOINTS}, "
                f"found {angles!r}"
            )
        return angles

    # -- human ----------------------------------------------------------------------------
    def add_human_arm(self, upper_arm_length: float, forearm_length: float, radius: float = 0.04):
        """Create the human's right arm: shoulder sphere, arm and forearm capsules, hand box."""
        if self._human:
            for body in self._human:
                self._call(pybullet.removeBody, body)
        p = self._call
        skin = [0.85, 0.62, 0.5, 1.0]
        sleeve = [0.25, 0.4, 0.7, 1.0]
        shapes = [
            p(
                pybullet.createVisualShape,
                pybullet.GEOM_SPHERE,
                radius=radius * 1.3,
                rgbaColor=sleeve,
            ),
            p(
                pybullet.createVisualShape,
                pybullet.GEOM_CAPSULE,
                radius=radius,
                length=max(upper_arm_length, 1e-3),
                rgbaColor=sleeve,
            ),
            p(
                pybullet.createVisualShape,
                pybullet.GEOM_CAPSULE,
                radius=radius * 0.8,
                length=max(forearm_length, 1e-3),
                rgbaColor=skin,
            ),
            p(
                pybullet.createVisualShape,
                pybullet.GEOM_BOX,
                halfExtents=[0.045, 0.045, 0.02],
                rgbaColor=skin,
            ),
        ]
        # the hand (a box around the palm centre, long axis along the forearm) also has a
        # collision sphere: it gives the contact points with Pepper's hand, never a force
        hand_collision = p(pybullet.createCollisionShape, pybullet.GEOM_SPHERE,
                           radius=HUMAN_HAND_RADIUS)
        collisions = [-1, -1, -1, hand_collision]
        self._human = [
            p(pybullet.createMultiBody, 0.0, collision, shape, [0.0, 0.0, -5.0])
            for collision, shape in zip(collisions, shapes, strict=True)
        ]
        self._human_hand = self._human[3]
        for link in range(-1, p(pybullet.getNumJoints, self.robot)):
            p(pybullet.setCollisionFilterPair, self._human_hand, self.robot, -1, link, 0)
        self._human_lengths = (upper_arm_length, forearm_length)

    def set_human_arm(self, shoulder, elbow, wrist, hand) -> None:
        """Move the human arm to world points (3,) of shoulder, elbow, wrist and hand."""
        if not self._human:
            raise ValueError("no human arm in the scene; call add_human_arm first")
        shoulder, elbow, wrist, hand = (
            np.asarray(v, dtype=float) for v in (shoulder, elbow, wrist, hand)
        )
        poses = [
            (shoulder, (0.0, 0.0, 0.0, 1.0)),
            (0.5 * (shoulder + elbow), _quaternion_z_to(elbow - shoulder)),
            (0.5 * (elbow + wrist), _quaternion_z_to(wrist - elbow)),
            (hand, _quaternion_z_to(hand - wrist)),
        ]
        for body, (position, orientation) in zip(self._human, poses, strict=True):
            self._call(
                pybullet.resetBasePositionAndOrientation, body, position.tolist(), orientation
            )

    # -- contacts -------------------------------------------------------------------------
    def hand_contact(self) -> float:
        """Penetration depth (m, >= 0) of the human hand's collision sphere into Pepper's hand
        links (pybullet's closest points at distance <= 0); NaN when they do not touch."""
        if not self._human:
            raise ValueError("no human arm in the scene; call add_human_arm first")
        points = self._call(pybullet.getClosestPoints, self._human_hand, self.robot, 0.0)
        depths = [-pt[8] for pt in points if pt[4] in self._hand_links and pt[8] <= 0.0]
        return float(max(depths)) if depths else float("nan")

    def self_penetration(self) -> float:
        """Deepest contact (m, >= 0) between Pepper's right arm and its body (base, torso,
        head) after the last physics step; NaN when they do not touch."""
        points = self._call(pybullet.getContactPoints, self.robot, self.robot)
        depths = [
            -pt[8]
            for pt in points
            if pt[8] <= 0.0
            and ((pt[3] in self._arm_links and pt[4] in self._body_links)
                 or (pt[4] in self._arm_links and pt[3] in self._body_links))
        ]
        return float(max(depths)) if depths else float("nan")

    # -- pictures -------------------------------------------------------------------------
    def render(
        self,
        width: int = 320,
        height: int = 240,
        target=(0.42, -0.05, 1.0),
        distance: float = 1.75,
        yaw: float = 15.0,
        pitch: float = -10.0,
    ) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from pybullet's offscreen tiny renderer.

        The camera looks at ``target`` from ``distance`` m at ``yaw``/``pitch`` degrees; the
        default is a side view: Pepper on the left facing right, the human arm on the right,
        high enough for a human at the natural height.
        """
        if width < 1 or height < 1:
            raise ValueError(f"image size must be positive, found {width}x{height}")
        view = self._call(
            pybullet.computeViewMatrixFromYawPitchRoll,
            cameraTargetPosition=list(target),
            distance=distance,
            yaw=yaw,
            pitch=pitch,
            roll=0.0,
            upAxisIndex=2,
        )
        projection = self._call(
            pybullet.computeProjectionMatrixFOV,
            fov=50.0,
            aspect=width / height,
            nearVal=0.05,
            farVal=10.0,
        )
        _, _, rgba, _, _ = self._call(
            pybullet.getCameraImage,
            width,
            height,
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=pybullet.ER_TINY_RENDERER,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()


def _mesh_candidates(urdf: Path, filename: str) -> list[Path]:
    """Where pybullet may find a mesh named in ``urdf`` (relative to it; ``package://``
    names relative to it and to its parent folders)."""
    if filename.startswith("package://"):
        rest = Path(filename[len("package://"):])
        tails = [rest, Path(*rest.parts[1:])] if len(rest.parts) > 1 else [rest]
        return [base / tail for base in (urdf.parent, *urdf.parent.parents) for tail in tails]
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    path = Path(filename)
    return [path] if path.is_absolute() else [urdf.parent / path]


def check_urdf_files(path) -> None:
    """``ValueError`` naming the URDF file, or the mesh files it names, that do not exist.

    qibullet's Pepper URDF names meshes that only its licence-bound installer puts in place;
    without them pybullet says only "Cannot load URDF file".
    """
    urdf = Path(path)
    if not urdf.is_file():
        raise ValueError(
            f"sim.urdf: the robot model file {urdf} does not exist (null: the packaged "
            f"{URDF_NAME})"
        )
    try:
        root = ElementTree.parse(urdf).getroot()
    except ElementTree.ParseError as exc:
        raise ValueError(f"sim.urdf: {urdf} is not a valid URDF (XML) file: {exc}") from exc
    missing = []
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if not any(c.is_file() for c in _mesh_candidates(urdf, filename)):
            missing.append(filename)
    if missing:
        shown = ", ".join(sorted(set(missing))[:5])
        raise ValueError(
            f"sim.urdf: {urdf} names {len(set(missing))} mesh file(s) that do not exist, e.g. "
            f"{shown}; qibullet's meshes are installed by its own installer (Python <= 3.9, "
            f"licence prompt), see docs/simulation.md"
        )


def within_limits(angles) -> np.ndarray:
    """Boolean (..., 4): which right-arm angles lie inside ``RIGHT_ARM_LIMITS``."""
    angles = np.asarray(angles, dtype=float)
    return (angles >= RIGHT_ARM_LIMITS[:, 0]) & (angles <= RIGHT_ARM_LIMITS[:, 1])
