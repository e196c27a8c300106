"""A planar camera and the calibrations of the positioning task.

Used by :mod:`ilc.tasks.target_positioning`.

:class:`Camera` maps world points to camera coordinates, ``x_cam = s R(φ) p + o``;
:func:`default_camera` is the true camera of the positioning experiment and
:func:`default_model_camera` the learner's (wrong) calibration of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ilc._validate import as_array

__all__ = [
    "Camera",
    "default_camera",
    "default_model_camera",
]


def _rotation(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Camera:
    """A planar camera: ``x_cam = scale * R(angle) @ p + offset``.

    Parameters
    ----------
    angle : float, default 0
        Rotation of the camera axes relative to the world axes (rad).
    scale : float, default 1
        Camera units per metre, positive.
    offset : tuple of float, default (0, 0)
        Camera coordinates of the world origin (the shoulder).

    Raises
    ------
    ValueError
        If a parameter is NaN or infinite, or ``scale`` is not positive.
    DimensionError
        If ``offset`` is not shaped (2,).

    Examples
    --------
    >>> cam = Camera(angle=np.pi / 2, scale=2.0, offset=(1.0, 0.0))
    >>> cam.project([1.0, 0.0]).round(12) + 0.0
    array([1., 2.])
    >>> cam.unproject(cam.project([0.3, -0.2])).round(12)
    array([ 0.3, -0.2])
    """

    angle: float = 0.0
    scale: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        angle = float(as_array(self.angle, "angle", shape=()))
        scale = float(as_array(self.scale, "scale", shape=()))
        if not scale > 0:
            raise ValueError(f"camera scale must be positive, got {scale}")
        offset = as_array(self.offset, "offset", shape=(2,))
        object.__setattr__(self, "angle", angle)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "offset", (float(offset[0]), float(offset[1])))

    @property
    def matrix(self) -> np.ndarray:
        """The linear part ``scale * R(angle)``, shape (2, 2)."""
        return self.scale * _rotation(self.angle)

    def project(self, p) -> np.ndarray:
        """Camera coordinates of the world point ``p`` (2,)."""
        return self.matrix @ as_array(p, "p", shape=(2,)) + np.array(self.offset)

    def unproject(self, x) -> np.ndarray:
        """World point seen at camera coordinates ``x`` (2,) (the inverse of :meth:`project`)."""
        x = as_array(x, "x", shape=(2,))
        return _rotation(-self.angle) @ (x - np.array(self.offset)) / self.scale

    def symbolic(self, p):
        """The projection of a CasADi expression ``p`` (2×1)."""
        return ca.mtimes(ca.DM(self.matrix), p) + ca.DM(self.offset)


def default_camera() -> Camera:
    """The true camera: rotated 10°, unit scale, origin seen at (5, −2) cm."""
    return Camera(angle=math.radians(10.0), scale=1.0, offset=(0.05, -0.02))


def default_model_camera() -> Camera:
    """The model's calibration of :func:`default_camera`: +3°, scale +4 %, offset (+3, −2) cm."""
    return Camera(angle=math.radians(13.0), scale=1.04, offset=(0.08, -0.04))
