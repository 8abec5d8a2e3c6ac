"""What the two-finger cube scenes of both simulators share: their state, contacts, URDF and checks."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

import numpy as np

from contactplan.robots.assets import fingerpro_urdf, robot_properties_fingers_root
from contactplan.robots.two_fingers import LINK_NAMES, TIP_FRAME, TIP_RADIUS

if TYPE_CHECKING:
    from contactplan.robots.two_fingers import TwoFingerPlatform

FINGER_LINKS = (*LINK_NAMES, TIP_FRAME)
"""The moving links of one finger that can touch something, from the upper link to the tip."""
_MOUNT_LINK = "center_link"  # TriFinger's holder piece at the mount: a visual here, not a collision shape
_LOWER_LINK = "finger_lower_link"
# Cross-sections of the lower link's mesh (tip_link_sim.stl) in its frame: (z, x of the centre, radius), m.
# Its convex hull (what both simulators make of a mesh) is a wedge 4 mm wider than the link where the link
# passes a face's edge, so the link is a chain of spheres along these sections instead.
_LOWER_SECTIONS = (
    (-0.135, 0.019, 0.0085),
    (-0.100, 0.019, 0.0087),
    (-0.080, 0.019, 0.0099),
    (-0.050, 0.019, 0.0138),
    (-0.020, 0.0135, 0.0177),
    (0.000, 0.0125, 0.022),
)
_LOWER_SPACING = 0.0075  # m between the spheres of the chain


@dataclass(frozen=True)
class CubeScene:
    """The cube and the friction coefficients of one scene (SPEC "Manipulation").

    Attributes:
        size: (3,) box edges, m (0.1 m cube).
        mass: kg (0.5).
        mu: fingertip-cube Coulomb coefficient (0.8).
        mu_env: cube-ground Coulomb coefficient (0.8; the reference code used 0.5).
        mu_links: coefficient of the other finger links against anything (they should touch nothing).
    """

    size: tuple[float, float, float] = (0.1, 0.1, 0.1)
    mass: float = 0.5
    mu: float = 0.8
    mu_env: float = 0.8
    mu_links: float = 0.5

    def __post_init__(self) -> None:
        size = np.asarray(self.size, dtype=float)
        if size.shape != (3,) or not np.all(size > 0) or not np.all(np.isfinite(size)):
            raise ValueError(f"size must be 3 positive box edges (m), got {self.size!r}")
        if not self.mass > 0:
            raise ValueError(f"mass must be > 0 (kg), got {self.mass!r}")
        for key in ("mu", "mu_env", "mu_links"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{key} must be a friction coefficient >= 0, got {value!r}")

    @property
    def inertia(self) -> np.ndarray:
        """(3,) principal inertia of the solid box about its centre, kg·m²."""
        a, b, c = self.size
        return self.mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


@dataclass(frozen=True)
class FingerSceneState:
    """The measured state of a two-finger scene, world frame.

    Attributes:
        q: (2, 3) joint positions of finger 0 and 1, rad (``JOINT_NAMES`` order).
        dq: (2, 3) joint velocities, rad/s.
        object_pose: (7,) [x, y, z, qx, qy, qz, qw] of the cube's centre, m.
        object_velocity: (3,) linear velocity of the cube's centre, m/s.
        object_angular_velocity: (3,) angular velocity of the cube, rad/s, world frame.
    """

    q: np.ndarray
    dq: np.ndarray
    object_pose: np.ndarray
    object_velocity: np.ndarray
    object_angular_velocity: np.ndarray


@dataclass(frozen=True)
class FingerContact:
    """One contact point of a finger link or of the cube.

    Attributes:
        finger: 0 or 1 for a finger link, None for a contact of the cube with the ground.
        link: the finger's URDF link (``finger_tip_link``, ``finger_lower_link``, ...), or ``"cube"``.
        other: what it touches: ``"cube"``, ``"ground"`` or ``"finger0"`` / ``"finger1"``.
        position: (3,) world position of the contact point, m.
        force: (3,) contact force on the first body (the finger link, or the cube for ``"ground"``), N.
    """

    finger: int | None
    link: str
    other: Literal["cube", "ground", "finger0", "finger1"]
    position: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)


@runtime_checkable
class FingerSimulator(Protocol):
    """A physics simulator of the two-finger platform, a cube and the ground plane z = 0.

    Attributes:
        dt: time step, s (1e-3: 1 kHz).
        time: simulated time since the last ``reset``, s.
        torque_limit: joint torques are clipped to +- this, N.m.
    """

    dt: float
    time: float
    torque_limit: float

    def load(self, robot: TwoFingerPlatform, scene: CubeScene) -> None:
        """Build the scene: the ground, the cube and both fingers where ``robot`` mounts them."""
        ...

    def reset(self, q: np.ndarray, object_pose: np.ndarray) -> None:
        """Put the fingers at (2, 3) joint positions and the cube at a (7,) pose, all at rest; time to 0."""
        ...

    def step(self, tau: np.ndarray) -> None:
        """Apply (2, 3) joint torques (N.m, clipped to ``torque_limit``) for one time step."""
        ...

    def state(self) -> FingerSceneState:
        """The measured joint and cube state."""
        ...

    def contacts(self) -> list[FingerContact]:
        """Every contact point of a finger link (with the cube, the ground or the other finger) and of the
        cube with the ground."""
        ...

    def render(
        self, *, width: int, height: int, target: np.ndarray, distance: float, yaw: float, pitch: float
    ) -> np.ndarray | None:
        """An offscreen (height, width, 3) uint8 image, or None where the backend cannot render."""
        ...

    def close(self) -> None:
        """Release the backend's resources."""
        ...


