"""The fit's last moves: a limb bent as its left/right partner, mirrored
(search.mirrored_limb_copies, fit._mirror_copy_fit), and the winning list's fit taking
limbs over from the other lists' fits (fit._cross_grafted)."""
import numpy as np

from conftest import bones_below, bones_error, posed_from_bind, search_energy_problem
from gesture3d_addon.core.fitting import FitOptions, fit as F
from gesture3d_addon.core.fitting.mesh import render_contour_drawing
from gesture3d_addon.core.fitting.search import mid_plane_normal, mirror_chain_pairs, mirrored_limb_copies
from gesture3d_addon.core.kinematics import forward_kinematics, joint_positions


def _arms(left_turn_deg, left_bend_deg):
    """Both arms forward with bent elbows: the right one turned 60 deg and bent 40 deg,
    the left one as given (the ``posed_from_bind`` turns)."""
    return {"upperarm.r": [0.0, 0.0, np.radians(-60.0)], "lowerarm.r": [np.radians(40.0), 0.0, 0.0],
            "upperarm.l": [0.0, 0.0, np.radians(left_turn_deg)],
            "lowerarm.l": [np.radians(left_bend_deg), 0.0, 0.0]}


def _drawn(sk, turns, scale):
    """``(deltas, drawing)``: the ``posed_from_bind`` pose and its rendered contours."""
    truth = posed_from_bind(sk, turns)
    return truth, render_contour_drawing(sk, truth, np.zeros(3), scale)


def _pair_index(model, sk, pairs, first_bone):
    b = sk.index(first_bone)
    return next(i for i, (a, _) in enumerate(pairs) if model.posing_bones[a[0]] == b)


def test_mirrored_copy_puts_the_limb_where_its_partner_is_mirrored(knight_rig):
    sk, g, model = knight_rig
    # the right arm raised forward and bent at the elbow; the left arm down by the side
    d = posed_from_bind(sk, {"upperarm.r": [0.0, 0.0, np.radians(-60.0)],
                    "lowerarm.r": [np.radians(40.0), 0.0, 0.0],
                    "upperarm.l": [0.0, np.radians(70.0), 0.0]})
    pairs = mirror_chain_pairs(model, sk)
    copies = mirrored_limb_copies(model, sk, d, pairs)
    assert len(copies) == 2 * len(pairs)
    i = _pair_index(model, sk, pairs, "upperarm.l")
    src, dst = pairs[i]                       # left -> right first, then right -> left
    left_from_right = copies[2 * i + 1]
    heads, tails = forward_kinematics(sk, left_from_right, np.zeros(3))
    h0, t0 = forward_kinematics(sk, d, np.zeros(3))
    flip = np.array([-1.0, 1.0, 1.0])        # the Knight's mid-plane is x = 0 in its rest pose
    for k_left, k_right in zip(src, dst):
        bl, br = model.posing_bones[k_left], model.posing_bones[k_right]
        np.testing.assert_allclose(heads[bl], h0[br] * flip, atol=1e-9)
        np.testing.assert_allclose(tails[bl], t0[br] * flip, atol=1e-9)
    # the partner and every bone outside the copied limb keep their rotations
    left = set(bones_below(sk, "upperarm.l"))
    others = [b for b in range(sk.n_bones) if b not in left]
    np.testing.assert_allclose(left_from_right[others], d[others], atol=1e-12)


def test_the_mid_plane_is_the_rest_poses_left_right_plane(knight_rig):
    """Every pair's offset counts the same way: a pair lists its lower bone index first,
    the left arm of the Knight but its right leg, and the Fox's right foreleg but its left
    hind leg (their offsets cancel when summed as listed)."""
    import bpy
    from conftest import FOX
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    from gesture3d_addon.core.fitting import build_skin_model
    sk, g, model = knight_rig
    n = mid_plane_normal(model, sk, mirror_chain_pairs(model, sk))
    np.testing.assert_allclose(np.abs(n), [1.0, 0.0, 0.0], atol=1e-6)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    fox = skeleton_from_armature(find_armature(import_character(FOX)))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    fox_model = build_skin_model(fox)
    pairs = mirror_chain_pairs(fox_model, fox)
    assert len(pairs) == 2
    n = mid_plane_normal(fox_model, fox, pairs)
    np.testing.assert_allclose(np.abs(n), [1.0, 0.0, 0.0], atol=1e-3)


