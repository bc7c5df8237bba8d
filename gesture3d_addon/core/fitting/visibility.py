"""A coarse z-buffer for the visibility of contour samples (orthographic view along +Y).

The posed triangles are rasterised at pixel centres into a depth raster over the drawing
plane; the raster keeps the nearest depth (smallest y) per pixel. A contour sample counts
as hidden when every pixel of its 3×3 neighbourhood holds a surface nearer than the sample
by more than a tolerance: the maximum over the neighbourhood keeps a limb's own
silhouette visible (pixels just outside the limb see past it), while a contour behind an
occluding part is hidden.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter


def depth_raster(p2: np.ndarray, depth: np.ndarray, triangles: np.ndarray, lo: np.ndarray,
                 pixel: float, shape: tuple):
    """Nearest depth per pixel, ``(H, W) float`` (``inf`` where nothing is drawn).

    Pixel (i, j) (row i, column j) holds the least depth of the triangles that cover its
    centre ``lo + pixel · (j + ½, i + ½)``; depth is interpolated linearly over each
    triangle. Every triangle is tested against the pixel centres of its bounding box, all
    triangles' boxes in one pass.

    p2 : (V, 2) projected vertices (drawing units); depth : (V,) view y
    lo : (2,) lower corner of the raster; pixel : pixel size (drawing units)
    """
    h, w = shape
    zb = np.full(h * w, np.inf)
    # column by column (1-D arrays: the same arithmetic as on (T, 3, 2) blocks, ~40% faster)
    p2 = np.asarray(p2, float)
    qx = (p2[:, 0] - lo[0]) / pixel - 0.5                  # pixel centres at integers
    qy = (p2[:, 1] - lo[1]) / pixel - 0.5
    vertex_depth = np.asarray(depth, float)
    i0, i1, i2 = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ax, ay, bx, by, cx, cy = qx[i0], qy[i0], qx[i1], qy[i1], qx[i2], qy[i2]   # the corners
    e1x, e1y, e2x, e2y = bx - ax, by - ay, cx - ax, cy - ay
    den = e1x * e2y - e1y * e2x
    # each triangle's box of pixel centres: first (fx, fy), size (sx, sy)
    fx = np.maximum(np.ceil(np.minimum(np.minimum(ax, bx), cx) - 1e-9).astype(np.int64), 0)
    fy = np.maximum(np.ceil(np.minimum(np.minimum(ay, by), cy) - 1e-9).astype(np.int64), 0)
    sx = np.minimum(np.floor(np.maximum(np.maximum(ax, bx), cx) + 1e-9).astype(np.int64), w - 1) - fx + 1
    sy = np.minimum(np.floor(np.maximum(np.maximum(ay, by), cy) + 1e-9).astype(np.int64), h - 1) - fy + 1
    ok = (sx > 0) & (sy > 0) & (np.abs(den) > 1e-12)
    if not ok.any():
        return zb.reshape(h, w)
    tri = np.flatnonzero(ok)
    # barycentric coordinates β, γ and the depth as affine functions of the pixel centre
    # (x, y), relative to the box's first centre: f = f0 + f_dx·dx + f_dy·dy (β: beta_dx, beta_dy)
    inv = 1.0 / den[tri]
    e1x, e1y, e2x, e2y = e1x[tri], e1y[tri], e2x[tri], e2y[tri]
    fx, fy, sx, sy = fx[tri], fy[tri], sx[tri], sy[tri]
    r0x, r0y = fx - ax[tri], fy - ay[tri]
    beta_dx, beta_dy = e2y * inv, -e2x * inv                 # β = (r × e2) / den
    gamma_dx, gamma_dy = -e1y * inv, e1x * inv               # γ = (e1 × r) / den
    b0 = beta_dx * r0x + beta_dy * r0y
    g0 = gamma_dx * r0x + gamma_dy * r0y
    z0 = vertex_depth[i0[tri]]
    dzb, dzg = vertex_depth[i1[tri]] - z0, vertex_depth[i2[tri]] - z0
    # every (triangle, pixel centre of its box) pair: k the triangle, (dx, dy) the centre
    count = sx * sy
    k = np.repeat(np.arange(len(tri)), count)
    local = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    dy, dx = np.divmod(local, sx[k])
    eps = -1e-9
    beta = b0[k] + beta_dx[k] * dx + beta_dy[k] * dy
    gamma = g0[k] + gamma_dx[k] * dx + gamma_dy[k] * dy
    sel = np.flatnonzero((beta >= eps) & (gamma >= eps) & (beta + gamma <= 1 - eps))
    if len(sel) == 0:
        return zb.reshape(h, w)
    k = k[sel]
    dep = z0[k] + beta[sel] * dzb[k] + gamma[sel] * dzg[k]
    corner = fy * w + fx                                     # (n,) the box's first pixel
    np.minimum.at(zb, corner[k] + dy[sel] * w + dx[sel], dep)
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
