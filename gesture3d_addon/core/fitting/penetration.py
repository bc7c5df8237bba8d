"""Limbs passing through the torso: how deep, for the energy that ranks and checks poses.

A contour drawing cannot tell an arm in front of the body from the same arm swung through
it: a limb whose elbow or hand sits inside the chest hides behind the torso's outline as
well as a limb on the far side does. Real poses keep the limbs outside the body; the
fit's checked energy (:meth:`fit._Problem.checked_energy`) can charge how deep limb
points go into the torso (``FitOptions.penetration_weight``, opt-in: off by default, the
fits it changes end no better).

The torso is a chain of cylinders, one per torso slot (the slots in no limb chain,
:func:`search.limb_chains`): from the slot's head to its children's mean head, of the
radius the bind mesh gives it (a low percentile of the distances to that axis of its
dominant vertices between the two ends). A limb point (every limb joint below the
limb's first, and the midpoint of every limb bone between two joints) is ``(r − d) / r``
deep in a cylinder of radius ``r`` at distance ``d`` from its axis, between its two ends.
Depth already there in the bind pose (a knee under the hips, a shoulder's midpoint in the
chest) is not counted. Lengths are world units; depths are shares of the radius.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import forward_kinematics, propagate_deltas

#: percentile of a torso slot's dominant bind vertices' distances to its axis taken as its radius
RADIUS_PERCENTILE = 10.0


@dataclass
class TorsoCylinders:
    """The torso cylinders and limb points of one skinned skeleton (bind pose).

    cylinder_slots : (S,) int, the slot whose head starts each cylinder
    end_slots : list of S (n_s,) int arrays, the slots whose mean head ends it
    radii : (S,) float, cylinder radii (world units)
    point_slots : (L, 2) int, limb point = mean of the heads of its two slots (equal for a joint)
    bind_depth : (L, S) float, each point's depth in each cylinder in the bind pose
    """

    cylinder_slots: np.ndarray
    end_slots: list
    radii: np.ndarray
    point_slots: np.ndarray
    bind_depth: np.ndarray


def _cylinder_ends(cyl: TorsoCylinders, heads):
    a = heads[cyl.cylinder_slots]
    b = np.array([heads[e].mean(axis=0) for e in cyl.end_slots])
    return a, b


def _limb_points(cyl: TorsoCylinders, heads):
    return 0.5 * (heads[cyl.point_slots[:, 0]] + heads[cyl.point_slots[:, 1]])


def _slab_distances(points, a, b):
    """``(L, S) float``: distance of each of ``points (L, 3)`` to the axis of each segment
    ``a (S, 3) → b (S, 3)``, infinite where the point lies beyond either end (the
    neighbouring cylinder, or nothing, covers it: a round end cap would reach into the
    shoulders and the neck)."""
    ab = b - a
    ap = points[:, None, :] - a[None]
    t = (ap * ab[None]).sum(axis=2) / np.maximum((ab * ab).sum(axis=1), 1e-12)
    d = np.linalg.norm(ap - t[:, :, None] * ab[None], axis=2)
    return np.where((t >= 0) & (t <= 1), d, np.inf)


def _depths(cyl: TorsoCylinders, heads):
    a, b = _cylinder_ends(cyl, heads)
    d = _slab_distances(_limb_points(cyl, heads), a, b)
    return np.maximum(0.0, cyl.radii[None] - d) / cyl.radii[None]


def torso_cylinders(model, skeleton) -> TorsoCylinders | None:
    """The :class:`TorsoCylinders` of ``model`` (a :class:`mesh.SkinModel` of ``skeleton``),
    its limbs those of :func:`search.limb_chains`; None when the rig has no torso slot or
    no limb point."""
    from .search import limb_chains, torso_slots

    chains, children = limb_chains(model)
    torso = torso_slots(model, chains)
    heads = skeleton.rest_heads[model.posing_bones]
    dominant = np.argmax(model.weights, axis=1)
    cylinder_slots, end_slots, radii = [], [], []
    for k in torso:
        kids = [c for c in children[k] if c in torso] or children[k]
        if not kids:
            continue
        end = np.array(kids)
        a, b = heads[k], heads[end].mean(axis=0)
        verts = model.vertices[dominant == k]
        if len(verts) < 8 or np.linalg.norm(b - a) < 1e-6:
            continue
        d = _slab_distances(verts, a[None], b[None])[:, 0]
        d = d[np.isfinite(d)]
        if len(d) < 8:
            continue
        r = float(np.percentile(d, RADIUS_PERCENTILE))
        if r <= 0:
            continue
        cylinder_slots.append(k)
        end_slots.append(end)
        radii.append(r)
    points = []
    for ch in chains:
        for k in ch:
            for c in children[k]:
                points.append((k, c))               # the bone's midpoint
                points.append((c, c))               # the joint below it
    if not cylinder_slots or not points:
        return None
    cyl = TorsoCylinders(np.array(cylinder_slots), end_slots, np.array(radii),
                         np.array(points, dtype=np.int64), np.zeros(0))
    cyl.bind_depth = _depths(cyl, heads)
    return cyl


def posed_heads(model, skeleton, deltas, t) -> np.ndarray:
    """``(P, 3) float``: the posed heads of the posing slots."""
    heads, _ = forward_kinematics(skeleton, propagate_deltas(skeleton, deltas), t)
    return heads[model.posing_bones]


def limb_penetration(cyl: TorsoCylinders, heads) -> np.ndarray:
    """``(L, S) float``: how deep each limb point goes into each torso cylinder beyond its
    bind depth, in shares of the cylinder's radius (0: not in, or no deeper than in the
    bind pose). heads : (P, 3) posed slot heads (:func:`posed_heads`)."""
    return np.maximum(0.0, _depths(cyl, heads) - cyl.bind_depth)
