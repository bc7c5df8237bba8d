"""Basin-hop move: a limb's end put on drawn strokes the fit leaves unexplained.

A KayKit hand is a ball at the end of a short, thick arm. Drawn in front of the body it is
a small circle inside the torso's outline, and the arm's direction hardly shows. A fit
that puts the arm behind the body, with the hand beside it, leaves that circle
unexplained. The limb search scores whole limb outlines, so it does not find the move.
This one starts from what the fit fails to explain:

* :func:`unexplained_clusters`: the drawing samples far from every visible model contour
  (Geman–McClure cost above ``rho_min`` in the drawing → model term), grouped by
  proximity; each group of at least ``min_samples`` gives one 2D target, its centroid.
* :func:`limb_end_poses`: for one limb chain and one target, the chain's end (the centroid
  of the vertices bound to its bones past the second) is put on the target's line of
  sight by a two-bone IK of the chain's first two bones. The depth along that line and
  the swivel of the middle joint (elbow, knee) are not seen in the drawing; a few of each
  are returned.

In each basin hop, with ``FitOptions.stroke_targets`` > 0 (0 by default: off;
``fit._stroke_target_move``), the fit checks these poses with its energy, refits the best
few briefly, and keeps the lowest when it is below the current pose.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..rotations import perpendicular, rotation_between
from .mesh import skin, slot_transforms

#: depths tried along the target's line of sight, as fractions of the reachable half-span
#: about the chain's root (negative: toward the viewer)
DEPTH_FRACTIONS = (-0.85, -0.45, 0.0, 0.45, 0.85)
#: a target farther from the limb's root (in the picture) than this × the limb's reach is
#: left to other limbs (1.5 lets a limb whose root is off reach its strokes; 1.0 lost a
#: success on the clean 31, mage_pickup, whose hips the fit had off)
REACH_FACTOR = 1.5
#: swivels of the middle joint about the root → target axis (degrees)
SWIVELS_DEG = (0.0, 90.0, 180.0, 270.0)


def unexplained_clusters(drawing_points, drawing_cost, link: float, rho_min: float = 0.5,
                         min_samples: int = 5, max_clusters: int = 2) -> np.ndarray:
    """Centroids of the groups of poorly explained drawing samples, largest group first.

    drawing_points : (N, 2) float, the drawing samples (SVG units)
    drawing_cost : (N,) float, each sample's Geman–McClure cost in [0, 1)
    link : samples closer than this (SVG units) are in one group
    Returns ``(K, 2) float``, K ≤ ``max_clusters``."""
    drawing_points = np.asarray(drawing_points, float)
    bad = np.flatnonzero(np.asarray(drawing_cost) > rho_min)
    if len(bad) < min_samples:
        return np.zeros((0, 2))
    pts = drawing_points[bad]
    pairs = cKDTree(pts).query_pairs(link, output_type="ndarray")
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                          shape=(len(pts), len(pts)))
    n, label = connected_components(graph, directed=False)
    size = np.bincount(label, minlength=n)
    groups = [g for g in np.argsort(-size, kind="stable") if size[g] >= min_samples]
    return np.array([pts[label == g].mean(axis=0) for g in groups[:max_clusters]]).reshape(-1, 2)


def chain_end_vertices(model, chain) -> np.ndarray:
    """``(V,) bool``: the vertices whose largest skin weight is on the chain's bones past
    the second (past the first for a two-bone chain) — the hand, the foot."""
    tip = list(chain[2:]) if len(chain) >= 3 else list(chain[1:])
    return np.isin(np.argmax(model.weights, axis=1), tip)


def limb_end_poses(model, skeleton, deltas, t, scale, chain, target, posed=None) -> list:
    """Poses with ``chain``'s end on the line of sight of ``target``.

    deltas : (B, 3, 3) float, the current pose; t : (3,) its root translation
    chain : list of slots, at least two (``search.limb_chains``)
    target : (2,) float, drawing point (SVG units, offset-0 frame: ``x = u·s, z = −v·s``)
    posed : None, or ``(vertices (V, 3), heads (P, 3))`` of the pose already skinned
        (:func:`~.mesh.skin`, :func:`~.mesh.slot_transforms`), shared by many calls
    Returns a list of ``(B, 3, 3)`` deltas (the root translation is unchanged), one per
    depth of :data:`DEPTH_FRACTIONS` and swivel of :data:`SWIVELS_DEG`; empty when the
    chain is shorter than two bones, binds no end vertices, or the target lies farther
    from its root in the picture than :data:`REACH_FACTOR` × its reach."""
    from .search import _turn_chain

    if len(chain) < 2:
        return []
    ends = chain_end_vertices(model, chain)
    if not ends.any():
        return []
    if posed is None:
        R, T, heads = slot_transforms(model, skeleton, deltas, t)
        posed = (skin(model, R, T), heads)
    vertices, heads = posed
    end = vertices[ends].mean(axis=0)
    root, mid = heads[chain[0]], heads[chain[1]]
    a, b = np.linalg.norm(mid - root), np.linalg.norm(end - mid)
    if a < 1e-9 or b < 1e-9:
        return []
    x, z = target[0] * scale, -target[1] * scale
    across = np.hypot(x - root[0], z - root[2])
    if across > REACH_FACTOR * (a + b):
        return []            # far beyond the limb's reach in the picture: another limb's strokes
    half_span = np.sqrt(max((a + b) ** 2 * 0.97 - across ** 2, 0.0))
    poses = []
    for f in DEPTH_FRACTIONS:
        goal = np.array([x, root[1] + f * half_span, z])
        reach = goal - root
        dist = np.linalg.norm(reach)
        if dist < 1e-9:
            continue
        axis = reach / dist
        dist = np.clip(dist, abs(a - b) + 1e-6, a + b - 1e-6)
        cos_root = np.clip((a * a + dist * dist - b * b) / (2 * a * dist), -1.0, 1.0)
        radius = a * np.sqrt(1.0 - cos_root * cos_root)
        p = perpendicular(axis, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
        q = np.cross(axis, p)
        for phi in np.radians(SWIVELS_DEG):
            new_mid = root + a * cos_root * axis + radius * (np.cos(phi) * p + np.sin(phi) * q)
            g1 = rotation_between(mid - root, new_mid - root)
            g2 = rotation_between(g1 @ (end - mid), goal - new_mid)
            poses.append(_turn_chain(model, skeleton, deltas, chain[0], chain[1], g1, g2))
    return poses
