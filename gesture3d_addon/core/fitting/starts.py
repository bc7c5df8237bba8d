"""Initial poses for the fit that need no 2D matching: the bind pose turned about the
vertical (view z) axis, its joints' or its skin's 2D box centred on the drawing's bounding
box, or its top on the drawing's top when the drawing is much shorter (offset-0 drawing
frame)."""
from __future__ import annotations

import numpy as np

from ..kinematics import checked_deltas, joint_positions, project_to_drawing, propagate_deltas
from ..rotations import axis_angle_to_matrix
from .fit import skin_model_for
from .mesh import project, skin, slot_transforms

DEFAULT_YAWS_DEG = (-45.0, 0.0, 45.0)


def bind_starts(skeleton, graph, drawing, scale, yaws_deg=DEFAULT_YAWS_DEG, centre="joints",
                top_when_shorter=0.0):
    """``[(deltas (B, 3, 3), root_translation (3,)), ...]``: one per yaw (degrees, about
    world +Z through the posing root's head), each with the 2D box of its posed joints
    (``centre="joints"``) or of its posed skin (``"skin"``; the joints' when the skeleton
    has no mesh) centred on the drawing's box.

    The drawing outlines the skin, and the two differ most for characters with hats, robes
    or tails: centring the joints' box puts the KayKit Mage, whose hat stands far above
    the head bone, a tenth of the drawing's diagonal too high.

    top_when_shorter : a ratio r (0: never). Where the drawing's box is less than r × the
        start's box high, the start's box top goes on the drawing's top (still centred
        across). A figure drawn much shorter than it stands is crouched, kneeling or bent
        over; its head is still the top of the drawing, and centred, the start has the head
        and torso (most of a KayKit character's outline) below their strokes and the legs
        through the drawing's bottom edge, which the limb search cannot undo."""
    if centre not in ("joints", "skin"):
        raise ValueError(f"bind_starts: centre must be 'joints' or 'skin', not {centre!r}")
    if not 0.0 <= top_when_shorter:
        raise ValueError(f"bind_starts: top_when_shorter must be a ratio >= 0, not {top_when_shorter!r}")
    lo, hi = drawing.bbox()
    model = None
    if centre == "skin" and len(skeleton.triangles):
        model = skin_model_for(skeleton)
    root_bones = [b for b in range(skeleton.n_bones) if skeleton.posing[b]
                  and not _has_posing_ancestor(skeleton, b)]
    out = []
    for y in yaws_deg:
        r = axis_angle_to_matrix(np.array([0.0, 0.0, np.radians(float(y))]))
        d = np.tile(np.eye(3), (skeleton.n_bones, 1, 1))
        for b in root_bones:
            d[b] = r
        d = _propagate_from_roots(skeleton, d, root_bones)
        if model is not None:
            R, T, _ = slot_transforms(model, skeleton, d, np.zeros(3))
            p2 = project(skin(model, R, T), scale)                 # (V, 2) SVG units
        else:
            p2 = project_to_drawing(joint_positions(skeleton, graph, d, np.zeros(3)), scale, (0.0, 0.0))
        out.append((d, _placed_on(p2, lo, hi, scale, top_when_shorter)))
    return out


def _placed_on(p2, lo, hi, scale, top_when_shorter=0.0) -> np.ndarray:
    """``(3,)`` root translation that moves points ``p2 (N, 2)`` (SVG units, posed at zero
    translation) to have their box centred on the drawing's box ``lo, hi (2,)``, or their
    top on its top where the drawing is less than ``top_when_shorter`` × their height."""
    shift = (lo + hi) / 2 - (p2.min(axis=0) + p2.max(axis=0)) / 2
    start_height, drawn_height = np.ptp(p2[:, 1]), hi[1] - lo[1]
    if drawn_height < top_when_shorter * start_height:
        shift[1] = lo[1] - p2[:, 1].min()          # SVG y points down: the tops meet
    return np.array([shift[0] * scale, 0.0, -shift[1] * scale])


def pose_start(skeleton, graph, drawing, scale, deltas):
    """``(deltas (B, 3, 3), root_translation (3,))``: the pose ``deltas`` (another drawing's,
    a storyboard's previous one) as a start for this drawing, its joints' 2D box centred on
    the drawing's box (offset-0 drawing frame)."""
    deltas = checked_deltas(skeleton, deltas, "pose_start")
    p2 = project_to_drawing(joint_positions(skeleton, graph, deltas, np.zeros(3)), scale, (0.0, 0.0))
    lo, hi = drawing.bbox()
    return deltas.copy(), _placed_on(p2, lo, hi, scale)


def _has_posing_ancestor(sk, b):
    p = sk.parents[b]
    while p >= 0:
        if sk.posing[p]:
            return True
        p = sk.parents[p]
    return False


def _propagate_from_roots(sk, d, root_bones):
    """Every bone below a turned root turns with it (posing bones keep the bind relative
    rotation, i.e. the root's delta)."""
    out = d.copy()
    for b in range(sk.n_bones):
        p = sk.parents[b]
        if b in root_bones or p < 0:
            continue
        out[b] = out[p]
    return propagate_deltas(sk, out)


def starts_from_pose_result(result, with_alternatives: bool = True):
    """Starts from a pipeline ``PoseResult`` (and its ranked alternatives), brought to
    the offset-0 drawing frame the fit works in: a result placed on the ground carries
    its offset ``(tx, tz)`` in ``root_translation``, so ``t − (tx, 0, tz)``. After the
    fit, call ``pipeline.place_on_ground`` again for the final offset."""
    out = []
    for r in [result] + (list(result.alternatives) if with_alternatives else []):
        off = np.zeros(2) if r.offset is None else np.asarray(r.offset, float)
        out.append((np.asarray(r.deltas, float),
                    np.asarray(r.root_translation, float) - np.array([off[0], 0.0, off[1]])))
    return out
