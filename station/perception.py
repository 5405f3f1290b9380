"""Colour segmentation of RGB-D images into object positions and suction points (OpenCV).

Each pixel is labelled with the nearest colour (CIELAB) among the scene's objects and the
known background colours, also in shade (fixtures, robots, sky); an object's mask is the
component of its label that best matches its colour, plus nearby components of the same
label (a bowl's rim). Its 3D points come from the depth image and the intrinsics; the
position is the top-surface centroid lowered by half the object's height, or for a sphere
the centre of the sphere of known radius fitted to its points (the detector knows which
object it sees, as an open-vocabulary detector would). The suction point is the most
distant internal point of the top surface's mask (cv2.distanceTransform, the role
polylabel plays in the paper) lifted to 3D.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from planners.actions import ObservedObject

# A pixel farther than this (CIELAB units) from every known colour is left unlabelled.
_MAX_LAB_DISTANCE = 25.0
_MIN_PIXELS = 12
_SHADES = (1.0, 0.8, 0.6, 0.4)


@dataclass(frozen=True)
class Intrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


def to_lab(rgb: np.ndarray) -> np.ndarray:
    """float32 CIELAB of uint8 RGB (any shape ending in 3)."""
    arr = np.asarray(rgb, dtype=np.float32).reshape(-1, 1, 3) / 255.0
    return cv2.cvtColor(arr, cv2.COLOR_RGB2Lab).reshape(np.shape(rgb))


def _box(mask: np.ndarray, pad: int = 0) -> tuple[slice, slice] | None:
    """Rows and columns of the bounding box of ``mask``'s nonzero pixels grown by ``pad``
    (clipped to the image), or None for an empty mask."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not len(rows):
        return None
    h, w = mask.shape
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + 1 + pad, h)),
            slice(max(cols[0] - pad, 0), min(cols[-1] + 1 + pad, w)))


def segment(rgb: np.ndarray, object_rgb: list, background_rgb: list) -> list[np.ndarray]:
    """One uint8 mask per entry of ``object_rgb`` (colours in [0, 1]): 2 on its anchor
    component, 1 on its other components of at least ``_MIN_PIXELS``, 0 elsewhere.

    Labels are computed once per distinct pixel colour (rendered images have few, in long
    runs along a row: only the runs' colours are sorted). The anchor is the component with
    the most pixels discounted by their mean colour distance, so an object's lit top beats a
    larger, shaded crescent of a similar-coloured neighbour; other components (a bowl's rim
    around its inner bottom) are kept for :func:`locate`. Components are found in the
    bounding box of their label's pixels, which holds them all.
    """
    c = rgb[..., :3].astype(np.int32)
    packed = ((c[..., 0] << 16) | (c[..., 1] << 8) | c[..., 2]).ravel()
    starts = np.flatnonzero(np.concatenate([[True], packed[1:] != packed[:-1]]))
    colors, run_color = np.unique(packed[starts], return_inverse=True)
    inverse = np.repeat(run_color.ravel(), np.diff(np.append(starts, packed.size)))
    unique_rgb = np.stack([(colors >> 16) & 255, (colors >> 8) & 255, colors & 255], axis=1)
    # Background colours also in shade: a robot link's dark side must not pass for an object.
    shaded = [np.array(c) * k for c in background_rgb for k in _SHADES]
    palette = to_lab(np.array(list(object_rgb) + shaded) * 255.0)
    dist = np.linalg.norm(to_lab(unique_rgb)[:, None, :] - palette[None, :, :], axis=2)
    label = np.argmin(dist, axis=1)
    nearest = dist[np.arange(len(label)), label]
    label[nearest > _MAX_LAB_DISTANCE] = -1
    label = label[inverse].reshape(rgb.shape[:2])
    nearest = nearest[inverse].reshape(rgb.shape[:2])
    masks = []
    for k in range(len(object_rgb)):
        mine = label == k
        mask = np.zeros(rgb.shape[:2], np.uint8)
        masks.append(mask)
        box = _box(mine)
        if box is None:
            continue
        n, comp, stats, _ = cv2.connectedComponentsWithStats(mine[box].astype(np.uint8))
        keep = [c for c in range(1, n) if stats[c, cv2.CC_STAT_AREA] >= _MIN_PIXELS]
        if not keep:
            continue
        sub, near = mask[box], nearest[box]
        sub[np.isin(comp, keep)] = 1
        score = [stats[c, cv2.CC_STAT_AREA] / (1.0 + (near[comp == c].mean() / 2.0) ** 2)
                 for c in keep]
        sub[comp == keep[int(np.argmax(score))]] = 2
    return masks


def deproject(u: np.ndarray, v: np.ndarray, depth: np.ndarray, K: Intrinsics,
              X_WC: np.ndarray) -> np.ndarray:
    """World points (N x 3) of pixels (u, v) with depths (m); X_WC a 4x4 camera pose."""
    p_C = np.stack([(u - K.cx) * depth / K.fx, (v - K.cy) * depth / K.fy, depth], axis=1)
    return p_C @ X_WC[:3, :3].T + X_WC[:3, 3]


