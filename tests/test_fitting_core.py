"""Contour fitting (core/fitting): skinning, contour extraction, Jacobian, and a fit that
recovers a known small pose perturbation from the Knight's own rendered contours."""

import numpy as np
import pytest
import scipy.sparse as sp

from conftest import KNIGHT, MAGE
from gesture3d_addon.core.fitting import (FitOptions, build_skin_model, contour_edges,
                                          fit_pose_to_drawing, skin, slot_transforms)
from gesture3d_addon.core.fitting.mesh import project, render_contour_drawing
from gesture3d_addon.core.kinematics import joint_positions
from gesture3d_addon.core.rotations import axis_angle_to_matrix
from gesture3d_addon.core.skeleton import Skeleton


def _uv_sphere(n_seg=16, n_ring=8, r=1.0):
    """Sphere with poles on ±Y (rings at constant y; the equator y = 0 is a ring)."""
    verts = [(0.0, -r, 0.0)]
    for i in range(1, n_ring):
        phi = np.pi * i / n_ring
        for j in range(n_seg):
            th = 2 * np.pi * j / n_seg
            verts.append((r * np.sin(phi) * np.cos(th), -r * np.cos(phi), r * np.sin(phi) * np.sin(th)))
    verts.append((0.0, r, 0.0))
    tris = []
    ring = lambda i, j: 1 + (i - 1) * n_seg + (j % n_seg)  # noqa: E731
    for j in range(n_seg):
        tris.append((0, ring(1, j + 1), ring(1, j)))
        tris.append((len(verts) - 1, ring(n_ring - 1, j), ring(n_ring - 1, j + 1)))
    for i in range(1, n_ring - 1):
        for j in range(n_seg):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            tris += [(a, b, d), (a, d, c)]
    return np.array(verts), np.array(tris)


def _two_bone_skeleton(verts, tris, weights_upper):
    """Bone 0 from the origin up to z = 1, bone 1 from z = 1 to z = 2; vertices weighted
    to bone 1 by ``weights_upper``."""
    B = 2
    heads = np.array([[0, 0, 0], [0, 0, 1.0]])
    tails = np.array([[0, 0, 1.0], [0, 0, 2.0]])
    rot = np.tile(np.eye(3), (B, 1, 1))
    w = np.column_stack([1 - weights_upper, weights_upper])
    return Skeleton(["lower", "upper"], [-1, 0], heads, tails, rot, np.tile(np.eye(4), (B, 1, 1)),
                    np.eye(4), np.ones(B, bool), verts, sp.csr_matrix(w), posing=np.ones(B, bool),
                    triangles=tris)


def test_identity_pose_skins_to_bind_vertices():
    v, t = _uv_sphere()
    sk = _two_bone_skeleton(v, t, np.clip(v[:, 2], 0, 1))
    m = build_skin_model(sk)
    R, T, _ = slot_transforms(m, sk, np.tile(np.eye(3), (2, 1, 1)), np.zeros(3))
    assert np.abs(skin(m, R, T) - m.vertices).max() < 1e-12
    # a translation moves every vertex rigidly
    R, T, _ = slot_transforms(m, sk, np.tile(np.eye(3), (2, 1, 1)), np.array([0.5, 0.0, -1.0]))
    assert np.allclose(skin(m, R, T) - m.vertices, [0.5, 0.0, -1.0])


def test_skinning_blends_bone_transforms():
    v, t = _uv_sphere()
    wu = np.where(v[:, 2] > 0, 1.0, 0.0)
    sk = _two_bone_skeleton(v + [0, 0, 1.0], t, wu)
    m = build_skin_model(sk)
    D = np.tile(np.eye(3), (2, 1, 1))
    D[1] = axis_angle_to_matrix(np.array([0.0, np.pi / 2, 0.0]))
    R, T, _ = slot_transforms(m, sk, D, np.zeros(3))
    posed = skin(m, R, T)
    up = m.weights[:, 1] > 0.5
    expect = (m.vertices[up] - [0, 0, 1.0]) @ D[1].T + [0, 0, 1.0]
    assert np.allclose(posed[up], expect)
    assert np.allclose(posed[~up], m.vertices[~up])


def test_sphere_contour_is_the_silhouette_circle():
    v, t = _uv_sphere(n_seg=16, n_ring=8)
    sk = _two_bone_skeleton(v, t, np.zeros(len(v)))
    m = build_skin_model(sk)
    e = contour_edges(m, m.vertices)
    ends = m.vertices[m.edges[e]].reshape(-1, 3)
    assert len(e) == 16                                   # the equator ring
    assert np.allclose(ends[:, 1], 0.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(ends[:, [0, 2]], axis=1), 1.0)
    # tilted: the projected contour still bounds the unit disc
    D = np.tile(axis_angle_to_matrix(np.array([0.4, 0.0, 0.3])), (2, 1, 1))
    R, T, _ = slot_transforms(m, sk, D, np.zeros(3))
    posed = skin(m, R, T)
    e = contour_edges(m, posed)
    p2 = project(posed[m.edges[e]].reshape(-1, 3), 1.0)
    rad = np.linalg.norm(p2, axis=1)
    assert len(e) >= 16 and rad.min() > np.cos(np.pi / 8) - 0.05 and rad.max() <= 1.0 + 1e-9


