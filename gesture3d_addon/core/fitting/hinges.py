"""Hinge sense of paired limbs: knees, elbows and ankles bend the way the rig's rest pose does.

Rigs are built with a small pre-bend at knees and elbows (so IK knows which way to fold):
the KayKit elbows 6°, knees 12°, ankles 54°, the Fox's legs 4–156°. An orthographic
silhouette hardly tells a limb pointing toward the viewer from one pointing away, and of
the depth choices of a two-bone chain some fold the joint backwards. On the benchmark's 31
clean poses, of all 310 hinge joints 3 fold back, and of the 230 bent more than 20° all but
one bend the rest pose's way (a Knight ankle folds 33°), measured with the least-twist
convention below. The contour fit without this term folded 14 of 72 arm and leg joints
backwards (session 6, measured on the bone axes).

Directions are the bones' rest *segments* (``Skeleton.rest_segments``: head to the next
joint), not their axes: the Fox's and CesiumMan's axes stand 60-150° off the limbs (with
the axes the Fox's front paws seemed to fold back in 4 of 7 poses).

The bend is measured without the bone's twist (which the silhouette does not tell): the
expected hinge axis is the rest one carried by the parent's rotation and the *least-twist*
swing from the bone's rest direction to its current direction in the parent's frame.

Only left/right paired chains (``skeleton.mirror``) count: tails, necks and spines bend
either way.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import propagate_deltas
from ..rotations import perpendicular
from .search import _turn_chain, depth_flipped_limb, limb_chains, subtree_slots


@dataclass
class HingePairs:
    """Consecutive bones ``(a, b)`` of paired limb chains whose rest pose bends at b's head.

    upper, lower, parent : (K,) int bone indices (``parent`` of ``upper``; -1 for none)
    upper_slot, lower_slot : (K,) int the posing slots of ``upper`` and ``lower``
    rest_upper, rest_lower : (K, 3) unit rest directions
    rest_axis : (K, 3) unit rest bend axis ``rest_upper × rest_lower``
    """

    upper: np.ndarray
    lower: np.ndarray
    parent: np.ndarray
    upper_slot: np.ndarray
    lower_slot: np.ndarray
    rest_upper: np.ndarray
    rest_lower: np.ndarray
    rest_axis: np.ndarray

    def __len__(self):
        return len(self.upper)


def hinge_pairs(model, skeleton, min_rest_bend_deg: float = 2.0) -> HingePairs:
    """The hinge pairs of ``skeleton`` (see :class:`HingePairs`): bones of limb chains with
    a mirror partner whose rest directions differ by at least ``min_rest_bend_deg``."""
    pb = model.posing_bones
    mirror = skeleton.mirror if skeleton.mirror is not None else -np.ones(skeleton.n_bones, int)
    rest = skeleton.rest_segments()
    rest = rest / np.maximum(np.linalg.norm(rest, axis=1, keepdims=True), 1e-12)
    rows = []
    for chain in limb_chains(model)[0]:
        if mirror[pb[chain[0]]] < 0:
            continue
        for ka, kb in zip(chain[:-1], chain[1:]):
            a, b = int(pb[ka]), int(pb[kb])
            axis = np.cross(rest[a], rest[b])
            if np.linalg.norm(axis) < np.sin(np.radians(min_rest_bend_deg)):
                continue
            rows.append((a, b, int(skeleton.parents[a]), ka, kb, rest[a], rest[b],
                         axis / np.linalg.norm(axis)))
    if not rows:
        i, z = np.zeros(0, int), np.zeros((0, 3))
        return HingePairs(i, i, i, i, i, z, z, z)
    a, b, p, ka, kb, ra, rb, ax = zip(*rows)
    return HingePairs(np.array(a), np.array(b), np.array(p), np.array(ka), np.array(kb),
                      np.array(ra), np.array(rb), np.array(ax))


def signed_bends(deltas, pairs: HingePairs) -> np.ndarray:
    """(K,) the signed bend angle at each hinge (radians), ``atan2((u_a × u_b) · axis,
    u_a · u_b)`` with ``u`` the posed bone directions and ``axis`` the expected hinge axis
    (the rest axis carried by the parent's rotation and the least-twist swing of the upper
    bone): positive the rest pose's way, negative folded backwards.

    deltas : (B, 3, 3) world-frame bone rotations (rest → posed)."""
    if len(pairs) == 0:
        return np.zeros(0)
    p = pairs.parent
    Rp = np.where((p >= 0)[:, None, None], deltas[np.maximum(p, 0)], np.eye(3))
    ua = np.einsum("kij,kj->ki", deltas[pairs.upper], pairs.rest_upper)
    ub = np.einsum("kij,kj->ki", deltas[pairs.lower], pairs.rest_lower)
    in_parent = np.einsum("kji,kj->ki", Rp, ua)                       # Rpᵀ · ua
    axis = np.einsum("kij,kj->ki", Rp, _swung(pairs.rest_upper, in_parent, pairs.rest_axis))
    return np.arctan2((np.cross(ua, ub) * axis).sum(axis=1), (ua * ub).sum(axis=1))


def _swung(a, b, v):
    """``(K, 3)``: each ``v`` turned by the smallest rotation taking direction ``a`` onto
    ``b`` (rows of ``(K, 3)`` each; :func:`~..rotations.rotation_between`, a half turn about
    a perpendicular when they are opposite)."""
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=1)
    c = (a * b).sum(axis=1)
    regular = s >= 1e-12
    out = np.where((c > 0)[:, None], v, 0.0)
    if regular.any():
        k, vr, cr = axis[regular], v[regular], c[regular]
        # Rodrigues with sin θ = s, cos θ = c: v c + k × v + k (k · v)(1 − c)/s²
        out[regular] = (cr[:, None] * vr + np.cross(k, vr)
                        + k * ((k * vr).sum(axis=1) * (1 - cr) / s[regular] ** 2)[:, None])
    flip = ~regular & (c <= 0)
    for i in np.flatnonzero(flip):
        perp = perpendicular(a[i])
        out[i] = 2 * perp * (perp @ v[i]) - v[i]
    return out


def hinge_violation(deltas, pairs: HingePairs) -> float:
    """Σ max(0, −bend) over the hinges (:func:`signed_bends`, radians): 0 when every knee
    and elbow bends the rest pose's way, π/2 for one folded backwards at 90°."""
    if len(pairs) == 0:
        return 0.0
    return float(np.maximum(-signed_bends(deltas, pairs), 0.0).sum())


