"""The camera's lens: view and projection matrices, projecting points to pixels, and the
view ray through a pixel down to the floor.

Pure numpy. A :class:`Lens` is the optics of a camera whose pose something else decides
(:class:`game.render.camera.FollowCamera` moves it with springs): a subclass provides
``position`` and ``forward`` and ``params`` with ``fov_y_deg``, ``near`` and ``far``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

_UP = np.array([0.0, 1.0, 0.0])


class Projection(NamedTuple):
    """Result of :meth:`Lens.project`.

    Attributes
    ----------
    pixels : (N, 2) float64
        Pixel coordinates, origin top-left, y down. Meaningless where ``visible`` is False
        behind the camera.
    depth : (N,) float64
        Distance in front of the eye along the view axis, metres (negative = behind).
    visible : (N,) bool
        In front of the near plane and inside the view.
    """

    pixels: np.ndarray
    depth: np.ndarray
    visible: np.ndarray


class Lens:
    """Matrices and picking for a camera at ``position`` looking along ``forward``.

    Attributes a subclass provides
    ------------------------------
    position : (3,) float, eye position, metres
    forward : (3,) float, unit view direction, never parallel to the up axis
    params : with ``fov_y_deg`` (vertical field of view, degrees), ``near`` and ``far``
        (clip planes, metres)
    """

    params: Any
    position: np.ndarray
    forward: np.ndarray

    def _basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Right, up and forward unit vectors of the view (right = screen-right)."""
        f = self.forward
        s = np.cross(f, _UP)
        s /= np.linalg.norm(s)  # pitch is clamped below 90 deg, so f is never parallel to up
        u = np.cross(s, f)
        return s, u, f

    # ----------------------------------------------------------------- matrices
    def view_matrix(self) -> np.ndarray:
        """World-to-eye transform.

        Returns
        -------
        (4, 4) float64
            Column-vector convention: ``eye = V @ [x, y, z, 1]``. The eye looks down -Z.
        """
        s, u, f = self._basis()
        e = self.position
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = s, u, -f
        m[0, 3], m[1, 3], m[2, 3] = -s @ e, -u @ e, f @ e
        return m

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """Perspective projection (like ``gluPerspective``).

        Parameters
        ----------
        aspect : float
            Width / height of the viewport (> 0).

        Returns
        -------
        (4, 4) float64
            Column-vector convention, clip = P @ eye.
        """
        if not aspect > 0.0:
            raise ValueError(f"aspect must be > 0, got {aspect}")
        p = self.params
        f = 1.0 / math.tan(math.radians(p.fov_y_deg) / 2.0)
        n, fa = p.near, p.far
        m = np.zeros((4, 4))
        m[0, 0] = f / aspect
        m[1, 1] = f
        m[2, 2] = (fa + n) / (n - fa)
        m[2, 3] = 2.0 * fa * n / (n - fa)
        m[3, 2] = -1.0
        return m

    # ----------------------------------------------------------------- picking
    def project(self, points: np.ndarray, width: int, height: int) -> Projection:
        """Project world points to pixels.

        Parameters
        ----------
        points : (N, 3) or (3,) float
            World points, metres.
        width, height : int
            Viewport size, pixels.

        Returns
        -------
        Projection
            ``pixels`` (N, 2), ``depth`` (N,) and ``visible`` (N,); see :class:`Projection`.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        mvp = self.projection_matrix(width / height) @ self.view_matrix()
        clip = pts @ mvp[:, :3].T + mvp[:, 3]
        w = clip[:, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = clip[:, :2] / w[:, None]
        pixels = np.stack([(ndc[:, 0] + 1.0) * 0.5 * width,
                           (1.0 - ndc[:, 1]) * 0.5 * height], axis=-1)
        # For a perspective matrix clip w is the distance along the view axis.
        visible = (w > self.params.near) & (np.abs(ndc) <= 1.0).all(axis=-1)
        return Projection(pixels, w, visible)

    def ray_from_pixel(
        self, px: float | np.ndarray, py: float | np.ndarray, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The view ray through a pixel.

        Parameters
        ----------
        px, py : float or array
            Pixel coordinates (origin top-left); arrays broadcast together.
        width, height : int
            Viewport size, pixels.

        Returns
        -------
        origin : (3,) float64
            The eye, metres.
        direction : (..., 3) float64
            Unit direction(s), shape of ``px``/``py`` broadcast plus (3,).
        """
        s, u, f = self._basis()
        tan_half = math.tan(math.radians(self.params.fov_y_deg) / 2.0)
        nx = 2.0 * np.asarray(px, dtype=np.float64) / width - 1.0
        ny = 1.0 - 2.0 * np.asarray(py, dtype=np.float64) / height
        nx, ny = np.broadcast_arrays(nx, ny)
        d = (f + (nx * tan_half * width / height)[..., None] * s
             + (ny * tan_half)[..., None] * u)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return self.position, d

    def pick_floor(
        self, px: float, py: float, width: int, height: int, max_distance: float = 200.0,
        eps: float = 1e-9,
    ) -> tuple[float, float] | None:
        """Where the ray through a pixel meets the floor y = 0.

        Parameters
        ----------
        px, py : float
            Pixel coordinates (origin top-left), e.g. a mouse click.
        width, height : int
            Viewport size, pixels.
        max_distance : float
            Hits farther than this from the eye (metres) count as misses: near the horizon a
            pixel covers kilometres, so such a pick is useless as a walk target.
        eps : float
            Rays with ``|direction.y| <= eps`` are parallel to the floor: a miss.

        Returns
        -------
        (x, z) or None
            The floor point in metres, or None for sky pixels and too-far hits.
        """
        origin, d = self.ray_from_pixel(px, py, width, height)
        d = d.reshape(3)
        if abs(d[1]) <= eps:
            return None
        t = -origin[1] / d[1]
        if t <= 0.0 or t > max_distance:
            return None
        hit = origin + t * d
        return float(hit[0]), float(hit[2])
