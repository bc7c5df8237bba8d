"""A coarse z-buffer for the visibility of contour samples (orthographic view along +Y).

The posed triangles are splatted as barycentric point grids (dense enough to leave no hole
at the raster's resolution) into a depth raster over the drawing plane; the raster keeps
the nearest depth (smallest y) per pixel. A contour sample counts as hidden when every
pixel of its 3×3 neighbourhood holds a surface nearer than the sample by more than a
tolerance: the maximum over the neighbourhood keeps a limb's own silhouette visible
(pixels just outside the limb see past it), while a contour behind an occluding part is
hidden.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter

_GRIDS: dict = {}
#: Grid intervals per pixel along a triangle's longest side when splatting it.
OVERSAMPLING = 1.5


def _bary_grid(n: int) -> np.ndarray:
    """(K, 3) barycentric coordinates of the points of a triangle grid with n intervals."""
    g = _GRIDS.get(n)
    if g is None:
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        m = (i + j) <= n
        i, j = i[m], j[m]
        g = np.column_stack([n - i - j, i, j]).astype(float) / n
        _GRIDS[n] = g
    return g


def depth_raster(p2: np.ndarray, depth: np.ndarray, triangles: np.ndarray, lo: np.ndarray,
                 pixel: float, shape: tuple):
    """Nearest depth per pixel, ``(H, W) float`` (``inf`` where nothing is drawn).

    p2 : (V, 2) projected vertices (drawing units); depth : (V,) view y
    lo : (2,) lower corner of the raster; pixel : pixel size (drawing units)
    """
    h, w = shape
    zb = np.full(h * w, np.inf)
    tp = p2[triangles]                                   # (T, 3, 2)
    td = depth[triangles]                                # (T, 3)
    ext = np.max(np.linalg.norm(tp - tp[:, [1, 2, 0]], axis=2), axis=1) / pixel
    nsub = np.clip(np.ceil(ext * OVERSAMPLING).astype(np.int64), 1, 64)
    for n in np.unique(nsub):
        sel = nsub == n
        g = _bary_grid(int(n))                           # (K, 3)
        pts = np.tensordot(tp[sel], g, axes=([1], [1])).transpose(0, 2, 1).reshape(-1, 2)
        dep = (td[sel] @ g.T).reshape(-1)
        ij = np.floor((pts - lo) / pixel).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
        np.minimum.at(zb, ij[ok, 1] * w + ij[ok, 0], dep[ok])
    return zb.reshape(h, w)


class OcclusionMap:
    """The 3×3-maximum of the nearest-depth raster of a posed mesh (see module doc)."""

    def __init__(self, p2: np.ndarray, depth: np.ndarray, triangles: np.ndarray, pixel: float):
        self.pixel = pixel
        self.lo = p2.min(axis=0) - 2 * pixel
        hi = p2.max(axis=0) + 2 * pixel
        self.w = int(np.ceil((hi[0] - self.lo[0]) / pixel)) + 1
        self.h = int(np.ceil((hi[1] - self.lo[1]) / pixel)) + 1
        zb = depth_raster(p2, depth, triangles, self.lo, pixel, (self.h, self.w))
        self.zmax = maximum_filter(zb, size=3, mode="constant", cval=np.inf)

    def visible(self, sample_2d: np.ndarray, sample_depth: np.ndarray, tol: float) -> np.ndarray:
        ij = np.floor((sample_2d - self.lo) / self.pixel).astype(np.int64)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < self.w) & (ij[:, 1] >= 0) & (ij[:, 1] < self.h)
        out = np.ones(len(sample_2d), dtype=bool)
        z = self.zmax[ij[inside, 1], ij[inside, 0]]
        out[inside] = ~(z < sample_depth[inside] - tol)
        return out


def visible_samples(p2: np.ndarray, depth: np.ndarray, triangles: np.ndarray,
                    sample_2d: np.ndarray, sample_depth: np.ndarray, pixel: float,
                    tol: float) -> np.ndarray:
    """(M,) bool: contour samples not hidden by the posed mesh (see module doc)."""
    return OcclusionMap(p2, depth, triangles, pixel).visible(sample_2d, sample_depth, tol)
