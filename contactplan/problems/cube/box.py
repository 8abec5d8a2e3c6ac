"""The manipulated box: size, mass, inertia, friction, contact surfaces and bottom corners (object frame)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Surface order of the plan format's example: +x, -x, +y, -y, top (+z). The bottom face has no surface.
_FACE_AXES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0))
_FACE_TANGENTS = {0: ((0, 1, 0), (0, 0, 1)), 1: ((1, 0, 0), (0, 0, 1)), 2: ((1, 0, 0), (0, 1, 0))}


@dataclass(frozen=True)
class Box:
    """A rigid box whose body frame sits at its centre of mass, axes along its edges.

    Attributes:
        size: (3,) edge lengths, m.
        mass: kg.
        mu: finger-object Coulomb friction coefficient.
        mu_env: object-ground Coulomb friction coefficient.
        gravity: m/s², acting along -z of the world.
        surface_margin: fraction of each face that a contact surface covers (0.8: an 8 cm square on 10 cm).
        centers, normals: (5, 3) surface centres and INWARD unit normals, object frame.
        tangents: (5, 2, 3) an orthonormal pair spanning each surface.
        half_extents: (5, 2) half sizes of each surface along its tangents, m.
        corners: (4, 3) the bottom corners, object frame.
    """

    size: tuple[float, float, float] = (0.1, 0.1, 0.1)
    mass: float = 0.5
    mu: float = 0.8
    mu_env: float = 0.8
    gravity: float = 9.81
    surface_margin: float = 0.8
    centers: np.ndarray = field(init=False, repr=False)
    normals: np.ndarray = field(init=False, repr=False)
    tangents: np.ndarray = field(init=False, repr=False)
    half_extents: np.ndarray = field(init=False, repr=False)
    corners: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        size = np.asarray(self.size, dtype=float)
        checks = {
            "problem.size": size.shape == (3,) and bool(np.all(size > 0)),
            "problem.mass": self.mass > 0,
            "problem.mu": self.mu > 0,
            "problem.mu_env": self.mu_env >= 0,
            "problem.gravity": self.gravity >= 0,
            "problem.surface_margin": 0 < self.surface_margin <= 1,
        }
        for key, ok in checks.items():
            if not ok:
                raise ValueError(f"{key} has an impossible value ({getattr(self, key.split('.')[1])!r})")
        half = size / 2
        centers, normals, tangents, extents = [], [], [], []
        for axis, sign in _FACE_AXES:
            c = np.zeros(3)
            c[axis] = sign * half[axis]
            t = np.array(_FACE_TANGENTS[axis], dtype=float)
            centers.append(c)
            normals.append(0.0 - c / half[axis])
            tangents.append(t)
            extents.append(self.surface_margin * np.abs(t) @ half)
        corners = np.array([[sx * half[0], sy * half[1], -half[2]] for sx in (-1, 1) for sy in (-1, 1)])
        for name, value in (
            ("centers", np.array(centers)),
            ("normals", np.array(normals)),
            ("tangents", np.array(tangents)),
            ("half_extents", np.array(extents)),
            ("corners", corners),
        ):
            object.__setattr__(self, name, value)

    @property
    def n_surfaces(self) -> int:
        return len(self.centers)

    @property
    def half_size(self) -> np.ndarray:
        return np.asarray(self.size, dtype=float) / 2

    @property
    def inertia(self) -> np.ndarray:
        """(3, 3) inertia about the centre of mass in the object frame, kg·m² (solid box)."""
        a, b, c = self.size
        return self.mass / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])

    @property
    def contact_frames(self) -> np.ndarray:
        """(5, 3, 3) per surface [t1 t2 n]: maps a local force (t1, t2, n) to the object frame."""
        return np.concatenate([self.tangents.transpose(0, 2, 1), self.normals[:, :, None]], axis=2)

    def surfaces_json(self) -> list[dict]:
        """The surfaces as the plan format lists them."""
        return [
            {
                "id": k,
                "center": self.centers[k].tolist(),
                "normal": self.normals[k].tolist(),
                "tangents": self.tangents[k].tolist(),
                "half_extents": self.half_extents[k].tolist(),
            }
            for k in range(self.n_surfaces)
        ]