def finger_urdf_text(*, prefix: str = "") -> str:
    """The FingerPro URDF prepared for simulation: absolute mesh paths, a tip sphere, no mount collision.

    Changes from ``fingerpro.urdf``: ``package://`` mesh URIs become absolute paths; the tip link's
    collision mesh (a hemisphere on a short cylinder) becomes the sphere of radius ``TIP_RADIUS`` around
    ``TIP_FRAME`` that the planner's contact model assumes; the lower link's mesh becomes a chain of spheres
    along its cross-sections (a mesh collides as its convex hull, which is wider than this tapered link);
    the fixed holder piece (``center_link``) keeps
    its visual but loses its collision shape (it is part of the mount, not of the finger); every link and
    joint name gets ``prefix``.

    Args:
        prefix: put before every link and joint name (e.g. ``"f0_"``), to merge two fingers in one model.
    """
    share = robot_properties_fingers_root().parent
    tree = ET.parse(fingerpro_urdf())
    root = tree.getroot()
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename", "")
        if uri.startswith("package://"):
            mesh.set("filename", str(share / uri[len("package://") :]))
    for link in root.findall("link"):
        name = link.get("name")
        if name == _MOUNT_LINK:
            for col in link.findall("collision"):
                link.remove(col)
        if name == _LOWER_LINK:
            for col in link.findall("collision"):
                link.remove(col)
            sec = np.array(_LOWER_SECTIONS)
            for z in np.arange(sec[0, 0], sec[-1, 0] + 1e-9, _LOWER_SPACING):
                x = float(np.interp(z, sec[:, 0], sec[:, 1]))
                r, z = float(np.interp(z, sec[:, 0], sec[:, 2])), float(z)
                col = ET.SubElement(link, "collision")
                ET.SubElement(col, "origin", xyz=f"{x!r} 0 {z!r}", rpy="0 0 0")
                ET.SubElement(ET.SubElement(col, "geometry"), "sphere", radius=repr(r))
        if name == TIP_FRAME:
            for col in link.findall("collision"):
                link.remove(col)
            col = ET.SubElement(link, "collision")
            ET.SubElement(col, "origin", xyz="0 0 0", rpy="0 0 0")
            geom = ET.SubElement(col, "geometry")
            ET.SubElement(geom, "sphere", radius=repr(TIP_RADIUS))
        link.set("name", prefix + name)
    for joint in root.findall("joint"):
        joint.set("name", prefix + joint.get("name"))
        for tag in ("parent", "child"):
            node = joint.find(tag)
            node.set("link", prefix + node.get("link"))
    return ET.tostring(root, encoding="unicode")


def check_reset(q: np.ndarray, object_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(2, 3) joint positions and a (7,) pose with a unit quaternion, or ValueError naming the argument."""
    q = np.array(q, dtype=float)
    pose = np.array(object_pose, dtype=float)
    if q.shape != (2, 3) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be finite (2, 3) joint positions (rad), got shape {q.shape}")
    if pose.shape != (7,) or not np.all(np.isfinite(pose)) or np.linalg.norm(pose[3:]) < 1e-9:
        raise ValueError(f"object_pose must be a finite (7,) [x, y, z, qx, qy, qz, qw], got {pose.shape}")
    pose[3:] /= np.linalg.norm(pose[3:])
    return q, pose


def check_finger_torque(tau: np.ndarray, limit: float) -> np.ndarray:
    """(2, 3) torques clipped to +-limit (N.m), or ValueError naming ``tau``."""
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (2, 3) or not np.all(np.isfinite(tau)):
        raise ValueError(f"tau must be finite (2, 3) joint torques (N.m), got shape {tau.shape}")
    return np.clip(tau, -limit, limit)


def rest_posture(robot: TwoFingerPlatform) -> np.ndarray:
    """(2, 3) joint positions of the fingers before a plan starts: TriFinger's rest posture, rad."""
    return np.asarray(robot.q_nominal, dtype=float).copy()


__all__ = [
    "FINGER_LINKS",
    "TIP_RADIUS",
    "CubeScene",
    "FingerSceneState",
    "FingerContact",
    "FingerSimulator",
    "finger_urdf_text",
    "check_reset",
    "check_finger_torque",
    "rest_posture",
]