def test_mirror_copy_fit_brings_a_wrong_limb_to_its_mirrored_partner(knight_rig):
    """A near-symmetric drawing (both arms forward, both elbows bent); the pose has the
    left arm swung back. The copy of the right arm, mirrored, refitted, lands on the
    left arm's strokes and lowers the energy; at the true pose nothing is taken."""
    sk, g, model = knight_rig
    scale = 0.005
    arms = _arms(left_turn_deg=55.0, left_bend_deg=45.0)
    truth, drawing = _drawn(sk, arms, scale)
    start = posed_from_bind(sk, dict(arms, **{"upperarm.l": [0.0, 0.0, np.radians(-80.0)]}))  # swung back
    opts = FitOptions(mirror_copies=2)
    prob, energy = search_energy_problem(sk, model, drawing, scale, opts)
    t = np.zeros(3)
    pairs = mirror_chain_pairs(model, sk)
    e_start = prob.energy_at(start, t)
    run = F._mirror_copy_fit(prob, start, t, e_start, pairs, energy, opts)
    assert run is not None and run.eval_energy() < e_start
    H = drawing.diagonal()
    left = bones_below(sk, "upperarm.l")

    def left_error(d, tt):
        return bones_error(sk, left, d, tt, truth, t, scale * H)

    # 0.41 H -> 0.024 H here (the two arms' turns differ by 5 deg, the refit takes the drawn one)
    assert left_error(start, t) > 0.3 and left_error(run.d, run.t) < 0.04, \
        (left_error(start, t), left_error(run.d, run.t))
    # at the true pose there is nothing to gain: no copy is taken, or (the truth is not
    # exactly the energy's minimum: numpy 1.24 / scipy 1.15, Blender 4.2's, end 0.015% lower)
    # one that leaves both arms where they are
    e_truth = prob.energy_at(truth, t)
    at_truth = F._mirror_copy_fit(prob, truth, t, e_truth, pairs, energy, opts)
    right = bones_below(sk, "upperarm.r")
    assert at_truth is None or (
        at_truth.eval_energy() > (1 - 1e-3) * e_truth
        and left_error(at_truth.d, at_truth.t) < 1e-3
        and bones_error(sk, right, at_truth.d, at_truth.t, truth, t, scale * H) < 1e-3)


def test_cross_grafts_take_the_limb_another_list_got_right(knight_rig):
    """Two lists of starts ended in different basins: the winner has the left arm swung
    back, the other list's fit the right arm. The winner takes the other's left arm and
    ends lower, with both arms on their strokes; a donor that is no better changes nothing."""
    sk, g, model = knight_rig
    scale = 0.005
    arms = _arms(left_turn_deg=30.0, left_bend_deg=70.0)
    truth, drawing = _drawn(sk, arms, scale)
    winner = posed_from_bind(sk, dict(arms, **{"upperarm.l": [0.0, 0.0, np.radians(-80.0)]}))
    # the other fit: its right arm swung back, its left arm near the drawn one (6 deg off)
    other = posed_from_bind(sk, dict(arms, **{"upperarm.r": [0.0, 0.0, np.radians(80.0)],
                                     "upperarm.l": [0.0, 0.0, np.radians(36.0)]}))
    opts = FitOptions(cross_grafts=True)
    prob = F._Problem(sk, model, drawing, scale, opts)
    t = np.zeros(3)
    e_winner = prob.energy_at(winner, t)
    best = F.FitResult(winner.copy(), t.copy(), np.zeros((1, 3)), e_winner)
    F._cross_grafted(prob, g, best, [other])
    assert best.energy < e_winner and best.energy == prob.energy_at(best.deltas, best.root_translation)
    H = drawing.diagonal()
    arm_bones = bones_below(sk, "upperarm.l") + bones_below(sk, "upperarm.r")

    def arm_error(d, tt):
        return bones_error(sk, arm_bones, d, tt, truth, t, scale * H)

    # 0.41 H -> 0.021 H here
    assert arm_error(winner, t) > 0.3 and arm_error(best.deltas, best.root_translation) < 0.04
    np.testing.assert_allclose(best.joints_3d, joint_positions(sk, g, best.deltas, best.root_translation))
    # a donor no better than the winner anywhere: the winner stays exactly as it is
    same = F.FitResult(truth.copy(), t.copy(), np.zeros((1, 3)), prob.energy_at(truth, t))
    F._cross_grafted(prob, g, same, [winner])
    assert np.array_equal(same.deltas, truth)
