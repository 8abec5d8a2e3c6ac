"""Offscreen frames and teardown shared by the simulators of one backend (the Solo12 and the finger scenes).

Mixins: a simulator class that has the attributes named below gets ``render`` and ``close`` from them.
- :class:`MuJoCoOffscreen`: ``_mj`` (the mujoco module), ``model``, ``data``, ``_renderers`` (dict),
  ``_render_failed`` (bool) and ``_require()`` (the data, or an error before ``load``).
- :class:`PyBulletOffscreen`: ``_pb`` (the pybullet module), ``_client`` and ``_require()`` (the client);
  ``_far_m`` is the far clipping plane (m).
"""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger(__name__)

OFFSCREEN_SIZE = (1920, 1080)  # largest render size, pixels (MuJoCo's offscreen buffer)


class MuJoCoOffscreen:
    """``render`` with ``mujoco.Renderer`` (one per image size) and ``close`` for a MuJoCo simulator."""

    def render(
        self, *, width: int, height: int, target: np.ndarray, distance: float, yaw: float, pitch: float
    ) -> np.ndarray | None:
        """(height, width, 3) uint8 image with ``mujoco.Renderer``, or None where no GL context exists."""
        d = self._require()
        if not 1 <= int(width) <= OFFSCREEN_SIZE[0] or not 1 <= int(height) <= OFFSCREEN_SIZE[1]:
            raise ValueError(f"width and height must be within 1..{OFFSCREEN_SIZE}, got {width} x {height}")
        if self._render_failed:
            return None
        key = (int(width), int(height))
        try:
            if key not in self._renderers:
                self._renderers[key] = self._mj.Renderer(self.model, height=key[1], width=key[0])
            renderer = self._renderers[key]
            camera = self._mj.MjvCamera()
            camera.lookat[:] = np.asarray(target, dtype=float)
            camera.distance, camera.azimuth, camera.elevation = float(distance), float(yaw), float(pitch)
            renderer.update_scene(d, camera=camera)
            return np.asarray(renderer.render(), dtype=np.uint8).copy()
        except Exception as err:  # no GL context (EGL/OSMesa/GLFW missing): rendering is optional
            log.warning("MuJoCo offscreen rendering is unavailable (%s); render() returns None", err)
            self._render_failed = True
            return None

    def close(self) -> None:
        """Free the renderers and drop the model; ``load`` must be called again before any other use."""
        for renderer in self._renderers.values():
            try:
                renderer.close()
            except Exception:  # a renderer whose context failed has nothing to free
                pass
        self._renderers.clear()
        self.model = self.data = None


class PyBulletOffscreen:
    """``render`` with PyBullet's software renderer (DIRECT mode) and ``close`` for a PyBullet simulator."""

    _far_m = 20.0

    def render(
        self, *, width: int, height: int, target: np.ndarray, distance: float, yaw: float, pitch: float
    ) -> np.ndarray | None:
        """(height, width, 3) uint8 image from PyBullet's software renderer (works in DIRECT mode)."""
        p = self._require()
        if int(width) < 1 or int(height) < 1:
            raise ValueError(f"width and height must be >= 1 pixel, got {width} x {height}")
        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=np.asarray(target, dtype=float).tolist(),
            distance=float(distance),
            yaw=float(yaw),
            pitch=float(pitch),
            roll=0.0,
            upAxisIndex=2,
        )
        proj = p.computeProjectionMatrixFOV(fov=60.0, aspect=width / height, nearVal=0.01, farVal=self._far_m)
        _, _, rgba, _, _ = p.getCameraImage(
            int(width), int(height), view, proj, renderer=self._pb.ER_TINY_RENDERER
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(int(height), int(width), 4)[..., :3].copy()

    def close(self) -> None:
        """Disconnect this instance's PyBullet client."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None