def _fit_sphere(pts: np.ndarray, radius: float, guess: np.ndarray) -> np.ndarray:
    """Centre of the sphere of known ``radius`` through ``pts`` (Gauss-Newton)."""
    c = guess.copy()
    for _ in range(10):
        d = pts - c
        n = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        step = np.linalg.lstsq(-d / n[:, None], -(n - radius), rcond=None)[0]
        c += step
        if np.linalg.norm(step) < 1e-5:
            break
    return c


def _suction_pixel(mask: np.ndarray, row0: int = 0, col0: int = 0) -> tuple[int, int]:
    """The most distant internal pixel of ``mask`` (a crop whose first pixel is image pixel
    (``row0``, ``col0``)), as an image pixel; among near-ties (a rectangle's ridge) the one
    nearest the mask's centroid, so the choice is central and repeatable."""
    inner = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    v, u = np.nonzero(inner >= inner.max() - 0.5)
    mv, mu = np.nonzero(mask)
    cv_, cu = np.mean([mv + row0, mu + col0], axis=1)
    v, u = v + row0, u + col0
    k = int(np.argmin((v - cv_) ** 2 + (u - cu) ** 2))
    return int(v[k]), int(u[k])


def _yaw(spec, xy: np.ndarray) -> float:
    """Yaw (rad, modulo pi) of ``spec``'s body x axis from its top face's points ``xy``: the
    long side of their smallest enclosing rectangle is the long axis of a box or rod. Round
    objects have no yaw that matters (0)."""
    if spec.shape not in ("box", "rod") or len(xy) < 3:
        return 0.0
    _, (w, h), deg = cv2.minAreaRect(xy.astype(np.float32))
    long_side = np.deg2rad(deg) + (0.0 if w >= h else np.pi / 2)
    x_is_long = spec.shape == "rod" or spec.size[0] >= spec.size[1]
    yaw = long_side if x_is_long else long_side + np.pi / 2
    return float((yaw + np.pi / 2) % np.pi - np.pi / 2)


def locate(mask: np.ndarray, depth: np.ndarray, K: Intrinsics, X_WC: np.ndarray,
           spec) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(centre, suction point, yaw) in the world of object ``spec`` (an ObjectSpec) under
    ``mask`` (from :func:`segment`), or None when too little of it is visible. Mask pixels
    farther than the object's footprint from the anchor component are dropped. Works in the
    mask's bounding box, with a margin of 2 background pixels for the distance transform."""
    box = _box(mask, pad=2)
    if box is None:
        return None
    rows, cols = box
    mask, depth = mask[box], depth[box]
    valid = ((mask > 0) & np.isfinite(depth) & (depth > 0)).astype(np.uint8)
    if (valid & (mask == 2)).sum() < _MIN_PIXELS:
        return None
    v, u = np.nonzero(valid)
    d = depth[v, u]
    v, u = v + rows.start, u + cols.start  # image pixels
    pts = deproject(u.astype(float), v.astype(float), d, K, X_WC)
    anchor = mask[v - rows.start, u - cols.start] == 2
    near = np.linalg.norm(pts[:, :2] - pts[anchor, :2].mean(axis=0), axis=1) \
        < 1.2 * spec.footprint_radius
    v, u, pts = v[near], u[near], pts[near]
    z_top = np.percentile(pts[:, 2], 95)
    top = pts[:, 2] >= z_top - max(0.003, 0.25 * spec.height)  # side faces bias x, y
    center = np.array([*pts[top, :2].mean(axis=0), z_top - spec.height / 2])
    if spec.shape == "sphere":  # its visible cap leans towards the camera
        fit = _fit_sphere(pts, spec.size[0], center)
        center = fit if np.linalg.norm(fit - center) < spec.size[0] else center
    # Grip the top surface (a bowl: its inner bottom, the largest flat region it shows).
    grip = np.zeros_like(valid)
    sel = np.ones(len(v), bool) if spec.shape == "bowl" else pts[:, 2] >= z_top - 0.004
    grip[v[sel] - rows.start, u[sel] - cols.start] = 1
    sv, su = _suction_pixel(grip, rows.start, cols.start)
    suction = deproject(np.array([float(su)]), np.array([float(sv)]),
                        np.array([depth[sv - rows.start, su - cols.start]]), K, X_WC)[0]
    return center, suction, _yaw(spec, pts[top, :2])


def detect(rgb: np.ndarray, depth: np.ndarray, K: Intrinsics, X_WC: np.ndarray, objects: list,
           background_rgb: list) -> list[tuple[ObservedObject, int]]:
    """Detections (with mask pixel counts) of ``objects`` (ObjectSpecs) in one RGB-D view."""
    masks = segment(rgb, [o.rgb for o in objects], background_rgb)
    found = []
    for spec, mask in zip(objects, masks):
        loc = locate(mask, depth, K, X_WC, spec)
        if loc is not None:
            found.append((ObservedObject(spec.name, tuple(map(float, loc[0])),
                                         tuple(map(float, loc[1])), loc[2]), int(mask.sum())))
    return found
