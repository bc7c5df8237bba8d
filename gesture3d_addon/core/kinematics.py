"""Forward kinematics and the conversion of a solved pose into Blender bone rotations.

A pose is stored as one **delta rotation per bone** in the view frame,
``deltas : (B, 3, 3)``: bone b's posed orientation is ``deltas[b] @ rest_rotations[b]``,
and a child's head moves rigidly with its parent:
``head[b] = head[p] + deltas[p] @ (rest_head[b] − rest_head[p])``. Root bones are moved
by ``root_translation : (3,)`` (view frame, world units). Bones outside the posing
skeleton keep their bind *local* rotation, so their delta equals their parent's.
"""
from __future__ import annotations

import numpy as np

from .rotations import matrix_to_quat, orthonormalize, rotation_between


def propagate_deltas(skeleton, deltas: np.ndarray) -> np.ndarray:
    """Deltas of every bone, ``(B, 3, 3)``: posing bones keep ``deltas[b]``; the others
    take their parent's (identity at a root)."""
    out = np.array(deltas, dtype=np.float64, copy=True)
    for b in range(skeleton.n_bones):
        if not skeleton.posing[b]:
            p = skeleton.parents[b]
            out[b] = out[p] if p >= 0 else np.eye(3)
    return out


def forward_kinematics(skeleton, deltas: np.ndarray, root_translation=None):
    """Posed ``(heads, tails)``, each ``(B, 3) float`` in the view frame.

    deltas : (B, 3, 3) view-frame delta rotations (see module doc)
    root_translation : (3,) float or None
    """
    t = np.zeros(3) if root_translation is None else np.asarray(root_translation, float)
    rh, rt = skeleton.rest_heads, skeleton.rest_tails
    heads = np.empty_like(rh)
    for b in range(skeleton.n_bones):
        p = skeleton.parents[b]
        heads[b] = rh[b] + t if p < 0 else heads[p] + deltas[p] @ (rh[b] - rh[p])
    tails = heads + np.einsum("bij,bj->bi", deltas, rt - rh)
    return heads, tails


def joint_positions(skeleton, graph, deltas: np.ndarray, root_translation=None) -> np.ndarray:
    """Posed positions of the posing joints, ``(J, 3) float`` (view frame)."""
    heads, _ = forward_kinematics(skeleton, deltas, root_translation)
    out = np.empty((graph.n_joints, 3))
    for j, name in enumerate(graph.names):
        if name.endswith(":tip"):
            b = graph.edge_bones[j]
            out[j] = heads[b] + deltas[b] @ (graph.positions[j] - skeleton.rest_heads[b])
        else:
            out[j] = heads[skeleton.index(name)]
    return out


def deltas_from_joints(skeleton, graph, joints: np.ndarray):
    """Bone deltas that carry the bind joints to ``joints : (J, 3)`` (view frame).

    Each posing bone turns by the smallest rotation (after its parent's) that aligns the
    offsets to the joints it carries (one offset: exact swing; several: Kabsch fit).
    Returns ``(deltas (B, 3, 3), root_translation (3,))``. Exact when ``joints`` keep the
    bind lengths and the rigid offsets of each bone.
    """
    joints = np.asarray(joints, dtype=np.float64).reshape(graph.n_joints, 3)
    deltas = np.tile(np.eye(3), (skeleton.n_bones, 1, 1))
    carried = {}
    for j in range(graph.n_joints):
        b = graph.edge_bones[j]
        if b >= 0:
            carried.setdefault(int(b), []).append(j)
    root_joint = int(np.flatnonzero(graph.parents < 0)[0])
    root_translation = joints[root_joint] - graph.positions[root_joint]
    for b in range(skeleton.n_bones):
        p = skeleton.parents[b]
        parent_delta = deltas[p] if p >= 0 else np.eye(3)
        if not skeleton.posing[b] or b not in carried:
            deltas[b] = parent_delta
            continue
        origin_j = graph.bone_joints[b]
        rest_vecs = np.array([graph.positions[j] - graph.positions[origin_j] for j in carried[b]])
        new_vecs = np.array([joints[j] - joints[origin_j] for j in carried[b]])
        pre = rest_vecs @ parent_delta.T
        if len(pre) == 1:
            r = rotation_between(pre[0], new_vecs[0])
        else:
            h = pre.T @ new_vecs
            u, _, vt = np.linalg.svd(h)
            d = np.sign(np.linalg.det(vt.T @ u.T))
            r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
        deltas[b] = orthonormalize(r @ parent_delta)
    # Root translation: the posed root joint is the root bone's head, possibly below
    # non-posing ancestors (which keep their bind rotation and so translate rigidly).
    return deltas, root_translation