def folded_hinges(deltas, pairs: HingePairs) -> np.ndarray:
    """Indices of the hinges folded backwards at ``deltas`` (:func:`signed_bends` < 0)."""
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(signed_bends(deltas, pairs) < 0)


def hinge_flips(model, skeleton, deltas, pairs: HingePairs, i: int) -> list:
    """The depth flips that can unfold hinge ``i`` without moving the joints in 2D, each
    (B, 3, 3) deltas: the lower bone alone, the upper bone alone, the upper bone and
    everything below it, the lower bone and everything below it (each bone mirrored
    through the picture plane, :func:`~.search.depth_flipped_limb`). The caller picks
    with its energy."""
    ka, kb = int(pairs.upper_slot[i]), int(pairs.lower_slot[i])
    below = subtree_slots(model, kb).tolist()
    return [depth_flipped_limb(model, skeleton, deltas, sel)
            for sel in ([kb], [ka], [ka] + below, below)]


def stub_slots(model, skeleton, max_ratio: float = 0.5) -> np.ndarray:
    """``(S,) int`` posing slots of the *stub* bones, parents first: from the third bone of a
    limb chain on, bones shorter than ``max_ratio`` × the chain's first bone (the KayKit
    wrists and hands, CesiumMan's feet; no Fox bone).

    A KayKit hand is a ball around the wrist: its outline hardly changes as the wrist
    turns, and the contour fit left the wrists 40-160° off the forearm on clean drawings
    where every pose of the clips keeps them within 3° of the rest bend. Length alone does
    not say a part is round (CesiumMan's feet are long shoes on short bones): the fit
    straightens a stub only when the drawing agrees (:func:`straightened_stubs`)."""
    pb = model.posing_bones
    length = np.linalg.norm(skeleton.rest_segments()[pb], axis=1)
    out = [k for chain in limb_chains(model)[0] for k in chain[2:]
           if length[k] < max_ratio * length[chain[0]]]
    return np.asarray(out, dtype=np.int64)


def straightened_stubs(model, skeleton, deltas, slots) -> np.ndarray:
    """``(B, 3, 3)`` deltas with the stub bones ``slots`` (parents first) back at their rest
    bend to the parent: each takes its posing parent's world-frame delta, so the part turns
    with the limb as in the bind pose; the bones below a stub turn with it, every other bone
    is unchanged."""
    pb, ps = model.posing_bones, model.parent_slot
    new = propagate_deltas(skeleton, np.array(deltas, float))
    for k in slots:
        new = _turn_chain(model, skeleton, new, k, None, new[pb[ps[k]]] @ new[pb[k]].T, None)
    return new