def test_sample_jacobian_matches_finite_differences(knight_skeleton):
    from gesture3d_addon.core.fitting import fit as F
    sk, g = knight_skeleton
    rng = np.random.default_rng(1)
    D = _random_pose(sk, rng, 0.3)
    t = np.array([0.05, 0.0, 0.1])
    scale = 0.005
    drawing = render_contour_drawing(sk, D, t, scale)
    pb = F._Problem(sk, build_skin_model(sk), drawing, scale, FitOptions())
    ev = pb.evaluate(D, t, need_jac=True)
    step = rng.normal(0, 1, pb.n_params) * 1e-6
    d1, t1 = pb.apply(D, t, step)
    R, T, _ = slot_transforms(pb.m, sk, d1, t1)
    p2 = project(skin(pb.m, R, T), scale)
    moved = (1 - ev["t"])[:, None] * p2[ev["va"]] + ev["t"][:, None] * p2[ev["vb"]]
    fd = (moved - ev["pts"]) / pb.H
    an = np.column_stack([ev["Ju"] @ step, ev["Jv"] @ step])
    assert np.abs(fd - an).max() < 1e-3 * np.abs(fd).max()


def test_lm_steps_keep_the_deltas_rotations_and_the_bone_lengths(knight_skeleton):
    """Issue 5's "bone lengths kept exactly by construction" through a fit's many LM steps:
    every step's deltas stay rotations. (A step composes a child's delta with its parent's
    transpose; unrepaired, the rounding grew step by step to 0.3 of |δᵀδ − I| after 500
    random steps, and to 3e-3 in a benchmark drawing's fit.)"""
    from gesture3d_addon.core.fitting import fit as F
    from gesture3d_addon.core.kinematics import forward_kinematics
    sk, g = knight_skeleton
    scale = 0.005
    d = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    t = np.zeros(3)
    pb = F._Problem(sk, build_skin_model(sk), render_contour_drawing(sk, d, t, scale), scale,
                    FitOptions())
    rng = np.random.default_rng(0)
    rest_lengths = np.linalg.norm(sk.rest_tails - sk.rest_heads, axis=1)
    for _ in range(500):
        d, t = pb.apply(d, t, rng.normal(0, 0.05, pb.n_params))
    assert np.abs(np.einsum("bji,bjk->bik", d, d) - np.eye(3)).max() < 1e-12
    assert np.abs(np.linalg.det(d) - 1).max() < 1e-12
    heads, tails = forward_kinematics(sk, d, t)
    assert np.abs(np.linalg.norm(tails - heads, axis=1) - rest_lengths).max() < 1e-12 * rest_lengths.max()


def test_kept_evaluations_and_energies_equal_new_ones(knight_skeleton):
    """The problem's memos (an LM step's accepted pose evaluated again with its Jacobian,
    energy checks of poses seen before) return exactly what a new evaluation gives."""
    from gesture3d_addon.core.fitting import fit as F
    sk, g = knight_skeleton
    rng = np.random.default_rng(4)
    D = _random_pose(sk, rng, 0.3)
    t = np.array([0.02, 0.0, -0.03])
    scale = 0.005
    drawing = render_contour_drawing(sk, D, t, scale)
    model = build_skin_model(sk)
    poses = [(_random_pose(sk, rng, 0.2), t) for _ in range(F._Problem.RECENT_EVALUATIONS + 2)]
    kept = F._Problem(sk, model, drawing, scale, FitOptions())
    first = [kept.evaluate(d, tt, visibility=False) for d, tt in poses]
    again = kept.evaluate(*poses[-1], need_jac=True, visibility=False)
    assert again is first[-1]                          # the kept result, Jacobian added
    assert kept.evaluate(*poses[0], visibility=False) is not first[0]   # pushed out
    new = F._Problem(sk, model, drawing, scale, FitOptions()).evaluate(
        *poses[-1], need_jac=True, visibility=False)
    for key in ("pts", "Ju", "Jv"):
        assert np.array_equal(again[key], new[key])
    assert np.array_equal(again["md"][1], new["md"][1])
    # a different visibility is a different evaluation
    assert kept.evaluate(*poses[-1], visibility=True) is not first[-1]
    for sigma in (None, 0.03):
        e = kept.energy_at(*poses[1], sigma)
        assert e == kept.energy_at(*poses[1], sigma)
        fresh = F._Problem(sk, model, drawing, scale, FitOptions())
        assert e == fresh.checked_energy(*poses[1], sigma)[1]
    assert kept.energy_at(*poses[1], 0.03) != kept.energy_at(*poses[1])

@pytest.fixture(scope="module")
def knight_skeleton():
    import bpy
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    from gesture3d_addon.core.skeleton import build_joint_graph
    bpy.ops.wm.read_factory_settings(use_empty=True)
    arm = find_armature(import_character(KNIGHT))
    sk = skeleton_from_armature(arm)
    g = build_joint_graph(sk)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return sk, g


def _random_pose(sk, rng, sigma, base=None):
    """Posing bones turned (relative to the parent, world frame) by N(0, sigma) rotation
    vectors on top of ``base`` (bind when None)."""
    from gesture3d_addon.core.kinematics import propagate_deltas
    D = np.tile(np.eye(3), (sk.n_bones, 1, 1)) if base is None else base.copy()
    out = D.copy()
    for b in range(sk.n_bones):
        p = sk.parents[b]
        rel = D[b] if p < 0 else D[p].T @ D[b]   # not exact for world-frame deltas; fine
        r = axis_angle_to_matrix(rng.normal(0, sigma, 3)) if sk.posing[b] else np.eye(3)
        parent = out[p] if p >= 0 else np.eye(3)
        out[b] = r @ parent @ (rel if p >= 0 else D[b])
    return propagate_deltas(sk, out)