def _split_view_from_armature(skeleton):
    m = skeleton.view_from_armature
    lin = m[:3, :3]
    scale = float(np.cbrt(abs(np.linalg.det(lin))))
    return lin / scale, scale


def checked_deltas(skeleton, deltas, what: str) -> np.ndarray:
    """``deltas`` as a float ``(B, 3, 3)`` array for ``skeleton``, or a ValueError naming
    ``what`` when it has another shape or a value that is not finite."""
    deltas = np.asarray(deltas, float)
    if deltas.shape != (skeleton.n_bones, 3, 3) or not np.all(np.isfinite(deltas)):
        raise ValueError(f"{what}: deltas must be finite ({skeleton.n_bones}, 3, 3), not {deltas.shape}")
    return deltas


def deltas_for_skeleton(deltas: np.ndarray, source, target) -> np.ndarray:
    """``(B, 3, 3)``: the pose ``deltas (B, 3, 3)``, view-frame deltas over the skeleton
    ``source``, as deltas over ``target``, the same rig read through another view (a camera
    that moved) or placed otherwise (object animation that turned it): the same pose in the
    armature's own frame, so the same keyed local rotations. With ``R`` each skeleton's
    view-from-armature rotation, ``δ_target = R_t R_sᵀ δ R_s R_tᵀ`` (a delta turns the view
    frame: ``δ_view = R δ_armature Rᵀ``). The two must have the same bones."""
    if list(source.bone_names) != list(target.bone_names):
        raise ValueError("deltas_for_skeleton: the two skeletons have different bones")
    deltas = checked_deltas(target, deltas, "deltas_for_skeleton")
    r_target, r_source = _split_view_from_armature(target)[0], _split_view_from_armature(source)[0]
    if np.array_equal(r_target, r_source):
        return deltas.copy()          # the same view of the rig: the very same deltas
    turn = r_target @ r_source.T
    return turn @ deltas @ turn.T


def local_pose(skeleton, deltas: np.ndarray, root_translation=None):
    """Blender pose-bone values for a pose: ``(quats (B, 4) (w, x, y, z), root_locations
    (B, 3))``.

    ``quats[b]`` is the bone's local rotation (``matrix_basis``) and ``root_locations[b]``
    its local location (zero except for root bones), assuming bones inherit rotation.
    Derivation: Blender's armature-space pose is ``M_b = M_p · Rest_p⁻¹ · Rest_b · Basis_b``;
    with armature-space deltas ``D`` this gives ``Basis_b = Rrest_bᵀ · D_pᵀ · D_b · Rrest_b``.
    """
    a_rot, a_scale = _split_view_from_armature(skeleton)
    d_arm = np.einsum("ji,bjk,kl->bil", a_rot, deltas, a_rot)  # A^T D A
    r_rest = orthonormalize(skeleton.rest_local_matrices[:, :3, :3])
    quats = np.empty((skeleton.n_bones, 4))
    locs = np.zeros((skeleton.n_bones, 3))
    t = np.zeros(3) if root_translation is None else np.asarray(root_translation, float)
    t_arm = a_rot.T @ t / a_scale
    for b in range(skeleton.n_bones):
        p = skeleton.parents[b]
        rel = d_arm[b] if p < 0 else d_arm[p].T @ d_arm[b]
        quats[b] = matrix_to_quat(orthonormalize(r_rest[b].T @ rel @ r_rest[b]))
        if p < 0:
            locs[b] = r_rest[b].T @ t_arm
    return quats, locs


def project_to_drawing(points: np.ndarray, scale: float, offset) -> np.ndarray:
    """View-frame points ``(N, 3)`` -> drawing points ``(N, 2)`` (SVG units, +v down):
    ``u = (x − tx)/s``, ``v = −(z − tz)/s`` with ``offset = (tx, tz)``."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([(p[:, 0] - offset[0]) / scale, -(p[:, 2] - offset[1]) / scale])


def drawing_to_view(points_2d: np.ndarray, scale: float, offset, depth: float = 0.0) -> np.ndarray:
    """Inverse of :func:`project_to_drawing` at depth ``y = depth``: ``(N, 2) -> (N, 3)``."""
    q = np.asarray(points_2d, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([q[:, 0] * scale + offset[0], np.full(len(q), depth), -q[:, 1] * scale + offset[1]])
