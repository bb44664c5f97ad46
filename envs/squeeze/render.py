"""A picture of one squeeze for Squeeze-v0's ``render_mode="rgb_array"``.

A top view drawn with numpy (no OpenGL context needed, so it works wherever the env runs):
the two fingertips (grey) at the current gap, the object between them (its width along the
squeeze axis; it shortens as it is compressed and darkens with the strain), and on the right a
bar of the squeezing force against the object's overload limit (green below, red above). The
scale is fixed per env (the gripper's widest opening fills 80 % of the picture), so a video
shows the object deform.

>>> img = draw_squeeze(gap=0.03, width=0.04, strain=0.25, force=12.0, max_force=40.0,
...                    max_opening=0.085)
>>> img.shape, img.dtype.name
((240, 320, 3), 'uint8')
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["HEIGHT", "WIDTH", "draw_squeeze"]

#: Picture size, pixels.
HEIGHT, WIDTH = 240, 320
_BACKGROUND = (245, 245, 240)
_FINGER = (110, 110, 120)
_OBJECT_FREE = np.array([250.0, 200.0, 60.0])  # yellow foam
_OBJECT_CRUSHED = np.array([150.0, 70.0, 20.0])
_BAR_OK, _BAR_OVER, _BAR_FRAME = (60, 170, 80), (210, 50, 40), (60, 60, 60)


def _box(img: NDArray[np.uint8], x0: float, x1: float, y0: float, y1: float, rgb: object) -> None:
    """Fill the pixel box [x0, x1) × [y0, y1) (clipped to the picture)."""
    h, w = img.shape[:2]
    c0, c1 = int(np.clip(round(x0), 0, w)), int(np.clip(round(x1), 0, w))
    r0, r1 = int(np.clip(round(y0), 0, h)), int(np.clip(round(y1), 0, h))
    img[r0:r1, c0:c1] = np.asarray(rgb, dtype=np.uint8)


def draw_squeeze(
    gap: float,
    width: float,
    strain: float,
    force: float,
    max_force: float,
    max_opening: float,
) -> NDArray[np.uint8]:
    """Draw the fingertips, the object and the force bar; an (240, 320, 3) uint8 image.

    Parameters
    ----------
    gap : float
        Fingertip gap, m.
    width : float
        Free width of the object along the squeeze axis, m.
    strain : float
        Compression of the object (0 free, 1 flat).
    force : float
        Squeezing force, N.
    max_force : float
        The object's overload limit, N (the bar's mark).
    max_opening : float
        The gripper's widest opening, m (sets the scale).
    """
    img = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    img[:] = _BACKGROUND
    px = 0.8 * 250.0 / max(max_opening, width, 1e-6)  # pixels per m, 250 px drawing area
    cx, cy = 130.0, HEIGHT / 2
    half_obj = 0.5 * min(width, max(gap, 0.0)) * px
    e = float(np.clip(strain, 0.0, 1.0))
    colour = (1 - e) * _OBJECT_FREE + e * _OBJECT_CRUSHED
    tall = 0.25 * HEIGHT * (1.0 + 0.3 * e)  # the object bulges sideways as it is squeezed
    _box(img, cx - half_obj, cx + half_obj, cy - tall, cy + tall, colour.round())
    half_gap = 0.5 * max(gap, 0.0) * px
    finger = 0.3 * HEIGHT
    _box(img, cx - half_gap - 14, cx - half_gap, cy - finger, cy + finger, _FINGER)
    _box(img, cx + half_gap, cx + half_gap + 14, cy - finger, cy + finger, _FINGER)
    # force bar: full height = 2 × the overload limit
    top, bottom, x0 = 20.0, HEIGHT - 20.0, WIDTH - 50.0
    _box(img, x0 - 2, x0 + 22, top - 2, bottom + 2, _BAR_FRAME)
    _box(img, x0, x0 + 20, top, bottom, _BACKGROUND)
    frac = float(np.clip(force / (2.0 * max(max_force, 1e-9)), 0.0, 1.0))
    level = bottom - frac * (bottom - top)
    _box(img, x0, x0 + 20, level, bottom, _BAR_OVER if force > max_force else _BAR_OK)
    mark = 0.5 * (top + bottom)
    _box(img, x0 - 6, x0 + 26, mark - 1, mark + 1, _BAR_FRAME)
    return img