def test_fit_recovers_a_small_perturbation_of_the_knight(knight_skeleton):
    sk, g = knight_skeleton
    rng = np.random.default_rng(7)
    scale = 0.005
    truth = _random_pose(sk, rng, 0.25)
    t_true = np.zeros(3)
    drawing = render_contour_drawing(sk, truth, t_true, scale)
    H = drawing.diagonal()
    start = _random_pose(sk, np.random.default_rng(11), 0.12, base=truth)
    t_start = np.array([0.02, 0.0, -0.02])
    j_true = joint_positions(sk, g, truth, t_true)
    j0 = joint_positions(sk, g, start, t_start)
    # local refinement only (the limb search is for far starts)
    res = fit_pose_to_drawing(sk, g, drawing, scale, [(start, t_start)], options={"search": "none"})
    err = lambda j: np.linalg.norm((j - j_true)[:, [0, 2]], axis=1) / scale / H  # noqa: E731
    e0, e1 = err(j0).mean(), err(res.joints_3d).mean()
    assert e1 < 0.5 * e0, (e0, e1)
    assert e1 < 0.02, (e0, e1)
    assert res.energy < res.per_start[0]["energy_initial"]
    assert res.deltas.shape == (sk.n_bones, 3, 3) and res.joints_3d.shape == (g.n_joints, 3)


def test_distance_field_and_limb_chains(knight_skeleton):
    from gesture3d_addon.core.drawing import Drawing
    from gesture3d_addon.core.fitting.search import DistanceField, limb_chains
    d = Drawing([np.array([[0.0, 0.0], [100.0, 0.0]]), np.array([[0.0, 50.0], [100.0, 50.0]])])
    f = DistanceField(d, pixels=200)
    got = f(np.array([[50.0, 10.0], [50.0, 25.0], [50.0, -20.0]]))
    assert np.allclose(got, [10.0, 25.0, 20.0], atol=2 * f.pixel)
    sk, g = knight_skeleton
    chains, _ = limb_chains(build_skin_model(sk))
    names = [[sk.bone_names[build_skin_model(sk).posing_bones[k]] for k in ch] for ch in chains]
    firsts = {n[0] for n in names}
    assert {"upperarm.l", "upperarm.r", "upperleg.l", "upperleg.r"} <= firsts, names


def test_swapped_limbs_trade_partner_directions(knight_skeleton):
    from gesture3d_addon.core.fitting.search import mirror_chain_pairs, swapped_limbs
    sk, g = knight_skeleton
    model = build_skin_model(sk)
    pairs = mirror_chain_pairs(model, sk)
    firsts = {(sk.bone_names[model.posing_bones[a[0]]], sk.bone_names[model.posing_bones[b[0]]])
              for a, b in pairs}
    assert {tuple(sorted(p)) for p in firsts} >= {("upperarm.l", "upperarm.r"), ("upperleg.l", "upperleg.r")}
    pose = _random_pose(sk, np.random.default_rng(3), 0.4)
    rest = sk.rest_tails - sk.rest_heads
    swapped = swapped_limbs(model, sk, pose, pairs)
    for ch_a, ch_b in pairs:
        for ka, kb in zip(ch_a, ch_b):
            a, b = model.posing_bones[ka], model.posing_bones[kb]
            unit = lambda v: v / np.linalg.norm(v)  # noqa: E731
            assert np.allclose(unit(swapped[a] @ rest[a]), unit(pose[b] @ rest[b]), atol=1e-9)
            assert np.allclose(unit(swapped[b] @ rest[b]), unit(pose[a] @ rest[a]), atol=1e-9)
    back = swapped_limbs(model, sk, swapped, pairs)
    dirs = lambda D: np.einsum("bij,bj->bi", D, rest)  # noqa: E731
    assert np.allclose(dirs(back)[sk.posing], dirs(pose)[sk.posing], atol=1e-9)


def test_energy_checked_limb_search_never_leaves_the_true_pose_worse(knight_skeleton):
    from gesture3d_addon.core.fitting.fit import _Problem, skin_model_for
    from gesture3d_addon.core.fitting.search import DistanceField, search_limbs
    sk, g = knight_skeleton
    scale = 0.005
    truth = _random_pose(sk, np.random.default_rng(5), 0.3)
    t_true = np.zeros(3)
    drawing = render_contour_drawing(sk, truth, t_true, scale)
    opts = FitOptions()
    problem = _Problem(sk, skin_model_for(sk), drawing, scale, opts)

    def energy(d, t):
        return problem.data_energy(problem.evaluate(d, t, visibility=True), 0.03)

    field = DistanceField(drawing)
    d, t = search_limbs(problem, truth, t_true, field, 24, 8, rolls_deg=(-30, 0, 30),
                        energy=energy, beam=4)
    assert energy(d, t) <= energy(truth, t_true) + 1e-12
    # every step keeps the least-energy pose, the current one included: near the truth
    j_true = joint_positions(sk, g, truth, t_true)
    err = np.linalg.norm((joint_positions(sk, g, d, t) - j_true)[:, [0, 2]], axis=1) / scale
    assert err.max() < 0.02 * drawing.diagonal()


def test_fit_finds_a_raised_arm_from_the_bind_pose(knight_skeleton):
    """Global search: the drawing has the right arm raised overhead; the fit starts from
    the bind pose (arm out to the side) and must bring the hand onto it."""
    sk, g = knight_skeleton
    scale = 0.005
    truth = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    raise_ = axis_angle_to_matrix(np.array([0.0, np.radians(100.0), 0.0]))
    ua = sk.index("upperarm.r")
    below = [b for b in range(sk.n_bones) if b == ua or ua in _ancestors(sk, b)]
    truth[below] = raise_
    from gesture3d_addon.core.kinematics import propagate_deltas
    truth = propagate_deltas(sk, truth)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    H = drawing.diagonal()
    start = (np.tile(np.eye(3), (sk.n_bones, 1, 1)), np.zeros(3))
    res = fit_pose_to_drawing(sk, g, drawing, scale, [start])
    j_true = joint_positions(sk, g, truth, np.zeros(3))
    err = np.linalg.norm((res.joints_3d - j_true)[:, [0, 2]], axis=1) / scale / H
    hand = [j for j, n in enumerate(g.names) if n.startswith("hand.r") or n.startswith("wrist.r")]
    assert err[hand].max() < 0.05, dict(zip(g.names, err.round(3)))
    assert np.median(err) < 0.02


