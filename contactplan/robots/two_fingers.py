"""The two-finger platform of the cube problem: two FingerPro fingers, kinematics, IK and reachability."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.config import at_least, configure, positive, require
from contactplan.geometry import quat_to_matrix, skew
from contactplan.registry import ROBOTS
from contactplan.robots.assets import fingerpro_urdf

TIP_FRAME = "finger_tip_link"
"""Name of the fingertip frame in the FingerPro URDF (origin at the centre of the 1 cm tip sphere)."""
TIP_RADIUS = 0.01
"""Radius of the FingerPro tip sphere (m): the lower half of ``tip_sim.stl`` is a 1 cm-radius hemisphere
centred on ``TIP_FRAME``. A tip touching a surface has its frame this far out along the surface normal."""
BASE_FRAME = "finger_base_link"
"""URDF frame placed by ``base_positions`` / ``base_yaws_deg``: on the first joint's axis."""
JOINT_NAMES = ("finger_base_to_upper_joint", "finger_upper_to_middle_joint", "finger_middle_to_lower_joint")
LINK_NAMES = ("finger_upper_link", "finger_middle_link", "finger_lower_link")
"""The non-tip moving links, one per joint, checked against the object."""

# Each non-tip link as a capsule: a segment in the frame of its joint (m) and a radius (m), fitted to the
# bounding boxes of the FingerPro collision meshes (prox-sim, int_sim and tip_link_sim). The lower link's
# segment stops 3 cm short of the tip centre so that a tip touching a face does not count as a collision.
_LINK_CAPSULES: tuple[tuple[tuple[float, float, float], tuple[float, float, float], float], ...] = (
    ((0.0, 0.035, 0.0), (0.0, 0.225, 0.0), 0.022),
    ((0.025, 0.0, 0.0), (0.025, 0.0, -0.16), 0.024),
    ((0.014, 0.0, 0.0), (0.019, 0.0, -0.13), 0.012),
)
_LINK_SAMPLE_SPACING_M = 0.01

