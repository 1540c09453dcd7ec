"""Line colours that show on the canvas as the colour asked for.

viser 1.1.1 hands a line-segment node's 8-bit colours to the canvas as linear light:
they skip the sRGB decoding that mesh and point-cloud colours get, and then pass
through the canvas's tone mapping (three.js's ACES filmic fit, exposure 1) and its
sRGB output. So #1B5E9A, the dark blue of the moment arrows, showed as the light blue
(114, 178, 205), and white as (226, 226, 226): the free-body arrows of every arm
looked washed out and their kinds hard to tell apart (measured in headless Chromium;
tests/test_browser_colours.py holds the rendered pixels to the palette).

``line_rgb`` inverts that chain, so a line shows the palette's colour. A colour the
chain cannot reach (a channel above about 226) is clipped to the nearest one it can.
viser's arrow nodes take their colours the same way but are lit as well: given
``line_rgb`` colours they show the palette's hue, lighter by their shading, where
sent as they are they looked nearly white (the 2-link arm's free-body arrows).
This leans on what the pinned client renders, not on an internal: with another viser
version (``TESTED`` false) colours pass unchanged, as the public API would have them.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from app.viser_compat import TESTED

__all__ = ["line_rgb", "line_rgbs", "shown_by_line"]

# three.js's ACES filmic fit (src/renderers/shaders/ShaderChunk/tonemapping_pars_fragment)
_EXPOSURE = 1.0 / 0.6  # toneMappingExposure (1) / 0.6
_IN = np.array(
    [[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]]
)
_OUT = np.array(
    [[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]]
)
_IN_INV = np.linalg.inv(_IN)
_OUT_INV = np.linalg.inv(_OUT)


def _fit(v: np.ndarray) -> np.ndarray:
    return (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)


def _fit_inverse(y: np.ndarray) -> np.ndarray:
    """The v >= 0 with _fit(v) = y (the positive root of the quadratic), for 0 <= y < 1."""
    a = 1.0 - 0.983729 * y
    b = 0.0245786 - 0.4329510 * y
    c = -(0.000090537 + 0.238081 * y)
    return (-b + np.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)


def _srgb_encode(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def _srgb_decode(s: np.ndarray) -> np.ndarray:
    return np.where(s <= 0.04045, s / 12.92, np.power((s + 0.055) / 1.055, 2.4))


def shown_by_line(rgb: np.ndarray) -> np.ndarray:
    """The 8-bit colour the pinned canvas shows for a line given 8-bit ``rgb`` (..., 3):
    linear light, tone-mapped, sRGB out (the model the browser test checks)."""
    linear = np.asarray(rgb, dtype=float) / 255.0 * _EXPOSURE
    mapped = np.clip(_fit(linear @ _IN.T) @ _OUT.T, 0.0, 1.0)
    return np.rint(255.0 * _srgb_encode(mapped)).astype(np.uint8)


def line_rgbs(rgb: np.ndarray) -> np.ndarray:
    """``line_rgb`` for an array (..., 3) of 8-bit colours; uint8 of the same shape."""
    wanted = np.asarray(rgb)
    if not TESTED:
        return wanted.astype(np.uint8)
    linear = _srgb_decode(wanted.astype(float) / 255.0)
    y = np.clip(linear @ _OUT_INV.T, 0.0, 0.99)  # what the fit must give, per channel
    v = _fit_inverse(y) @ _IN_INV.T / _EXPOSURE
    return np.rint(255.0 * np.clip(v, 0.0, 1.0)).astype(np.uint8)


@cache
def line_rgb(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    """The 8-bit colour to give a line-segment node so that the canvas shows ``rgb``."""
    r, g, b = line_rgbs(np.array(rgb)).tolist()
    return (int(r), int(g), int(b))