def _ancestors(sk, b):
    out = []
    p = sk.parents[b]
    while p >= 0:
        out.append(p)
        p = sk.parents[p]
    return out


def test_fit_never_ends_above_its_start(knight_skeleton):
    """Annealing from a coarse σ may drift from a start that is already right; the fit
    then returns to the start (energy at sigma_eval, with visibility). The last step,
    straightening the wrists, trades up to ``stub_tolerance`` of energy by design
    (tests/test_fitting_hinges.py) and is off here."""
    sk, g = knight_skeleton
    scale = 0.005
    truth = _random_pose(sk, np.random.default_rng(9), 0.35)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    res = fit_pose_to_drawing(sk, g, drawing, scale, [(truth, np.zeros(3))],
                              options={"search": "none", "sigma_start": 0.2, "keep_starts": 1,
                                       "stub_tolerance": -1.0})
    assert res.energy <= res.per_start[0]["energy_initial"] + 1e-12
    j_true = joint_positions(sk, g, truth, np.zeros(3))
    err = np.linalg.norm((res.joints_3d - j_true)[:, [0, 2]], axis=1) / scale / drawing.diagonal()
    assert err.max() < 0.02


def test_depth_flipped_limb_mirrors_the_chain_through_the_picture_plane(knight_skeleton):
    from gesture3d_addon.core.fitting.search import depth_flipped_limb, limb_chains
    sk, g = knight_skeleton
    model = build_skin_model(sk)
    pose = _random_pose(sk, np.random.default_rng(4), 0.5)
    chain = next(ch for ch in limb_chains(model)[0]
                 if sk.bone_names[model.posing_bones[ch[0]]] == "upperarm.l")
    flipped = depth_flipped_limb(model, sk, pose, chain)
    rest = sk.rest_tails - sk.rest_heads
    dirs = lambda D: np.einsum("bij,bj->bi", D, rest)  # noqa: E731
    in_chain = np.zeros(sk.n_bones, bool)
    in_chain[model.posing_bones[chain]] = True
    assert np.allclose(dirs(flipped)[in_chain], dirs(pose)[in_chain] * [1, -1, 1], atol=1e-9)
    others = sk.posing & ~in_chain
    assert np.allclose(dirs(flipped)[others], dirs(pose)[others], atol=1e-12)
    # the 2D picture of the joints hardly changes (child offsets off the bone axis may move)
    j0, j1 = joint_positions(sk, g, pose), joint_positions(sk, g, flipped)
    assert np.abs(j0[:, [0, 2]] - j1[:, [0, 2]]).max() < 0.01 * sk.height, np.abs(j0 - j1).max(axis=0)


@pytest.fixture(scope="module")
def fox_skeleton():
    import bpy
    from conftest import FOX
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sk = skeleton_from_armature(find_armature(import_character(FOX)))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return sk


def test_fox_limb_moves_follow_the_limb_segments_not_the_bone_axes(fox_skeleton):
    """The Fox's bone axes stand ~90° off its legs (a glTF rig has no tails): a depth flip
    mirrors the leg's joints through the picture plane and a left/right swap trades the
    legs' segment directions, both measured on the joints (they used the bone axes before,
    which moved the joints anywhere)."""
    from gesture3d_addon.core.fitting.search import (depth_flipped_limb, limb_chains,
                                                     mirror_chain_pairs, swapped_limbs)
    from gesture3d_addon.core.kinematics import forward_kinematics
    sk = fox_skeleton
    model = build_skin_model(sk)
    seg, axis = sk.rest_segments(), sk.rest_tails - sk.rest_heads
    thigh, shin = sk.index("b_LeftLeg01_015"), sk.index("b_LeftLeg02_016")
    assert np.allclose(seg[thigh], sk.rest_heads[shin] - sk.rest_heads[thigh])
    cos = seg[thigh] @ axis[thigh] / np.linalg.norm(seg[thigh]) / np.linalg.norm(axis[thigh])
    assert abs(cos) < 0.5                           # the bone axis is not the leg
    pose = _random_pose(sk, np.random.default_rng(3), 0.4)
    leg = next(ch for ch in limb_chains(model)[0] if model.posing_bones[ch[0]] == thigh)
    flipped = depth_flipped_limb(model, sk, pose, leg)
    h0, _ = forward_kinematics(sk, pose, np.zeros(3))
    h1, _ = forward_kinematics(sk, flipped, np.zeros(3))
    top = h0[thigh]
    for k in leg[1:]:
        b = model.posing_bones[k]
        assert np.allclose(h1[b] - top, (h0[b] - top) * [1, -1, 1], atol=1e-9), sk.bone_names[b]
    pair = next(p for p in mirror_chain_pairs(model, sk) if model.posing_bones[p[0][0]] == thigh
                or model.posing_bones[p[1][0]] == thigh)
    sw = swapped_limbs(model, sk, pose, [pair])
    h2, _ = forward_kinematics(sk, sw, np.zeros(3))
    a, b = model.posing_bones[pair[0]], model.posing_bones[pair[1]]
    # each leg's knee and ankle offsets from its hip become the partner's
    for i in range(1, len(a)):
        assert np.allclose(h2[a[i]] - h2[a[0]], h0[b[i]] - h0[b[0]], atol=1e-6 * sk.height)
        assert np.allclose(h2[b[i]] - h2[b[0]], h0[a[i]] - h0[a[0]], atol=1e-6 * sk.height)


