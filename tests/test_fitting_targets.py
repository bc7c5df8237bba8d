"""The basin hop's stroke-target move (core/fitting/targets.py)."""
import numpy as np

from conftest import search_energy_problem
from gesture3d_addon.core.fitting import FitOptions, fit as F
from gesture3d_addon.core.fitting.mesh import project, render_contour_drawing, skin, slot_transforms
from gesture3d_addon.core.fitting.search import limb_chains
from gesture3d_addon.core.fitting.targets import (DEPTH_FRACTIONS, SWIVELS_DEG, chain_end_vertices,
                                                   limb_end_poses, unexplained_clusters)
from gesture3d_addon.core.kinematics import forward_kinematics, propagate_deltas
from gesture3d_addon.core.rotations import axis_angle_to_matrix


def test_unexplained_clusters_are_the_large_groups_of_costly_samples_largest_first():
    rng = np.random.default_rng(3)
    good = rng.uniform(0, 100, (200, 2))
    big = np.column_stack([np.linspace(10, 20, 12), np.full(12, 50.0)])     # 12 samples 1 apart
    small = np.column_stack([np.full(6, 80.0), np.linspace(5, 10, 6)])      # 6 samples
    lone = np.array([[60.0, 90.0], [62.5, 90.0], [65.0, 90.0]])             # too few
    pts = np.concatenate([good, big, small, lone])
    cost = np.concatenate([np.full(200, 0.1), np.full(12, 0.9), np.full(6, 0.8), np.full(3, 0.9)])
    c = unexplained_clusters(pts, cost, link=1.5, rho_min=0.5, min_samples=5, max_clusters=3)
    assert c.shape == (2, 2)
    np.testing.assert_allclose(c[0], [15.0, 50.0])
    np.testing.assert_allclose(c[1], [80.0, 7.5])
    assert unexplained_clusters(pts, cost, 1.5, max_clusters=1).shape == (1, 2)
    assert unexplained_clusters(pts, np.zeros(len(pts)), 1.5).shape == (0, 2)


def _arm_chain(model, sk, name):
    b = sk.index(name)
    return next(ch for ch in limb_chains(model)[0] if model.posing_bones[ch[0]] == b)


def test_limb_end_poses_put_the_hand_on_the_target_and_keep_the_rest(knight_rig):
    sk, g, model = knight_rig
    scale = 0.005
    d = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    t = np.zeros(3)
    chain = _arm_chain(model, sk, "upperarm.r")
    R, T, heads = slot_transforms(model, sk, d, t)
    ends = chain_end_vertices(model, chain)
    assert 0 < ends.sum() < len(ends)
    shoulder = project(heads[chain[0]][None], scale)[0]
    hand = project(skin(model, R, T)[ends].mean(axis=0)[None], scale)[0]
    # a target in reach: the hand brought in front of the chest, half the way to the shoulder
    target = shoulder + 0.5 * (hand - shoulder) * np.array([-1.0, 1.0])
    poses = limb_end_poses(model, sk, d, t, scale, chain, target)
    assert len(poses) == len(DEPTH_FRACTIONS) * len(SWIVELS_DEG)
    # the pose skinned by the caller gives the very same poses
    shared = limb_end_poses(model, sk, d, t, scale, chain, target, (skin(model, R, T), heads))
    assert all(np.array_equal(p, q) for p, q in zip(poses, shared)) and len(shared) == len(poses)
    limb = set(model.posing_bones[k] for k in chain)
    below = [b for b in range(sk.n_bones) if b in limb or any(
        a in limb for a in _ancestors(sk, b))]
    others = [b for b in range(sk.n_bones) if b not in below]
    depths = []
    h0, _ = forward_kinematics(sk, d, t)
    for p in poses:
        R2, T2, _ = slot_transforms(model, sk, p, t)
        end = skin(model, R2, T2)[ends].mean(axis=0)
        np.testing.assert_allclose(project(end[None], scale)[0], target, atol=1e-6 / scale)
        depths.append(end[1])
        np.testing.assert_allclose(p[others], d[others], atol=1e-12)
        h, _ = forward_kinematics(sk, p, t)
        np.testing.assert_allclose(h[others], h0[others], atol=1e-12)
    # the depth along the line of sight is not seen: the poses span it, toward and away
    assert max(depths) - min(depths) > 0.5 * np.linalg.norm(hand - shoulder) * scale
    # strokes far beyond the arm's reach are left to other limbs
    far = shoulder + 10.0 * (hand - shoulder)
    assert limb_end_poses(model, sk, d, t, scale, chain, far) == []


def _ancestors(sk, b):
    out, p = [], sk.parents[b]
    while p >= 0:
        out.append(p)
        p = sk.parents[p]
    return out


def test_stroke_target_move_brings_a_hidden_arm_onto_its_drawn_hand(knight_rig):
    """The drawing has the right hand in front of the chest; the pose has that arm turned
    away behind the body. The move finds the drawn hand and lowers the energy, and the
    refit hand lands on it."""
    sk, g, model = knight_rig
    scale = 0.005
    ua = sk.index("upperarm.r")
    below = [b for b in range(sk.n_bones) if b == ua or ua in _ancestors(sk, b)]
    truth = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    truth[below] = axis_angle_to_matrix(np.array([0.0, 0.0, np.radians(-75.0)]))  # arm forward
    truth = propagate_deltas(sk, truth)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    start = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    start[below] = axis_angle_to_matrix(np.array([0.0, 0.0, np.radians(100.0)]))   # arm back
    start = propagate_deltas(sk, start)
    opts = FitOptions(stroke_targets=2)
    prob, energy = search_energy_problem(sk, model, drawing, scale, opts)
    t = np.zeros(3)
    e0 = energy(start, t)
    d1, t1, e1 = F._stroke_target_move(prob, start, t, None, limb_chains(model)[0], energy, opts)
    assert e1 < e0 and e1 == energy(d1, t1)
    chain = _arm_chain(model, sk, "upperarm.r")
    ends = chain_end_vertices(model, chain)

    def hand_2d(d, tt):
        R, T, _ = slot_transforms(model, sk, d, tt)
        return project(skin(model, R, T)[ends].mean(axis=0)[None], scale)[0]

    H = drawing.diagonal()
    err0 = np.linalg.norm(hand_2d(start, t) - hand_2d(truth, t)) / H
    err1 = np.linalg.norm(hand_2d(d1, t1) - hand_2d(truth, t)) / H
    # the move reaches the hand's basin; the hop's full refit after it does the rest
    assert err0 > 0.08 and err1 < 0.04 and err1 < 0.5 * err0, (err0, err1)
    # nothing to explain: the move leaves the true pose as it is
    e_true = energy(truth, t)
    d2, t2, e2 = F._stroke_target_move(prob, truth, t, e_true, limb_chains(model)[0], energy, opts)
    assert e2 <= e_true and (e2 < e_true or d2 is truth)