# TriFinger's rest posture (rad): the tip hangs in front of the finger, the knee points outwards.
_Q_NOMINAL = (0.0, 0.9, -1.7)
# Extra IK seeds (rad) tried when the warm start misses the tolerance: low, far and high postures.
_IK_SEEDS = ((0.0, 0.9, -1.7), (0.3, 0.3, -0.9), (0.0, 1.3, -2.4), (-0.2, 0.6, -2.0))
_IK_CONVERGED_M = 1e-4  # an IK solve stops once the tip is this close (well below ik_tolerance)
_IK_MAX_STEP_RAD = 0.6  # largest joint change of one damped Newton step
_IK_MAX_DAMPING = 1e2  # a solve whose steps keep failing until the damping reaches this has stalled
_IK_MIN_PROGRESS_M = 1e-6  # an accepted step that gains less than this (or this fraction of the
_IK_MIN_PROGRESS_REL = 5e-3  # remaining error) means the solve has stalled: at a limit or out of reach
_RESEED_DISTANCE_M = 0.01  # reachable() retries the seeds for a missed point once it moved this far


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box_signed_distance(points: np.ndarray, half_size: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points to an axis-aligned box centred at the origin.

    Args:
        points: (..., 3) points in the box frame, m.
        half_size: (3,) half edge lengths, m.

    Returns:
        (...) distances: positive outside, negative inside (minus the depth to the nearest face).
    """
    d = np.abs(points) - half_size
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
    inside = np.minimum(d.max(axis=-1), 0.0)
    return outside + inside


@dataclass(frozen=True, kw_only=True)
class TwoFingersConfig:
    """Parameters of :class:`TwoFingerPlatform` (``robot=two_fingers``); see its Args."""

    name: str = "two_fingers"
    # World position (m) of each finger's finger_base_link (on its first joint's axis) and its yaw (deg):
    # finger 0 (yaw 0) works from +y, finger 1 (yaw 180) from -y.
    base_positions: list[list[Any]] = field(  # (2, 3) m; Any: OmegaConf refuses ints in nested lists
        default_factory=lambda: [[-0.03, 0.0, 0.32], [0.03, 0.0, 0.32]]
    )
    base_yaws_deg: list[float] = field(default_factory=lambda: [0.0, 180.0])
    ik_tolerance: float = 0.02  # m, a surface centre counts as reached within this distance
    ik_damping: float = 1e-3  # eps of J^T (J J^T + eps I)^-1
    ik_max_iters: int = 100  # damped Newton iterations per IK attempt
    collision_depth: float = 0.03  # m, deepest allowed penetration of a non-tip link into the object

    def __post_init__(self) -> None:
        n = TwoFingerPlatform.n_fingers
        positions = np.asarray(self.base_positions, dtype=float)
        ok = positions.shape == (n, 3) and bool(np.all(np.isfinite(positions)))
        require(
            ok, "base_positions", f"must be {n} finite [x, y, z] positions (m), got {self.base_positions}"
        )
        yaws = np.asarray(self.base_yaws_deg, dtype=float)
        ok = yaws.shape == (n,) and bool(np.all(np.isfinite(yaws)))
        require(ok, "base_yaws_deg", f"must be {n} finite angles (deg), got {self.base_yaws_deg}")
        positive(self, "ik_tolerance", "ik_damping")
        at_least(self, 1, "ik_max_iters")
        at_least(self, 0, "collision_depth")


@ROBOTS.register("two_fingers", config=TwoFingersConfig)
class TwoFingerPlatform:
    """Two 3-DoF FingerPro fingers (the TriFinger family) mounted above the cube workspace, facing each other.

    Each finger is the ``robot_properties_fingers`` FingerPro URDF loaded with pinocchio and placed so that
    its ``finger_base_link`` frame (on the first joint's axis, where TriFinger's three fingers meet) sits at
    ``base_positions[i]``, turned by ``base_yaws_deg[i]`` about the world z axis, exactly as
    ``trifingerpro.urdf`` mounts its fingers at 0, -120 and -240 deg around a holder 0.29 m above the
    floor. A FingerPro at yaw 0 hangs on the +y side of its base with its knee pointing to +y, so by
    default finger 0 (yaw 0) works from +y and finger 1 (yaw 180) from -y. The default mounts are
    0.32 m high (from TriFinger's 0.29 m the top of a cube lifted by 10 cm is out of reach for two
    thirds of the poses) and 6 cm
    apart along x, each shifted against the bias of its first joint's asymmetric limits
    [-0.33, 1.0] rad. With them, for the cube anywhere in xy +-8 cm, yaw +-135 deg, lifted 0-10 cm,
    each finger reaches the side face turned towards it and the top face (checked on a 5 x 5 x 55 x 3
    grid of poses), and at yaw 0 not the face turned away.

    World frame: z up, ground plane z = 0; lengths in m, angles in rad unless named ``_deg``. Joint
    vectors are (3,) in URDF order ``JOINT_NAMES``. Object poses are (7,) [x, y, z, qx, qy, qz, qw] of
    the object frame (centre of mass) in the world.

    Kinematics are evaluated by a batched NumPy kernel that reads the joint placements and axes from the
    pinocchio model (checked against ``pin.framesForwardKinematics`` in the tests), so that many IK
    problems are solved at once.

    Args:
        cfg: the parameters below (``TwoFingersConfig``; or its keys as keywords).
        base_positions: (2, 3) world position of each finger's ``finger_base_link``, m.
        base_yaws_deg: (2,) rotation of each finger about the world z axis, deg.
        ik_tolerance: largest tip-to-target distance that counts as reached, m (SPEC: 0.02).
        ik_damping: damping eps of the pseudo-inverse J^T (J J^T + eps I)^-1 (SPEC: 1e-3).
        ik_max_iters: damped Newton iterations per IK attempt (SPEC: 100).
        collision_depth: deepest allowed penetration of a non-tip link into the object, m (SPEC: 0.03).

    Attributes:
        n_fingers: 2.
        q_nominal: (2, 3) rest posture of each finger, rad.
        lower_limits, upper_limits: (3,) joint limits, rad (the URDF's soft limits).
        models: the two pinocchio models, each with its base placement built in (world frame).
        tip_frame_ids: id of ``TIP_FRAME`` in each model.
        root_placements: (4, 4) world pose of each finger's URDF root link, to place the same URDF in a
            physics simulator.
    """

    n_fingers: int = 2

    def __init__(self, cfg: TwoFingersConfig | None = None, **params: Any) -> None:
        cfg = configure(TwoFingersConfig, cfg, params)
        self.cfg = cfg
        self.base_positions = np.asarray(cfg.base_positions, dtype=float)
        self.base_yaws_deg = np.asarray(cfg.base_yaws_deg, dtype=float)
        self.ik_tolerance, self.ik_damping = cfg.ik_tolerance, cfg.ik_damping
        self.ik_max_iters, self.collision_depth = cfg.ik_max_iters, cfg.collision_depth

        self._load_models()
        self.q_nominal = np.tile(np.array(_Q_NOMINAL), (self.n_fingers, 1))
        self._seeds = np.clip(np.array(_IK_SEEDS), self.lower_limits, self.upper_limits)
        self._last_q = self.q_nominal.copy()  # warm start of inverse_kinematics, per finger
        # reachable() keeps no state here: its warm starts live in the caller's ``warm_start`` dict, one
        # per sweep along a trajectory, so that one task's answers never depend on another's.

    # ------------------------------------------------------------------ set-up
    def _load_models(self) -> None:
        import pinocchio as pin

        urdf = str(fingerpro_urdf())
        self.models: list[Any] = []
        self.tip_frame_ids: list[int] = []
        self.root_placements: list[np.ndarray] = []  # (4, 4) world pose of each URDF root link
        for i in range(self.n_fingers):
            model = pin.buildModelFromUrdf(urdf)
            data = model.createData()
            pin.framesForwardKinematics(model, data, pin.neutral(model))
            # World placement of the URDF root such that finger_base_link lands on the requested mount.
            mount = pin.SE3(_rot_z(np.deg2rad(self.base_yaws_deg[i])), self.base_positions[i])
            root = mount * data.oMf[model.getFrameId(BASE_FRAME)].inverse()
            # Build the base placement into the model: the first joint and the frames fixed to the world.
            for j in range(1, model.njoints):
                if model.parents[j] == 0:
                    model.jointPlacements[j] = root * model.jointPlacements[j]
            for frame in model.frames:
                if frame.parentJoint == 0 and frame.name != "universe":
                    frame.placement = root * frame.placement
            if not model.existFrame(TIP_FRAME):
                raise ValueError(f"FingerPro URDF {urdf} has no frame '{TIP_FRAME}'")
            self.models.append(model)
            self.tip_frame_ids.append(model.getFrameId(TIP_FRAME))
            self.root_placements.append(root.homogeneous.copy())

        model = self.models[0]
        if model.nq != 3 or [model.names[j] for j in range(1, model.njoints)] != list(JOINT_NAMES):
            raise ValueError(f"unexpected FingerPro joints {list(model.names)[1:]} in {urdf}")
        self.lower_limits = np.array(model.lowerPositionLimit, dtype=float)
        self.upper_limits = np.array(model.upperPositionLimit, dtype=float)

        # Kinematic constants of the NumPy kernel (identical chains, only the first placement differs).
        self._axes = np.array([_joint_axis(model.joints[j]) for j in (1, 2, 3)])  # (3 joints, 3) local
        self._axis_skew = skew(np.asarray(self._axes))  # (3, 3, 3)
        self._axis_skew_sq = self._axis_skew @ self._axis_skew
        self._eye3 = np.eye(3)
        self._m1_rot = np.array([m.jointPlacements[1].rotation for m in self.models])  # (F, 3, 3) world
        self._m1_pos = np.array([m.jointPlacements[1].translation for m in self.models])  # (F, 3) world
        self._m_rot = np.array([model.jointPlacements[j].rotation for j in (2, 3)])  # (2, 3, 3)
        self._m_pos = np.array([model.jointPlacements[j].translation for j in (2, 3)])  # (2, 3)
        tip = model.frames[self.tip_frame_ids[0]]
        if tip.parentJoint != 3:
            raise ValueError(f"'{TIP_FRAME}' is not attached to the last joint")
        self._tip_local = np.array(tip.placement.translation)  # (3,) in the frame of joint 3

        # Link sample points in the frames of their joints, and their capsule radii.
        points, owner, radii = [], [], []
        for j, (start, end, radius) in enumerate(_LINK_CAPSULES):
            start_a, end_a = np.array(start), np.array(end)
            n = max(2, int(np.ceil(np.linalg.norm(end_a - start_a) / _LINK_SAMPLE_SPACING_M)) + 1)
            for s in np.linspace(0.0, 1.0, n):
                points.append(start_a + s * (end_a - start_a))
                owner.append(j)
                radii.append(radius)
        self._link_points_local = np.array(points)  # (P, 3)
        self._link_owner = np.array(owner)  # (P,) joint index 0..2
        self._link_radii = np.array(radii)  # (P,)

    # ------------------------------------------------------------------ kinematics kernel
    def _joint_rotations(self, q: np.ndarray) -> np.ndarray:
        """(N, 3, 3, 3) rotation of each joint about its axis (Rodrigues) for joint vectors q (N, 3)."""
        s = np.sin(q)[..., None, None]
        c = np.cos(q)[..., None, None]
        return self._eye3 + s * self._axis_skew + (1.0 - c) * self._axis_skew_sq

    def _chain(self, fingers: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World frames of the three joints and the tip position.

        Args:
            fingers: (N,) finger index of each row.
            q: (N, 3) joint positions, rad.

        Returns:
            rot (N, 3, 3, 3): world rotation of joint frames 1..3 (after their own rotation);
            pos (N, 3, 3): world origins of joints 1..3, m; tip (N, 3): world tip position, m.
        """
        n = len(q)
        rq = self._joint_rotations(q)
        rot = np.empty((n, 3, 3, 3))
        pos = np.empty((n, 3, 3))
        rot[:, 0] = self._m1_rot[fingers] @ rq[:, 0]
        pos[:, 0] = self._m1_pos[fingers]
        pos[:, 1] = pos[:, 0] + rot[:, 0] @ self._m_pos[0]
        rot[:, 1] = rot[:, 0] @ self._m_rot[0] @ rq[:, 1]
        pos[:, 2] = pos[:, 1] + rot[:, 1] @ self._m_pos[1]
        rot[:, 2] = rot[:, 1] @ self._m_rot[1] @ rq[:, 2]
        tip = pos[:, 2] + rot[:, 2] @ self._tip_local
        return rot, pos, tip

    def _tip_and_jacobian(self, fingers: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip positions (N, 3) and their Jacobians (N, 3, 3) in the world frame (m, m/rad)."""
        rot, pos, tip = self._chain(fingers, q)
        w = rot @ self._axes[:, :, None]  # (N, joint, 3, 1): world axes
        w = w[..., 0]
        r = tip[:, None, :] - pos  # (N, joint, 3): lever arms
        jac = np.empty((len(q), 3, 3))  # (N, xyz, joint): column k = w_k x r_k
        jac[:, 0] = w[..., 1] * r[..., 2] - w[..., 2] * r[..., 1]
        jac[:, 1] = w[..., 2] * r[..., 0] - w[..., 0] * r[..., 2]
        jac[:, 2] = w[..., 0] * r[..., 1] - w[..., 1] * r[..., 0]
        return tip, jac

    def _link_points_world(self, fingers: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(N, P, 3) world positions of the link sample points, m."""
        rot, pos, _ = self._chain(fingers, q)
        r = rot[:, self._link_owner]  # (N, P, 3, 3)
        return pos[:, self._link_owner] + (r @ self._link_points_local[:, :, None])[..., 0]

    def _penetration(
        self, fingers: np.ndarray, q: np.ndarray, rot: np.ndarray, pos: np.ndarray, half_size: np.ndarray
    ) -> np.ndarray:
        """(N,) deepest penetration (m, >= 0) of the link capsules into the box of pose (rot, pos)."""
        pts = self._link_points_world(fingers, q) - pos  # (N, P, 3)
        local = pts @ rot  # world -> object frame: R^T p, row-wise
        depth = self._link_radii - box_signed_distance(local, half_size)
        return np.maximum(depth.max(axis=-1), 0.0)

    # ------------------------------------------------------------------ IK kernel
    def _solve(
        self, fingers: np.ndarray, targets: np.ndarray, q_init: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Damped least-squares IK of many (finger, target) pairs at once, joint limits clamped.

        Levenberg-Marquardt style: full steps dq = J^T (J J^T + lam I)^-1 e (at most 0.6 rad per joint)
        with lam starting at ``ik_damping``; a step that does not reduce the error is rejected and lam
        grows tenfold, an accepted one shrinks it back. Joints held at a limit by the step are frozen for
        that step. A row stops when the error is below 0.1 mm, when it stalls (cannot move, or gains
        less than 0.5 % of its error: at a limit or out of reach) or after ``ik_max_iters`` iterations.

        Args:
            fingers: (N,) finger index per row. targets: (N, 3) world, m. q_init: (N, 3) rad.

        Returns:
            q (N, 3) rad and the remaining tip error (N,) m.
        """
        q = np.clip(q_init, self.lower_limits, self.upper_limits)
        tip, jac = self._tip_and_jacobian(fingers, q)
        err_vec = targets - tip
        err = np.linalg.norm(err_vec, axis=1)
        lam = np.full(len(q), self.ik_damping)
        active = np.flatnonzero(err > _IK_CONVERGED_M)
        eye = np.eye(3)[None]
        for _ in range(self.ik_max_iters):
            if active.size == 0:
                break
            q_a, j, e_a = q[active], jac[active], err_vec[active]
            damping = lam[active, None, None] * eye
            dq = _dls_step(j, e_a, damping)
            # Joints at a limit that the step pushes further out are frozen and the step is recomputed
            # with the others, so that the solve slides along the limit instead of stalling on it.
            blocked = ((q_a <= self.lower_limits + 1e-9) & (dq < 0)) | (
                (q_a >= self.upper_limits - 1e-9) & (dq > 0)
            )
            rows = np.flatnonzero(blocked.any(axis=1))
            if rows.size:
                free = ~blocked[rows]
                dq[rows] = _dls_step(j[rows] * free[:, None, :], e_a[rows], damping[rows]) * free
            scale = np.minimum(1.0, _IK_MAX_STEP_RAD / np.maximum(np.abs(dq).max(axis=1), 1e-12))
            q_new = np.clip(q_a + scale[:, None] * dq, self.lower_limits, self.upper_limits)
            stuck = np.abs(q_new - q_a).max(axis=1) < 1e-9
            tip_new, jac_new = self._tip_and_jacobian(fingers[active], q_new)
            e_new = targets[active] - tip_new
            err_new = np.linalg.norm(e_new, axis=1)
            better = err_new < err[active]
            progress = err[active] - err_new
            acc = active[better]
            q[acc], jac[acc] = q_new[better], jac_new[better]
            err_vec[acc], err[acc] = e_new[better], err_new[better]
            lam[acc] = np.maximum(lam[acc] * 0.1, self.ik_damping)
            rej = active[~better]
            lam[rej] *= 10.0
            done = (err[active] <= _IK_CONVERGED_M) | (lam[active] >= _IK_MAX_DAMPING) | stuck
            done |= better & (progress < np.maximum(_IK_MIN_PROGRESS_M, _IK_MIN_PROGRESS_REL * err[active]))
            active = active[~done]
        return q, err

    def _solve_with_seeds(
        self,
        fingers: np.ndarray,
        targets: np.ndarray,
        q_init: np.ndarray,
        may_reseed: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``_solve`` from q_init, then from every seed posture for the rows that missed the tolerance.

        Args:
            fingers, targets, q_init: as for ``_solve``.
            may_reseed: optional (N,) bool; rows where it is False are not retried from the seeds.
        """
        q, err = self._solve(fingers, targets, q_init)
        missed = err > self.ik_tolerance
        if may_reseed is not None:
            missed &= may_reseed
        miss = np.flatnonzero(missed)
        if miss.size:
            n_seeds = len(self._seeds)
            rows = np.repeat(miss, n_seeds)
            q_s, err_s = self._solve(fingers[rows], targets[rows], np.tile(self._seeds, (miss.size, 1)))
            err_s = err_s.reshape(miss.size, n_seeds)
            best = err_s.argmin(axis=1)
            improved = err_s[np.arange(miss.size), best] < err[miss]
            pick = np.arange(miss.size) * n_seeds + best
            q[miss[improved]] = q_s[pick[improved]]
            err[miss[improved]] = err_s[np.arange(miss.size), best][improved]
        return q, err

    # ------------------------------------------------------------------ public API
    def _check_finger(self, finger: int) -> int:
        if not 0 <= int(finger) < self.n_fingers:
            raise IndexError(f"finger must be in 0..{self.n_fingers - 1}, got {finger}")
        return int(finger)

    def tip_position(self, finger: int, q: np.ndarray) -> np.ndarray:
        """World position of the fingertip (``TIP_FRAME``, the tip sphere's centre).

        Args:
            finger: 0 or 1.
            q: (3,) joint positions, rad.

        Returns:
            (3,) tip position in the world frame, m.
        """
        f = np.array([self._check_finger(finger)])
        return self._chain(f, np.asarray(q, dtype=float).reshape(1, 3))[2][0]

    def link_points(self, finger: int, q: np.ndarray) -> np.ndarray:
        """Sample points on the axes of the non-tip link capsules, world frame.

        Args:
            finger: 0 or 1.
            q: (3,) joint positions, rad.

        Returns:
            (P, 3) world positions, m (upper, middle then lower link, 1 cm apart).
        """
        f = np.array([self._check_finger(finger)])
        return self._link_points_world(f, np.asarray(q, dtype=float).reshape(1, 3))[0]

    def inverse_kinematics(
        self, finger: int, target_world: np.ndarray, q0: np.ndarray | None = None
    ) -> tuple[np.ndarray, float]:
        """Joint positions that put the fingertip at a world point (damped least squares, limits clamped).

        Starts from ``q0``, or else from this finger's last IK solution, so that consecutive calls for
        nearby targets converge in a few iterations; when that start misses ``ik_tolerance`` the solve is
        repeated from a few fixed postures and the best answer is kept.

        Args:
            finger: 0 or 1.
            target_world: (3,) target of the tip, world frame, m.
            q0: optional (3,) initial joint positions, rad.

        Returns:
            q: (3,) joint positions within the joint limits, rad.
            error_m: distance from the tip at q to the target, m (reached when <= ``ik_tolerance``).
        """
        f = self._check_finger(finger)
        start = self._last_q[f] if q0 is None else np.asarray(q0, dtype=float).reshape(3)
        q, err = self._solve_with_seeds(
            np.array([f]), np.asarray(target_world, dtype=float).reshape(1, 3), start.reshape(1, 3).copy()
        )
        self._last_q[f] = q[0]
        return q[0].copy(), float(err[0])

    def link_penetration(
        self, finger: int, q: np.ndarray, object_pose: np.ndarray, half_size: np.ndarray
    ) -> float:
        """Deepest penetration of the finger's non-tip links into a box-shaped object.

        Each non-tip link (upper, middle, lower; the tip sphere excluded) is a capsule around a segment
        fitted to its collision mesh, sampled every 1 cm; the penetration is the largest
        ``radius - signed_distance(point, box)`` over the samples, clipped at 0.

        Args:
            finger: 0 or 1.
            q: (3,) joint positions, rad.
            object_pose: (7,) [x, y, z, qx, qy, qz, qw] of the box centre in the world, m.
            half_size: (3,) half edge lengths of the box in its own frame, m.

        Returns:
            Penetration depth, m, >= 0 (0: no link touches the box).
        """
        f = np.array([self._check_finger(finger)])
        pose = np.asarray(object_pose, dtype=float)
        pen = self._penetration(
            f,
            np.asarray(q, dtype=float).reshape(1, 3),
            quat_to_matrix(pose[3:7]),
            pose[:3],
            np.asarray(half_size, dtype=float),
        )
        return float(pen[0])

    def reachable(
        self,
        object_pose: np.ndarray,
        points_obj: np.ndarray,
        half_size: np.ndarray,
        *,
        warm_start: dict[int, Any] | None = None,
    ) -> np.ndarray:
        """Which finger can put its tip on which point of the object without its links entering it.

        The kinematic filter of the tree search's expansion (paper, Appendix A): a finger reaches a point
        when IK brings the tip within ``ik_tolerance`` of it AND no non-tip link penetrates the box deeper
        than ``collision_depth``. All 2·S IK problems are solved in one batch. Without ``warm_start``
        every call starts from the rest posture ``q_nominal`` (then the seed postures), so its answer
        depends on its arguments only. A sweep along a trajectory passes one ``warm_start`` dict, owned
        by the caller (e.g. one per task), to every call: each call then starts from the solutions of
        the previous call of that sweep with the same S, and a point that this start misses is retried
        from the seed postures, except where those seeds already failed for a target less than 1 cm away
        (the warm start is then the best of those attempts). The answers of a sweep then depend on its
        own poses only, never on other sweeps. The IK stops within 0.1 mm of a target, so a point at the
        edge of the collision margin may be accepted from one start and refused from another.
        Measured on the 2-core development machine (one thread, shared with other jobs; S = 5 face
        centres of the 0.1 m cube; ``time.perf_counter`` over 3000 consecutive calls on a random walk
        through the task range, best of 3): 0.55 ms per call for steps of 5 mm and 1-5 deg, 0.67 ms for
        10 mm and 10 deg (one ``warm_start``), 0.94 ms with no warm start (random poses).

        Args:
            object_pose: (7,) [x, y, z, qx, qy, qz, qw] of the object frame in the world, m.
            points_obj: (S, 3) target points in the OBJECT frame, m (e.g. the contact surfaces' centres).
            half_size: (3,) half edge lengths of the object's box, m.
            warm_start: optional dict of one sweep, empty at its start and then left to this method: it
                holds, per S, the last joint solutions (2·S, 3) rad and, per row, the world target at
                which the seeds last failed (NaN when they did not).

        Returns:
            (n_fingers, S) bool, True where the finger reaches the point.
        """
        pose = np.asarray(object_pose, dtype=float)
        pts = np.asarray(points_obj, dtype=float).reshape(-1, 3)
        n_pts = len(pts)
        rot, pos = quat_to_matrix(pose[3:7]), pose[:3]
        targets = np.tile(pts @ rot.T + pos, (self.n_fingers, 1))  # (F*S, 3) world
        fingers = np.repeat(np.arange(self.n_fingers), n_pts)
        cache = None if warm_start is None else warm_start.get(n_pts)
        if cache is None:
            q_init = np.repeat(self.q_nominal, n_pts, axis=0)
            seeded_at = np.full_like(targets, np.nan)
        else:
            q_init, seeded_at = cache[0].copy(), cache[1]
        # NaN distances (never seeded) compare False, so those rows may be reseeded.
        may_reseed = ~(np.linalg.norm(targets - seeded_at, axis=1) < _RESEED_DISTANCE_M)
        q, err = self._solve_with_seeds(fingers, targets, q_init, may_reseed)
        missed = err > self.ik_tolerance
        seeded_at = np.where((missed & may_reseed)[:, None], targets, seeded_at)
        seeded_at[~missed] = np.nan
        if warm_start is not None:
            warm_start[n_pts] = (q, seeded_at)
        pen = self._penetration(fingers, q, rot, pos, np.asarray(half_size, dtype=float))
        ok = (err <= self.ik_tolerance) & (pen <= self.collision_depth)
        return ok.reshape(self.n_fingers, n_pts)

    # ------------------------------------------------------------------ control (execution in physics)
    def tip_jacobian(self, finger: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fingertip's world position and its translational Jacobian.

        Args:
            finger: 0 or 1.
            q: (3,) joint positions, rad.

        Returns:
            tip (3,) world position of ``TIP_FRAME``, m; jac (3, 3) d tip / d q in the world frame, m/rad
            (column k: joint k's world axis x its lever arm to the tip).
        """
        f = np.array([self._check_finger(finger)])
        tip, jac = self._tip_and_jacobian(f, np.asarray(q, dtype=float).reshape(1, 3))
        return tip[0], jac[0]

    def gravity_torque(self, finger: int, q: np.ndarray, gravity: float = 9.81) -> np.ndarray:
        """(3,) joint torques (N.m) that hold the finger's links still against gravity (world -z).

        Computed by pinocchio's ``computeGeneralizedGravity`` on the finger's model (the URDF's link
        masses and centres of mass, the base placement built in).
        """
        import pinocchio as pin

        f = self._check_finger(finger)
        model = self.models[f]
        if not hasattr(self, "_gravity_data"):
            self._gravity_data = [m.createData() for m in self.models]
        model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        tau = pin.computeGeneralizedGravity(model, self._gravity_data[f], np.asarray(q, dtype=float))
        return np.array(tau, dtype=float)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (N, 3) arrays (np.cross costs more for small N)."""
    out = np.empty_like(u)
    out[:, 0] = u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1]
    out[:, 1] = u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2]
    out[:, 2] = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return out


def _dls_step(jac: np.ndarray, err: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """Damped least-squares steps J^T (J J^T + D)^-1 e: jac (N, 3, 3), err (N, 3), damping (N, 3, 3)."""
    jt = np.swapaxes(jac, 1, 2)
    return (jt @ _solve_spd3(jac @ jt + damping, err))[..., 0]


def _solve_spd3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve the batched 3x3 systems a x = b (Cramer's rule; a is (N, 3, 3) symmetric positive definite).

    Returns:
        (N, 3, 1) solutions, shaped for a following matmul.
    """
    c0 = _cross(a[:, 1], a[:, 2])
    c1 = _cross(a[:, 2], a[:, 0])
    c2 = _cross(a[:, 0], a[:, 1])
    det = (a[:, 0] * c0).sum(axis=1)
    x = (c0 * b[:, 0:1] + c1 * b[:, 1:2] + c2 * b[:, 2:3]) / det[:, None]
    return x[:, :, None]


def _joint_axis(joint: Any) -> np.ndarray:
    """Unit rotation axis (3,) of a pinocchio revolute joint model, in the joint's frame."""
    kind = joint.shortname()
    fixed = {
        "JointModelRX": (1.0, 0.0, 0.0),
        "JointModelRY": (0.0, 1.0, 0.0),
        "JointModelRZ": (0.0, 0.0, 1.0),
    }
    if kind in fixed:
        return np.array(fixed[kind])
    if kind == "JointModelRevoluteUnaligned":
        axis = np.array(joint.extract().axis, dtype=float)
        return axis / np.linalg.norm(axis)
    raise ValueError(f"the finger kinematics support revolute joints only, got {kind}")