def test_exchanged_limbs_aim_each_leg_at_the_partners_joints(knight_skeleton):
    from gesture3d_addon.core.fitting.search import exchanged_limbs, mirror_chain_pairs
    from gesture3d_addon.core.kinematics import forward_kinematics
    sk, g = knight_skeleton
    model = build_skin_model(sk)
    pose = _random_pose(sk, np.random.default_rng(8), 0.5)
    pb = model.posing_bones
    legs = next(p for p in mirror_chain_pairs(model, sk)
                if sk.bone_names[pb[p[0][0]]].startswith("upperleg"))
    out = exchanged_limbs(model, sk, pose, [legs])
    seg = sk.rest_segments()
    h0, _ = forward_kinematics(sk, pose, np.zeros(3))
    h1, _ = forward_kinematics(sk, out, np.zeros(3))
    for ch, other in (legs, legs[::-1]):
        for k, o in zip(ch, other):
            b = pb[k]
            goal = h0[pb[o]] + pose[pb[o]] @ seg[pb[o]]        # where the partner bone ends
            end = h1[b] + out[b] @ seg[b]
            u, w = end - h1[b], goal - h1[b]
            # each bone points from its (moved) head straight at the partner's end, its
            # length kept
            assert np.allclose(u / np.linalg.norm(u), w / np.linalg.norm(w), atol=1e-9)
            assert np.linalg.norm(u) == pytest.approx(np.linalg.norm(seg[b]), rel=1e-9)
    others = [b for b in range(sk.n_bones) if sk.posing[b] and
              all(b not in pb[model.subtree[c[0]] > 0] for c in legs)]
    assert np.allclose(out[others], pose[others], atol=1e-12)


def test_limb_crossing_is_zero_on_own_sides_and_positive_when_crossed(knight_skeleton):
    from gesture3d_addon.core.fitting.search import (exchanged_limbs, limb_crossing,
                                                     mirror_chain_pairs)
    sk, g = knight_skeleton
    model = build_skin_model(sk)
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    pose = _random_pose(sk, np.random.default_rng(2), 0.2)
    for pair in mirror_chain_pairs(model, sk):
        assert limb_crossing(model, sk, bind, pair) == 0.0
        assert limb_crossing(model, sk, pose, pair) == 0.0
        # each limb aimed at its partner's joints: every joint past the partner's
        assert limb_crossing(model, sk, exchanged_limbs(model, sk, pose, [pair]), pair) > 0.5


def test_the_basin_hop_uncrosses_legs_that_took_each_others_strokes():
    """CesiumMan seen at 55° yaw with a walking stride (left thigh forward, right back and
    its knee bent); the start has the legs crossed over onto each other's joints
    (:func:`exchanged_limbs`: almost the same silhouette, the hips nearly coincide in the
    picture). With the hop's exchanges (the default) the fit ends with the left foot where
    the truth's left foot is, at a lower energy than without them; without, the feet stay
    swapped (pinned: both outcomes were checked)."""
    import bpy
    from conftest import CESIUM_MAN
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    from gesture3d_addon.core.fitting.search import exchanged_limbs, mirror_chain_pairs, turned_body
    from gesture3d_addon.core.kinematics import forward_kinematics
    from gesture3d_addon.core.skeleton import build_joint_graph
    from test_fitting_hinges import _turned
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sk = skeleton_from_armature(find_armature(import_character(CESIUM_MAN)))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    model = build_skin_model(sk)
    pb = model.posing_bones
    truth = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    truth = _turned(sk, truth, sk.index("leg_joint_L_1"), [np.radians(30), 0.0, 0.0])
    truth = _turned(sk, truth, sk.index("leg_joint_R_1"), [np.radians(-30), 0.0, 0.0])
    truth = _turned(sk, truth, sk.index("leg_joint_R_2"), [np.radians(-40), 0.0, 0.0])
    truth = turned_body(model, sk, truth, [0.0, 0.0, np.radians(55)])
    legs = next(p for p in mirror_chain_pairs(model, sk)
                if sk.bone_names[pb[p[0][0]]].startswith("leg_joint"))
    start = exchanged_limbs(model, sk, truth, [legs])
    scale = 0.003
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    g = build_joint_graph(sk)
    left, right = sk.index("leg_joint_L_3"), sk.index("leg_joint_R_3")
    h_true, _ = forward_kinematics(sk, truth, np.zeros(3))
    feet, energies = {}, {}
    for ex in (10, 0):
        res = fit_pose_to_drawing(sk, g, drawing, scale, [(start, np.zeros(3))],
                                  options={"hop_exchanges": ex})
        h, _ = forward_kinematics(sk, res.deltas, res.root_translation)
        feet[ex] = (np.linalg.norm(h[left] - h_true[left]) / sk.height,
                    np.linalg.norm(h[left] - h_true[right]) / sk.height)
        energies[ex] = res.energy
    assert feet[10][0] < 0.05 < feet[10][1]          # on the truth's left foot
    assert feet[0][1] < feet[0][0]                   # without: nearer the right foot
    assert energies[10] < energies[0]


