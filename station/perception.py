"""Colour segmentation of RGB-D images into object positions and suction points (OpenCV).

Each pixel is labelled with the nearest colour (CIELAB) among the scene's objects and the
known background colours (fixtures, robots, sky); an object's mask is the largest cleaned
component of its label. Its 3D points come from the depth image and the intrinsics; the
position is the mask's top-surface centroid lowered by half the object's height (the
detector knows which object it sees, as an open-vocabulary detector would), and the
suction point is the mask's most distant internal point (cv2.distanceTransform, the role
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


def segment(rgb: np.ndarray, object_rgb: list, background_rgb: list) -> list[np.ndarray]:
    """One uint8 mask per entry of ``object_rgb`` (colours in [0, 1])."""
    palette = to_lab(np.array(list(object_rgb) + list(background_rgb)) * 255.0)
    lab = to_lab(rgb[..., :3]).reshape(-1, 3)
    dist = np.linalg.norm(lab[:, None, :] - palette[None, :, :], axis=2)
    label = np.argmin(dist, axis=1)
    label[dist[np.arange(len(label)), label] > _MAX_LAB_DISTANCE] = -1
    label = label.reshape(rgb.shape[:2])
    kernel = np.ones((3, 3), np.uint8)
    masks = []
    for k in range(len(object_rgb)):
        mask = cv2.morphologyEx((label == k).astype(np.uint8), cv2.MORPH_OPEN, kernel)
        n, comp, stats, _ = cv2.connectedComponentsWithStats(mask)
        if n > 1:
            best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            mask = (comp == best).astype(np.uint8)
        masks.append(mask)
    return masks


def deproject(u: np.ndarray, v: np.ndarray, depth: np.ndarray, K: Intrinsics,
              X_WC: np.ndarray) -> np.ndarray:
    """World points (N x 3) of pixels (u, v) with depths (m); X_WC a 4x4 camera pose."""
    p_C = np.stack([(u - K.cx) * depth / K.fx, (v - K.cy) * depth / K.fy, depth], axis=1)
    return p_C @ X_WC[:3, :3].T + X_WC[:3, 3]


def locate(mask: np.ndarray, depth: np.ndarray, K: Intrinsics, X_WC: np.ndarray,
           height: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(centre, suction point) in the world of the object under ``mask``, or None."""
    valid = (mask > 0) & np.isfinite(depth) & (depth > 0)
    if valid.sum() < _MIN_PIXELS:
        return None
    v, u = np.nonzero(valid)
    pts = deproject(u.astype(float), v.astype(float), depth[v, u], K, X_WC)
    z_top = np.percentile(pts[:, 2], 95)
    top = pts[pts[:, 2] >= z_top - max(0.003, 0.25 * height)]  # side faces would bias x, y
    center = np.array([*top[:, :2].mean(axis=0), z_top - height / 2])
    inner = cv2.distanceTransform(valid.astype(np.uint8), cv2.DIST_L2, 5)
    sv, su = np.unravel_index(int(np.argmax(inner)), inner.shape)
    suction = deproject(np.array([float(su)]), np.array([float(sv)]),
                        np.array([depth[sv, su]]), K, X_WC)[0]
    return center, suction


def detect(rgb: np.ndarray, depth: np.ndarray, K: Intrinsics, X_WC: np.ndarray, objects: list,
           background_rgb: list) -> list[tuple[ObservedObject, int]]:
    """Detections (with mask pixel counts) of ``objects`` (ObjectSpecs) in one RGB-D view."""
    masks = segment(rgb, [o.rgb for o in objects], background_rgb)
    found = []
    for spec, mask in zip(objects, masks):
        loc = locate(mask, depth, K, X_WC, spec.height)
        if loc is not None:
            found.append((ObservedObject(spec.name, tuple(map(float, loc[0])),
                                         tuple(map(float, loc[1]))), int(mask.sum())))
    return found
