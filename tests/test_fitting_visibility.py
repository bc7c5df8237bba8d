"""The fit's z-buffer (core/fitting/visibility): pixel-centre rasterisation with the
nearest depth kept, and the visibility of contour samples behind a nearer surface."""
import numpy as np

from gesture3d_addon.core.fitting.visibility import OcclusionMap, depth_raster


def _square(x0, y0, size, depth):
    """Two triangles of an axis-aligned square in the drawing plane at one depth."""
    p2 = np.array([[x0, y0], [x0 + size, y0], [x0 + size, y0 + size], [x0, y0 + size]], float)
    return p2, np.full(4, float(depth)), np.array([[0, 1, 2], [0, 2, 3]])


def _near_square_over_far_one(far, near):
    """``(p2, depth, triangles)`` of two squares, each ``(x0, y0, size, depth)``."""
    far_p, far_d, far_t = _square(*far)
    near_p, near_d, near_t = _square(*near)
    return np.vstack([far_p, near_p]), np.concatenate([far_d, near_d]), np.vstack([far_t, near_t + 4])


def test_depth_raster_covers_pixel_centres_and_keeps_the_nearest_depth():
    p2, depth, tris = _near_square_over_far_one((0.0, 0.0, 10.0, 5.0), (2.0, 3.0, 4.0, 1.0))
    zb = depth_raster(p2, depth, tris, np.array([-1.0, -1.0]), 1.0, (13, 13))
    # pixel (i, j) has its centre at (-1 + j + 0.5, -1 + i + 0.5)
    cx = -0.5 + np.arange(13)
    inside_far = (cx >= 0) & (cx <= 10)
    expect = np.full((13, 13), np.inf)
    expect[np.ix_(inside_far, inside_far)] = 5.0
    near_x = (cx >= 2) & (cx <= 6)
    near_y = (cx >= 3) & (cx <= 7)
    expect[np.ix_(near_y, near_x)] = 1.0
    assert np.array_equal(zb, expect)


def test_depth_raster_interpolates_depth_linearly_over_a_triangle():
    p2 = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]])
    depth = np.array([0.0, 8.0, 16.0])          # depth = x + 2 y
    zb = depth_raster(p2, depth, np.array([[0, 1, 2]]), np.zeros(2), 1.0, (8, 8))
    i, j = np.nonzero(np.isfinite(zb))
    assert len(i) == 36                          # centres with x + y <= 8 (x, y = k + 0.5)
    assert np.allclose(zb[i, j], (j + 0.5) + 2 * (i + 0.5))


def test_samples_behind_a_nearer_square_are_hidden_and_its_own_border_is_not():
    p2, depth, tris = _near_square_over_far_one((0.0, 0.0, 20.0, 5.0), (5.0, 5.0, 10.0, 1.0))
    occ = OcclusionMap(p2, depth, tris, 0.5)
    samples = np.array([[10.0, 10.0],    # far surface point behind the near square: hidden
                        [2.0, 10.0],     # far surface point beside it: visible
                        [5.0, 10.0],     # the near square's own border: visible
                        [10.0, 10.0]])   # the near square itself at its depth: visible
    sample_depth = np.array([5.0, 5.0, 1.0, 1.0])
    assert occ.visible(samples, sample_depth, 0.1).tolist() == [False, True, True, True]


def test_depth_raster_matches_a_per_pixel_rasteriser_on_random_triangles():
    """Random small, large, overlapping, clipped and degenerate triangles: every pixel holds
    the least depth of the triangles whose closed area holds its centre (to 1e-9, with
    centres nearer than 1e-7 to an edge left out: on an edge either answer is right)."""
    rng = np.random.default_rng(5)
    h, w = 23, 31
    lo = np.array([-2.0, -3.0])
    n = 150
    centre = rng.uniform([-4, -5], [w + 1, h], (n, 1, 2)) + lo
    spread = np.where(rng.random((n, 1, 1)) < 0.8, 1.5, 12.0)
    p2 = (centre + rng.normal(0, 1, (n, 3, 2)) * spread).reshape(-1, 2)
    p2[3 * 7 + 2] = p2[3 * 7 + 1]                   # a degenerate triangle
    depth = rng.uniform(0, 10, 3 * n)
    tris = np.arange(3 * n).reshape(n, 3)
    zb = depth_raster(p2, depth, tris, lo, 1.0, (h, w))
    cy, cx = np.mgrid[0:h, 0:w] + 0.5
    cx, cy = cx + lo[0], cy + lo[1]
    expect = np.full((h, w), np.inf)
    on_edge = np.zeros((h, w), bool)
    for t in tris:
        a, b, c = p2[t]
        den = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(den) < 1e-12:
            continue
        beta = ((cx - a[0]) * (c[1] - a[1]) - (cy - a[1]) * (c[0] - a[0])) / den
        gamma = ((b[0] - a[0]) * (cy - a[1]) - (b[1] - a[1]) * (cx - a[0])) / den
        inside = (beta >= 0) & (gamma >= 0) & (beta + gamma <= 1)
        near = np.minimum(np.minimum(np.abs(beta), np.abs(gamma)), np.abs(1 - beta - gamma)) < 1e-7
        on_edge |= near
        d = depth[t[0]] + beta * (depth[t[1]] - depth[t[0]]) + gamma * (depth[t[2]] - depth[t[0]])
        expect = np.where(inside, np.minimum(expect, d), expect)
    both_inf = np.isinf(zb) & np.isinf(expect)
    close = np.isclose(zb, expect, rtol=0, atol=1e-9)
    assert np.all(both_inf | close | on_edge)
    assert np.isfinite(expect).sum() > 0.5 * h * w      # the triangles do cover the raster