def test_grafted_limbs_take_the_donor_limb_relative_to_its_parent(knight_skeleton):
    from gesture3d_addon.core.fitting.search import grafted_limbs, limb_chains, subtree_slots
    sk, g = knight_skeleton
    model = build_skin_model(sk)
    pose = _random_pose(sk, np.random.default_rng(5), 0.5)
    donor = _random_pose(sk, np.random.default_rng(6), 0.5)
    chains = limb_chains(model)[0]
    arm = next(ch for ch in chains if sk.bone_names[model.posing_bones[ch[0]]] == "upperarm.r")
    pb = model.posing_bones
    grafted = grafted_limbs(model, sk, pose, donor, [arm])
    limb = set(pb[subtree_slots(model, arm[0])].tolist())
    par = pb[model.parent_slot[arm[0]]]
    for b in np.flatnonzero(sk.posing):
        if b in limb:
            # the limb's rotation relative to its (unchanged) parent is the donor's
            assert np.allclose(grafted[par].T @ grafted[b], donor[par].T @ donor[b], atol=1e-9)
        else:
            assert np.allclose(grafted[b], pose[b], atol=1e-12)
    # every limb at once, and a donor equal to the pose changes nothing
    everything = grafted_limbs(model, sk, pose, donor, chains)
    for ch in chains:
        p = pb[model.parent_slot[ch[0]]]
        for k in subtree_slots(model, ch[0]):
            b = pb[k]
            assert np.allclose(everything[p].T @ everything[b], donor[p].T @ donor[b], atol=1e-9)
    assert np.allclose(grafted_limbs(model, sk, pose, pose, chains)[sk.posing], pose[sk.posing], atol=1e-12)


def test_sphere_front_faces_are_the_half_toward_the_viewer():
    from gesture3d_addon.core.fitting.mesh import facing
    v, t = _uv_sphere(n_seg=16, n_ring=8)     # wound clockwise seen from outside
    sk = _two_bone_skeleton(v, t, np.zeros(len(v)))
    m = build_skin_model(sk)
    a, b, c = (m.vertices[m.triangles[:, i]] for i in range(3))
    assert m.closed.all() and np.all(np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) > 0)
    front, back = facing(m, m.vertices)
    centre_y = m.vertices[m.triangles].mean(axis=1)[:, 1]
    # the view looks along +Y: the faces toward the viewer are those at negative y
    assert front.sum() == back.sum() == len(t) // 2
    assert np.all(centre_y[front] < 0) and np.all(centre_y[back] > 0)
    assert not np.any(front & back)
    assert np.array_equal(contour_edges(m, m.vertices, (front, back)), contour_edges(m, m.vertices))


def test_front_faces_alone_hide_the_same_contour_samples_on_the_knight(knight_skeleton):
    """The fit's z-buffer skips the back faces of closed parts: the nearest surface of a
    closed part faces the viewer, so hidden contour samples stay hidden (checked here with
    every back face skipped, and with the fit's own choice)."""
    from gesture3d_addon.core.fitting.mesh import (contour_samples, facing, occluding_triangles,
                                                   slot_transforms, skin)
    from gesture3d_addon.core.fitting.visibility import OcclusionMap
    sk, _ = knight_skeleton
    m = build_skin_model(sk)
    scale = 0.005
    pose = _random_pose(sk, np.random.default_rng(3), 0.6)
    R, T, _ = slot_transforms(m, sk, pose, np.zeros(3))
    posed = skin(m, R, T)
    p2 = project(posed, scale)
    H = float(np.linalg.norm(p2.max(axis=0) - p2.min(axis=0)))
    pts, _, va, vb, tt, _ = contour_samples(m, posed, scale, 0.005 * H)
    depth = (1 - tt) * posed[va, 1] + tt * posed[vb, 1]
    front, _ = facing(m, posed)
    tol = 0.01 * m.height
    every = OcclusionMap(p2, posed[:, 1], m.triangles, H / 100).visible(pts, depth, tol)
    culled = OcclusionMap(p2, posed[:, 1], m.triangles[front], H / 100).visible(pts, depth, tol)
    assert 0.1 < every.mean() < 0.95                 # the pose hides part of its contour
    assert np.mean(every != culled) < 0.005, np.mean(every != culled)
    drawn = occluding_triangles(m, front)
    assert len(m.triangles[front]) <= len(drawn) < len(m.triangles)
    fit = OcclusionMap(p2, posed[:, 1], drawn, H / 100).visible(pts, depth, tol)
    assert np.mean(every != fit) < 0.005, np.mean(every != fit)


def test_turned_body_turns_every_posing_bone_about_the_root_head(knight_skeleton):
    from gesture3d_addon.core.fitting.search import turned_body
    from gesture3d_addon.core.kinematics import forward_kinematics
    sk, _ = knight_skeleton
    m = build_skin_model(sk)
    pose = _random_pose(sk, np.random.default_rng(8), 0.4)
    yaw = np.array([0.0, 0.0, np.radians(25.0)])
    turned = turned_body(m, sk, pose, yaw)
    G = axis_angle_to_matrix(yaw)
    pb = m.posing_bones
    assert np.allclose(turned[pb], G @ pose[pb], atol=1e-12)
    h0, t0 = forward_kinematics(sk, pose, np.zeros(3))
    h1, t1 = forward_kinematics(sk, turned, np.zeros(3))
    root = pb[0]
    assert np.allclose(h1[root], h0[root], atol=1e-12)
    # every posing bone's tail turns about the root head
    assert np.allclose(t1[pb] - h1[root], (t0[pb] - h0[root]) @ G.T, atol=1e-9)


