"""The skinned mesh as the fitting stage sees it: welded topology, linear blend skinning
and occluding contours under the orthographic view along +Y.

Frames: 3D points are in the view frame (CONVENTIONS §1, world units); 2D points are in
the drawing frame at offset 0 (``u = x/s``, ``v = −z/s``, SVG units).

Skinning folds every bone into its nearest *posing* ancestor: a non-posing bone keeps its
bind local rotation, so it moves rigidly with that ancestor and its transform is the
ancestor's. Bones above the posing root (and unweighted vertices) only translate with the
root translation ("static" slot ``P``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..kinematics import forward_kinematics, propagate_deltas
from ..skeleton import effective_posing_bone


@dataclass
class SkinModel:
    """Precomputed mesh data for fitting one skeleton.

    posing_bones : (P,) int, skeleton indices of the posing bones (parents first)
    parent_slot : (P,) int, slot of each posing bone's nearest posing ancestor (-1: root)
    subtree : (P, P) float, ``subtree[k, b] = 1`` when slot b is k or below k
    vertices : (V, 3) float, welded bind vertices (view frame)
    weights : (V, P + 1) float, skin weights per slot, rows sum to 1 (last: static)
    triangles : (T, 3) int, into ``vertices`` (degenerate ones dropped)
    edges : (E, 2) int, unique undirected edges
    incidence : (E, T) sparse, edge-triangle incidence
    height : float, the character's bind extent (world units)
    """

    posing_bones: np.ndarray
    parent_slot: np.ndarray
    subtree: np.ndarray
    vertices: np.ndarray
    weights: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    incidence: sp.csr_matrix
    edge_count: np.ndarray
    height: float
    edge_f0: np.ndarray = None      # (E,) first incident triangle
    edge_f1: np.ndarray = None      # (E,) second incident triangle (-1 for a boundary)
    multi_edges: np.ndarray = None  # edges with more than two triangles
    closed: np.ndarray = None       # (T,) bool: the triangle's connected part is closed

    @property
    def n_slots(self) -> int:
        return len(self.posing_bones)


def weld(vertices: np.ndarray, triangles: np.ndarray, tol: float):
    """Merge vertices closer than ``tol`` (glTF splits them at UV seams).

    Returns ``(welded (V', 3), triangles (T', 3) into welded, first (V',) index of each
    welded vertex's first original)``; triangles that collapse are dropped."""
    key = np.round(np.asarray(vertices, float) / tol).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    tris = inv[np.asarray(triangles, np.int64)]
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return np.asarray(vertices, float)[first], tris[ok], first


def build_skin_model(skeleton) -> SkinModel:
    """The :class:`SkinModel` of ``skeleton`` (needs ``vertices``, ``weights``,
    ``triangles``)."""
    if len(skeleton.vertices) == 0 or len(skeleton.triangles) == 0:
        raise ValueError("the skeleton has no skinned mesh triangles to fit")
    posing = np.flatnonzero(skeleton.posing)
    slot_of = -np.ones(skeleton.n_bones, dtype=np.int64)
    slot_of[posing] = np.arange(len(posing))
    eff = effective_posing_bone(skeleton)
    parent_slot = np.empty(len(posing), dtype=np.int64)
    for k, b in enumerate(posing):
        p = skeleton.parents[b]
        parent_slot[k] = slot_of[eff[p]] if p >= 0 and eff[p] >= 0 else -1
    P = len(posing)
    subtree = np.eye(P)
    for k in range(P):  # parents first: add k to every ancestor's subtree
        a = parent_slot[k]
        while a >= 0:
            subtree[a, k] = 1.0
            a = parent_slot[a]
    height = max(skeleton.height, 1e-9)
    verts, tris, first = weld(skeleton.vertices, skeleton.triangles, 2e-5 * height)
    # Skin weights per slot.
    w = skeleton.weights.tocoo()
    slot = np.where(eff[w.col] >= 0, slot_of[np.maximum(eff[w.col], 0)], P)
    dense = np.zeros((len(skeleton.vertices), P + 1))
    np.add.at(dense, (w.row, slot), w.data)
    dense = dense[first]
    tot = dense.sum(axis=1)
    dense[tot <= 0, P] = 1.0
    dense /= dense.sum(axis=1, keepdims=True)
    # Edges and their incident triangles.
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    f = np.tile(np.arange(len(tris)), 3)
    e = np.sort(e, axis=1)
    edges, inv = np.unique(e, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    inc = sp.csr_matrix((np.ones(len(inv)), (inv, f)), shape=(len(edges), len(tris)))
    count = np.asarray(inc.sum(axis=1)).ravel()
    order = np.argsort(inv, kind="stable")
    first_pos = np.searchsorted(inv[order], np.arange(len(edges)))
    f0 = f[order][first_pos]
    f1 = np.where(count >= 2, f[order][np.minimum(first_pos + 1, len(order) - 1)], -1)
    multi = np.flatnonzero(count > 2)
    tris, closed = _outward_winding(verts, tris, edges, count)
    return SkinModel(posing, parent_slot, subtree, verts, dense, tris, edges, inc, count, height,
                     f0, f1, multi, closed)


def _outward_winding(verts, tris, edges, edge_count):
    """``(triangles (T, 3), closed (T,) bool)``: each connected part of the mesh wound
    counter-clockwise seen from outside (a closed part with negative signed volume is
    reversed), and whether the triangle's part is closed (every edge in two triangles).
    Only closed, outward parts may skip their back faces in a z-buffer."""
    from scipy.sparse.csgraph import connected_components
    n = len(verts)
    g = sp.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    part = label[tris[:, 0]]
    open_part = np.zeros(label.max() + 1, dtype=bool)
    open_part[label[edges[edge_count != 2, 0]]] = True
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    volume = np.bincount(part, np.einsum("ij,ij->i", a, np.cross(b, c)), len(open_part))
    flip = (volume < 0)[part] & ~open_part[part]
    tris = np.where(flip[:, None], tris[:, ::-1], tris)
    return tris, ~open_part[part]


def slot_transforms(model: SkinModel, skeleton, deltas: np.ndarray, root_translation):
    """Per-slot rigid transforms ``(R (P+1, 3, 3), T (P+1, 3), heads (P, 3))``: a vertex
    ``x`` bound to slot k goes to ``R[k] @ x + T[k]``; ``heads`` are the posed heads of
    the posing bones (the pivots of their rotations)."""
    full = propagate_deltas(skeleton, deltas)
    heads, _ = forward_kinematics(skeleton, full, root_translation)
    pb = model.posing_bones
    t = np.zeros(3) if root_translation is None else np.asarray(root_translation, float)
    R = np.empty((model.n_slots + 1, 3, 3))
    T = np.empty((model.n_slots + 1, 3))
    R[:-1] = full[pb]
    T[:-1] = heads[pb] - (full[pb] * skeleton.rest_heads[pb][:, None, :]).sum(axis=2)
    R[-1] = np.eye(3)
    T[-1] = t
    return R, T, heads[pb]


def skin(model: SkinModel, R: np.ndarray, T: np.ndarray, index=None) -> np.ndarray:
    """Linear blend skinning: posed vertices ``(V, 3)`` (or of ``index`` only)."""
    W = model.weights if index is None else model.weights[index]
    X = model.vertices if index is None else model.vertices[index]
    M = W @ R.reshape(-1, 9)                       # (V, 9) blended linear parts
    out = np.empty((len(X), 3))
    x0, x1, x2 = X[:, 0], X[:, 1], X[:, 2]
    for i in range(3):                             # row i of M times X, column by column
        out[:, i] = M[:, 3 * i] * x0 + M[:, 3 * i + 1] * x1 + M[:, 3 * i + 2] * x2
    return out + W @ T


def facing(model: SkinModel, posed: np.ndarray):
    """``(front (T,) bool, back (T,) bool)``: triangles of the posed mesh facing the viewer
    (normal ``n_y < 0`` under the view along +Y) and facing away; edge-on (degenerate)
    triangles are neither."""
    tri = model.triangles
    # column by column (1-D gathers; the same arithmetic as on (T, 3) blocks, ~2x faster)
    px, py, pz = posed[:, 0].copy(), posed[:, 1].copy(), posed[:, 2].copy()
    i0, i1, i2 = tri[:, 0], tri[:, 1], tri[:, 2]
    ax, ay, az = px[i0], py[i0], pz[i0]
    ux, uy, uz = px[i1] - ax, py[i1] - ay, pz[i1] - az          # u = b − a, w = c − a
    wx, wy, wz = px[i2] - ax, py[i2] - ay, pz[i2] - az
    # y component of cross(u, w), and the area for degeneracy
    ny = uz * wx - ux * wz
    scale = (np.maximum(np.maximum(np.abs(ux), np.abs(uy)), np.abs(uz))
             * np.maximum(np.maximum(np.abs(wx), np.abs(wy)), np.abs(wz)) + 1e-300)
    return ny < -1e-9 * scale, ny > 1e-9 * scale


def occluding_triangles(model: SkinModel, front: np.ndarray) -> np.ndarray:
    """``(T', 3)`` triangles a z-buffer of the posed mesh has to draw: the front faces
    (``front (T,) bool``, from :func:`facing`) of closed parts — the nearest surface of a
    closed part faces the viewer — and both sides of open parts (a cape, a brim)."""
    return model.triangles[front | ~model.closed]


def contour_edges(model: SkinModel, posed: np.ndarray, faces=None) -> np.ndarray:
    """Indexes of the occluding-contour edges of the posed mesh under the view along +Y:
    edges shared by a front-facing and a back-facing triangle, plus boundary edges.
    ``faces``: :func:`facing` of ``posed`` when already computed."""
    front, back = facing(model, posed) if faces is None else faces
    f0, f1 = model.edge_f0, model.edge_f1
    two = f1 >= 0
    g1 = np.where(two, f1, 0)
    sel = np.where(two, (front[f0] & back[g1]) | (back[f0] & front[g1]), True)
    if len(model.multi_edges):
        sub = model.incidence[model.multi_edges]
        nf = sub @ front.astype(float)
        nb = sub @ back.astype(float)
        sel[model.multi_edges] = (nf > 0) & (nb > 0)
    return np.flatnonzero(sel)


def drawing_uv(points: np.ndarray, scale: float):
    """View-frame points ``(..., 3)`` -> their drawing coordinates at offset 0, as two
    arrays ``(u, v)`` of shape ``(...)``: ``u = x/s``, ``v = −z/s``."""
    return points[..., 0] / scale, -points[..., 2] / scale


def project(points: np.ndarray, scale: float) -> np.ndarray:
    """View-frame points ``(N, 3)`` -> drawing points ``(N, 2)`` at offset 0."""
    return np.column_stack(drawing_uv(points, scale))


def _edge_keys(model: SkinModel) -> np.ndarray:
    keys = getattr(model, "_keys", None)
    if keys is None or len(keys) != len(model.edges):
        keys = np.random.default_rng(12345).random(len(model.edges))
        model._keys = keys
    return keys


def contour_samples(model: SkinModel, posed: np.ndarray, scale: float, step: float,
                    edges: np.ndarray | None = None, max_samples: int | None = None):
    """Points along the contour edges, at most ``step`` apart (SVG units; coarser when
    that would exceed ``max_samples``: long edges are split, short ones give one sample).

    Returns ``(pts (M, 2), normals (M, 2), va (M,), vb (M,), t (M,), weight (M,))``: sample
    m is ``(1 − t) · vertex va + t · vertex vb``; ``weight`` is the 2D length it stands for.
    """
    if edges is None:
        edges = contour_edges(model, posed)
    frac = 1.0
    if max_samples is not None and len(edges) > max_samples:
        # too many edges: a fixed random subset (stable from pose to pose, so the energy
        # stays smooth), each kept edge standing for the skipped ones
        frac = max_samples / len(edges)
        edges = edges[_edge_keys(model)[edges] < frac]
    ev = model.edges[edges]
    # projected column by column (1-D gathers, the same arithmetic, ~2x faster)
    u, v = drawing_uv(posed, scale)
    ax, ay = u[ev[:, 0]], v[ev[:, 0]]
    dx, dy = u[ev[:, 1]] - ax, v[ev[:, 1]] - ay
    ln = np.sqrt(dx * dx + dy * dy)
    keep = np.flatnonzero(ln > 1e-9)
    ev, ax, ay, dx, dy, ln = ev[keep], ax[keep], ay[keep], dx[keep], dy[keep], ln[keep]
    if frac < 1.0:
        lw = ln / frac
    else:
        lw = ln
        if max_samples is not None:
            step = max(step, float(ln.sum()) / max_samples)
    k = np.maximum(1, np.ceil(ln / step).astype(np.int64))
    rep = np.repeat(np.arange(len(ev)), k)
    starts = np.cumsum(k) - k
    j = np.arange(len(rep)) - starts[rep]
    t = (j + 0.5) / k[rep]
    dxr, dyr, lnr = dx[rep], dy[rep], ln[rep]
    pts = np.column_stack([ax[rep] + t * dxr, ay[rep] + t * dyr])
    normals = np.column_stack([-(dyr / lnr), dxr / lnr])   # the unit tangent turned +90°
    weight = (lw / k)[rep]
    return pts, normals, ev[rep, 0], ev[rep, 1], t, weight


def render_contour_drawing(skeleton, deltas, root_translation, scale, step=None,
                           model: SkinModel | None = None, visibility: bool = True):
    """A :class:`~..drawing.Drawing` of the posed mesh's (visible) occluding contours at
    offset 0: one two-point stroke per contour sample interval. For tests and synthetic
    checks of the fit (the benchmark renders its drawings with ray casting instead)."""
    from ..drawing import Drawing
    from .visibility import visible_samples

    model = model if model is not None else build_skin_model(skeleton)
    R, T, _ = slot_transforms(model, skeleton, deltas, root_translation)
    posed = skin(model, R, T)
    p2 = project(posed, scale)
    ext = float(np.linalg.norm(p2.max(axis=0) - p2.min(axis=0)))
    step = step if step is not None else 0.005 * ext
    edges = contour_edges(model, posed)
    ev = model.edges[edges]
    a, b = p2[ev[:, 0]], p2[ev[:, 1]]
    keep = np.linalg.norm(b - a, axis=1) > 1e-9
    ev, a, b = ev[keep], a[keep], b[keep]
    if visibility:
        mid = (a + b) / 2
        dep = (posed[ev[:, 0], 1] + posed[ev[:, 1], 1]) / 2
        vis = visible_samples(p2, posed[:, 1], model.triangles, mid, dep, ext / 120,
                              0.01 * model.height)
        a, b = a[vis], b[vis]
    return Drawing([np.vstack([p, q]) for p, q in zip(a, b)], source="rendered contours")