def test_paired_limb_search_puts_swapped_arms_back_and_never_raises_the_energy(knight_skeleton):
    """Both arms start on each other's directions (a left/right mix-up); searched as a pair
    (each arm's proposals scored with both arms left out of the rest of the body) they come
    back onto their own strokes, and the result's energy is never above the start's. (The
    one-limb search recovers this drawing too; its gain on the benchmark is measured by
    the dev eval, this pins the paired search's own behaviour.)"""
    from gesture3d_addon.core.fitting.fit import _Problem, skin_model_for
    from gesture3d_addon.core.fitting.search import (DistanceField, mirror_chain_pairs,
                                                     search_limb_pairs, swapped_limbs)
    sk, g = knight_skeleton
    scale = 0.005
    model = skin_model_for(sk)
    truth = _random_pose(sk, np.random.default_rng(5), 0.3)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    H = drawing.diagonal()
    problem = _Problem(sk, model, drawing, scale, FitOptions())

    def energy(d, t):
        return problem.data_energy(problem.evaluate(d, t, visibility=True), 0.03)

    pairs = mirror_chain_pairs(model, sk)
    arms = [p for p in pairs if sk.bone_names[model.posing_bones[p[0][0]]].startswith("upperarm")]
    start = swapped_limbs(model, sk, truth, arms)
    field = DistanceField(drawing)
    d, t = search_limb_pairs(problem, start, np.zeros(3), field, arms, energy, n_keep=4,
                             n_dir1=48, n_dir2=14)
    assert energy(d, t) <= energy(start, np.zeros(3)) + 1e-12
    j_true = joint_positions(sk, g, truth, np.zeros(3))
    err = lambda D: np.linalg.norm((joint_positions(sk, g, D, np.zeros(3)) - j_true)[:, [0, 2]],  # noqa: E731
                                   axis=1) / scale / H
    hands = [j for j, n in enumerate(g.names) if n.split(":")[0] in ("wrist.l", "wrist.r", "hand.l", "hand.r")]
    assert err(start)[hands].max() > 0.05               # the swap moved the hands off their strokes
    assert err(d)[hands].max() < 0.03, dict(zip(g.names, err(d).round(3)))


def test_nearest_compatible_is_the_nearest_with_a_compatible_normal_among_six():
    from scipy.spatial import cKDTree
    from gesture3d_addon.core.fitting.fit import nearest_compatible
    rng = np.random.default_rng(2)
    y = rng.random((300, 2))
    x = rng.random((200, 2))
    ang_y, ang_x = rng.uniform(0, np.pi, 300), rng.uniform(0, np.pi, 200)
    yn = np.column_stack([np.cos(ang_y), np.sin(ang_y)])
    xn = np.column_stack([np.cos(ang_x), np.sin(ang_x)])
    got = nearest_compatible(cKDTree(y), x, xn, yn, 0.5)
    for i in range(len(x)):
        order = np.argsort(np.linalg.norm(y - x[i], axis=1))[:6]
        ok = [j for j in order if abs(xn[i] @ yn[j]) >= 0.5]
        assert got[i] == (ok[0] if ok else order[0])
    # a compatible nearest point is taken as it is; one point: always it
    assert np.array_equal(nearest_compatible(cKDTree(y), y, yn, yn, 0.5), np.arange(300))
    assert nearest_compatible(cKDTree(y[:1]), x, xn, yn[:1], 0.99).tolist() == [0] * 200


def test_bind_start_centres_the_skins_outline_not_the_joints():
    """The drawing outlines the skin: a skin-centred bind start on the Mage's own bind
    drawing comes back at the drawn place; the joints-centred one sits a tenth of the
    diagonal too high (the hat stands far above the head bone)."""
    import bpy
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    from gesture3d_addon.core.fitting import bind_starts
    from gesture3d_addon.core.skeleton import build_joint_graph
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sk = skeleton_from_armature(find_armature(import_character(MAGE)))
    g = build_joint_graph(sk)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scale = 0.005
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    drawing = render_contour_drawing(sk, bind, np.zeros(3), scale)
    H = drawing.diagonal()
    (d, t), = bind_starts(sk, g, drawing, scale, [0.0], centre="skin")
    assert np.allclose(d, bind)
    assert np.linalg.norm(t[[0, 2]]) / scale < 0.005 * H, (t, H)
    (d_j, t_j), = bind_starts(sk, g, drawing, scale, [0.0])          # centre="joints"
    assert np.allclose(d_j, bind)
    assert t_j[2] / scale > 0.08 * H, (t_j, H)                        # view +z is up
    with pytest.raises(ValueError):
        bind_starts(sk, g, drawing, scale, [0.0], centre="hips")


def test_bind_start_puts_its_top_on_a_much_shorter_drawings_top(knight_skeleton):
    """``top_when_shorter``: on a Knight drawing cut to 80% of the standing height (a
    crouch is drawn that short) a skin-placed start has its top on the drawing's top,
    still centred across; centred, its top stands a tenth of the height above it. A drawing
    of the full height, or one less short than the ratio, gets the centred start."""
    from conftest import bind_drawing_cut, posed_skin_2d
    from gesture3d_addon.core.fitting import bind_starts
    sk, g = knight_skeleton
    scale = 0.005
    full, short = bind_drawing_cut(sk, scale, 0.8)
    lo, hi = full.bbox()
    s_lo, s_hi = short.bbox()

    def skin_box(start):
        p2 = posed_skin_2d(sk, start[0], start[1], scale)
        return p2.min(axis=0), p2.max(axis=0)

    (top,) = bind_starts(sk, g, short, scale, [0.0], centre="skin", top_when_shorter=0.9)
    (centred,) = bind_starts(sk, g, short, scale, [0.0], centre="skin")
    height = hi[1] - lo[1]
    b_lo, b_hi = skin_box(top)
    assert abs(b_lo[1] - s_lo[1]) < 1e-6 * height
    assert abs((b_lo[0] + b_hi[0]) / 2 - (s_lo[0] + s_hi[0]) / 2) < 1e-6 * height
    c_lo, c_hi = skin_box(centred)
    assert s_lo[1] - c_lo[1] > 0.09 * height                # centred: 10% too high
    assert np.allclose(top[0], centred[0])                  # the same pose, placed lower
    # less short than the ratio, or not short: centred
    (kept,) = bind_starts(sk, g, short, scale, [0.0], centre="skin", top_when_shorter=0.7)
    assert np.array_equal(kept[1], centred[1])
    (whole,) = bind_starts(sk, g, full, scale, [0.0], centre="skin", top_when_shorter=0.9)
    (whole_centred,) = bind_starts(sk, g, full, scale, [0.0], centre="skin")
    assert np.array_equal(whole[1], whole_centred[1])
    with pytest.raises(ValueError):
        bind_starts(sk, g, short, scale, [0.0], top_when_shorter=-1.0)


def test_restarts_keep_the_lowest_energy_fit(knight_skeleton):
    """``restarts``: each list of starts is fitted on its own and the lowest final energy
    wins; the first list wins a tie; the restart on a forked process (``workers=2``) gives
    the same result as one after the other; the restarts run only when the first list's
    energy is not below ``restart_energy``."""
    sk, g = knight_skeleton
    scale = 0.005
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    truth = _random_pose(sk, np.random.default_rng(3), 0.15)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    from gesture3d_addon.core.kinematics import propagate_deltas
    side = propagate_deltas(sk, np.tile(axis_angle_to_matrix(np.array([0.0, 0.0, np.pi / 2])),
                                        (sk.n_bones, 1, 1)))
    # the undrawn-limb step and the cross grafts after the choice are tested on their own
    opts = {"search": "none", "coarse_iterations": 4, "iterations": 8, "stub_tolerance": -1,
            "undrawn_support": -1, "restart_energy": 0.0, "cross_grafts": False}
    far = fit_pose_to_drawing(sk, g, drawing, scale, [(side, np.zeros(3))], options=opts)
    near = fit_pose_to_drawing(sk, g, drawing, scale, [(bind, np.zeros(3))], options=opts)
    assert near.energy < far.energy
    both = fit_pose_to_drawing(sk, g, drawing, scale, [(side, np.zeros(3))], options=opts,
                               restarts=[[(bind, np.zeros(3))]], workers=2)
    in_turn = fit_pose_to_drawing(sk, g, drawing, scale, [(side, np.zeros(3))], options=opts,
                                 restarts=[[(bind, np.zeros(3))]], workers=1)
    assert np.array_equal(both.deltas, in_turn.deltas)
    assert both.group_energies == in_turn.group_energies
    assert both.per_start == in_turn.per_start
    assert both.group == 1
    assert both.group_energies == [far.energy, near.energy]
    assert both.energy == near.energy and np.array_equal(both.deltas, near.deltas)
    # one after the other: the two lists' summed times fit inside the call's wall time
    assert 0 < in_turn.timings["total"] <= in_turn.timings["wall"]
    tie = fit_pose_to_drawing(sk, g, drawing, scale, [(bind, np.zeros(3))], options=opts,
                              restarts=[[(bind, np.zeros(3))]])
    assert tie.group == 0 and tie.energy == near.energy
    # the first fit below restart_energy: no restart; at it: the restart runs and wins
    for limit, runs in ((far.energy * (1 + 1e-9), 1), (far.energy, 2)):
        r = fit_pose_to_drawing(sk, g, drawing, scale, [(side, np.zeros(3))],
                                options={**opts, "restart_energy": limit},
                                restarts=[[(bind, np.zeros(3))]])
        assert len(r.group_energies) == runs and r.group == runs - 1
        assert r.energy == (far.energy if runs == 1 else near.energy)


def test_fit_ahead_gives_the_results_of_the_plain_call(knight_skeleton):
    """``FitAhead``: the bind starts' limb search and the restart done ahead (on a forked
    child where there is fork) give the plain call's fit bit for bit; an ahead started
    for another drawing or other options is refused."""
    from gesture3d_addon.core.fitting import FitAhead
    from gesture3d_addon.core.fitting.fit import _Problem
    sk, g = knight_skeleton
    scale = 0.005
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    truth = _random_pose(sk, np.random.default_rng(5), 0.15)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    opts = {"search_dirs": (8, 4), "search_rolls_deg": (0,), "coarse_iterations": 3,
            "iterations": 6, "keep_starts": 1, "hop_rounds": 1, "hop_pair_search": 0,
            "undrawn_support": -1}
    turned = propagate_deltas_of(sk, axis_angle_to_matrix(np.array([0.0, 0.0, 0.4])))
    starts = [(truth, np.zeros(3)), (bind, np.zeros(3))]
    restarts = [[(turned, np.zeros(3))]]
    plain = fit_pose_to_drawing(sk, g, drawing, scale, starts, options=opts, restarts=restarts,
                                workers=1)
    with FitAhead(sk, g, drawing, scale, restarts, search_first=starts[1:], options=opts,
                  workers=2) as ahead:
        keys = [_Problem.pose_key(d, t) for d, t in starts]
        assert ahead.searched(keys[0]) is None and len(ahead.searched(keys[1])) == 2
        early = fit_pose_to_drawing(sk, g, drawing, scale, starts, options=opts,
                                    restarts=restarts, ahead=ahead)
    assert np.array_equal(early.deltas, plain.deltas)
    assert early.group_energies == plain.group_energies and early.per_start == plain.per_start
    with FitAhead(sk, g, drawing, scale, restarts, options=opts, workers=1) as ahead:
        with pytest.raises(ValueError, match="another"):
            fit_pose_to_drawing(sk, g, drawing, scale, starts, options={**opts, "iterations": 7},
                                restarts=restarts, ahead=ahead)


def propagate_deltas_of(sk, rotation):
    """Every bone's delta ``rotation (3, 3)``, propagated down the skeleton."""
    from gesture3d_addon.core.kinematics import propagate_deltas
    return propagate_deltas(sk, np.tile(rotation, (sk.n_bones, 1, 1)))
