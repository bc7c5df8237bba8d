"""Hinge sense (core/fitting/hinges.py): knees and elbows fold the way the rig's rest
pre-bend says, measured without the upper bone's twist."""
import numpy as np
import pytest

from conftest import KNIGHT
from gesture3d_addon.core.fitting import build_skin_model
from gesture3d_addon.core.fitting.hinges import hinge_pairs, hinge_violation, signed_bends
from gesture3d_addon.core.kinematics import propagate_deltas
from gesture3d_addon.core.rotations import axis_angle_to_matrix


@pytest.fixture(scope="module")
def knight():
    import bpy
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sk = skeleton_from_armature(find_armature(import_character(KNIGHT)))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return sk, build_skin_model(sk)


def _subtree(sk, b):
    out = [b]
    for c in range(sk.n_bones):
        p = sk.parents[c]
        while p >= 0 and p not in out:
            p = sk.parents[p]
        if p >= 0 and c not in out:
            out.append(c)
    return out


def _turned(sk, deltas, bone, rotvec):
    """``deltas`` with ``bone``'s subtree turned by the world rotation vector (radians)."""
    G = axis_angle_to_matrix(np.asarray(rotvec, float))
    new = deltas.copy()
    for b in _subtree(sk, bone):
        new[b] = G @ deltas[b]
    return propagate_deltas(sk, new)


def _pair(sk, pairs, lower):
    return int(np.flatnonzero(pairs.lower == sk.index(lower))[0])


def _right_knee(knight):
    """``(sk, model, pairs, i, bind)``: the Knight, its hinges, the right knee's index among
    them and the bind pose's deltas."""
    sk, model = knight
    pairs = hinge_pairs(model, sk)
    return sk, model, pairs, _pair(sk, pairs, "lowerleg.r"), np.tile(np.eye(3), (sk.n_bones, 1, 1))


def test_hinges_are_the_paired_limb_joints_bent_in_the_rest_pose(knight):
    sk, model = knight
    pairs = hinge_pairs(model, sk)
    names = {(sk.bone_names[a], sk.bone_names[b]) for a, b in zip(pairs.upper, pairs.lower)}
    for side in ("l", "r"):
        assert (f"upperleg.{side}", f"lowerleg.{side}") in names        # knee
        assert (f"upperarm.{side}", f"lowerarm.{side}") in names        # elbow
    # every hinge has its mirror partner; nothing of the torso or the head
    for a, b in zip(pairs.upper, pairs.lower):
        assert (sk.mirror[a], sk.mirror[b]) in set(zip(pairs.upper.tolist(), pairs.lower.tolist()))
        assert not any(k in sk.bone_names[b] for k in ("spine", "chest", "head", "neck"))
    # rest axes are unit and perpendicular to both rest directions
    assert np.allclose(np.linalg.norm(pairs.rest_axis, axis=1), 1.0)
    assert np.abs((pairs.rest_axis * pairs.rest_upper).sum(axis=1)).max() < 1e-9
    assert np.abs((pairs.rest_axis * pairs.rest_lower).sum(axis=1)).max() < 1e-9


def test_the_bind_pose_bends_every_hinge_the_rest_way(knight):
    sk, model = knight
    pairs = hinge_pairs(model, sk)
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    rest_angle = np.arccos(np.clip((pairs.rest_upper * pairs.rest_lower).sum(axis=1), -1, 1))
    assert np.allclose(signed_bends(bind, pairs), rest_angle, atol=1e-9)
    assert hinge_violation(bind, pairs) == 0.0


def test_a_knee_folded_backwards_is_a_violation_of_its_angle(knight):
    sk, model, pairs, i, bind = _right_knee(knight)
    rest_angle = signed_bends(bind, pairs)[i]
    axis = pairs.rest_axis[i]
    # bent further the rest way: a larger positive bend, no violation
    deeper = _turned(sk, bind, sk.index("lowerleg.r"), axis * np.radians(50))
    assert signed_bends(deeper, pairs)[i] == pytest.approx(rest_angle + np.radians(50), abs=1e-9)
    assert hinge_violation(deeper, pairs) == 0.0
    # folded 40 degrees the other way
    back = _turned(sk, bind, sk.index("lowerleg.r"), -axis * (rest_angle + np.radians(40)))
    assert signed_bends(back, pairs)[i] == pytest.approx(-np.radians(40), abs=1e-9)
    assert hinge_violation(back, pairs) == pytest.approx(np.radians(40), abs=1e-9)


def test_swinging_or_slightly_twisting_the_thigh_keeps_the_knee_sense(knight):
    sk, model, pairs, i, bind = _right_knee(knight)
    knee = _turned(sk, bind, sk.index("lowerleg.r"), pairs.rest_axis[i] * np.radians(60))
    bend = signed_bends(knee, pairs)[i]
    thigh = sk.index("upperleg.r")
    # the whole leg raised forward (a swing of the thigh, the shin following)
    raised = _turned(sk, knee, thigh, [np.radians(70), 0.0, 0.0])
    assert signed_bends(raised, pairs)[i] == pytest.approx(bend, abs=1e-6)
    # the thigh twisted about its own axis: 40 degrees keeps the sense, 180 turns it backwards
    up = pairs.rest_upper[i]
    assert signed_bends(_turned(sk, knee, thigh, up * np.radians(40)), pairs)[i] > 0
    assert signed_bends(_turned(sk, knee, thigh, up * np.pi), pairs)[i] < 0


def test_hinge_flips_unfold_a_backward_knee_without_moving_it_in_2d(knight):
    from gesture3d_addon.core.fitting.hinges import folded_hinges, hinge_flips
    from gesture3d_addon.core.kinematics import forward_kinematics
    sk, model, pairs, i, bind = _right_knee(knight)
    back = _turned(sk, bind, sk.index("lowerleg.r"), -pairs.rest_axis[i] * np.radians(70))
    assert list(folded_hinges(back, pairs)) == [i]
    flips = hinge_flips(model, sk, back, pairs, i)
    assert len(flips) == 4
    heads0, _ = forward_kinematics(sk, back, np.zeros(3))
    unfolded = 0
    for f in flips:
        heads, _ = forward_kinematics(sk, f, np.zeros(3))
        # the picture (x, z) of every joint stays within 1% of the character's height
        assert np.abs((heads - heads0)[:, [0, 2]]).max() < 0.01 * sk.height
        unfolded += signed_bends(f, pairs)[i] > 0
    assert unfolded >= 1


def test_the_fit_unfolds_a_knee_its_start_folds_backwards(knight):
    """The drawing has the right thigh turned toward the viewer and the knee bent 100° the
    rest way (the shin far in depth); the start is the same pose with the shin mirrored through the picture plane (the
    knee folded backwards: nearly the same silhouette). The fit ends with the knee bent
    the rest way and the leg on the drawing. (On a clean synthetic render the occlusions
    alone also tell the two apart; on the benchmark's drawings they often do not — the
    hinge term took the fits' backward folds from 14 to 2 on the clean cases.)"""
    from gesture3d_addon.core.fitting import fit_pose_to_drawing
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    from gesture3d_addon.core.fitting.search import depth_flipped_limb
    from gesture3d_addon.core.kinematics import forward_kinematics
    from gesture3d_addon.core.skeleton import build_joint_graph
    sk, model, pairs, i, bind = _right_knee(knight)
    thigh, shin = sk.index("upperleg.r"), sk.index("lowerleg.r")
    truth = _turned(sk, bind, thigh, [np.radians(-20), 0.0, 0.0])       # thigh toward the viewer
    truth = _turned(sk, truth, shin, pairs.rest_axis[i] * np.radians(90))  # shin back, far in depth
    assert signed_bends(truth, pairs)[i] > np.radians(80)
    slot = {int(b): k for k, b in enumerate(model.posing_bones)}
    start = depth_flipped_limb(model, sk, truth, [slot[shin], slot[sk.index("foot.r")],
                                                  slot[sk.index("toes.r")]])
    assert signed_bends(start, pairs)[i] < 0
    scale = 0.005
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    res = fit_pose_to_drawing(sk, build_joint_graph(sk), drawing, scale, [(start, np.zeros(3))])
    assert signed_bends(res.deltas, pairs)[i] > 0
    h_true, _ = forward_kinematics(sk, truth, np.zeros(3))
    h_fit, _ = forward_kinematics(sk, res.deltas, res.root_translation)
    foot = sk.index("foot.r")
    err2d = np.linalg.norm((h_fit[foot] - h_true[foot])[[0, 2]]) / scale
    assert err2d < 0.05 * drawing.diagonal()


def test_the_fit_energy_charges_a_backward_fold_and_nothing_else(knight):
    from gesture3d_addon.core.fitting import FitOptions
    from gesture3d_addon.core.fitting.fit import _Problem, _Run
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    from gesture3d_addon.core.fitting.search import depth_flipped_limb
    sk, model, pairs, i, bind = _right_knee(knight)
    truth = _turned(sk, bind, sk.index("lowerleg.r"), pairs.rest_axis[i] * np.radians(90))
    slot = {int(b): k for k, b in enumerate(model.posing_bones)}
    folded = depth_flipped_limb(model, sk, truth, [slot[sk.index("lowerleg.r")]])
    assert hinge_violation(folded, pairs) > 0.5
    scale = 0.005
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    opts = FitOptions()
    problem = _Problem(sk, model, drawing, scale, opts)
    for pose, violation in ((truth, 0.0), (folded, hinge_violation(folded, pairs))):
        run = _Run(problem, pose, np.zeros(3))
        data = problem.data_energy(problem.evaluate(pose, np.zeros(3)), opts.sigma_eval)
        assert run.eval_energy() == pytest.approx(data + opts.hinge_weight * violation, abs=1e-12)


def test_swung_vectors_match_the_smallest_rotation_including_opposite_directions():
    from gesture3d_addon.core.fitting.hinges import _swung
    from gesture3d_addon.core.rotations import rotation_between
    rng = np.random.default_rng(4)
    a = rng.normal(size=(50, 3))
    b = rng.normal(size=(50, 3))
    b[:5] = -a[:5] * 2.0                  # opposite: a half turn about a perpendicular
    b[5:8] = a[5:8] * 3.0                 # the same direction: unchanged
    a[8] = [1.0, 0.0, 0.0]
    b[8] = [-1.0, 0.0, 0.0]               # along x: the perpendicular comes from y
    v = rng.normal(size=(50, 3))
    want = np.array([rotation_between(a[i], b[i]) @ v[i] for i in range(50)])
    assert np.allclose(_swung(a, b, v), want, atol=1e-12)


def test_the_knights_stubs_are_its_wrists_and_hands(knight):
    from gesture3d_addon.core.fitting.hinges import stub_slots
    sk, model = knight
    names = [sk.bone_names[model.posing_bones[k]] for k in stub_slots(model, sk)]
    assert sorted(names) == ["hand.l", "hand.r", "wrist.l", "wrist.r"]
    # parents first: a wrist before its hand
    assert names.index("wrist.l") < names.index("hand.l")


def _stub_pose(sk, model, wrist_turn_deg):
    """A pose with the left arm raised sideways and bent, the left wrist turned
    ``wrist_turn_deg`` about the view axis on top (world-frame deltas; negative turns
    bend it the rest way, so the hinge term does not enter)."""
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    pose = _turned(sk, bind, sk.index("upperarm.l"), [0.0, np.radians(50), 0.0])
    pose = _turned(sk, pose, sk.index("lowerarm.l"), [0.0, np.radians(30), 0.0])
    return _turned(sk, pose, sk.index("wrist.l"), [0.0, np.radians(wrist_turn_deg), 0.0])


def test_straightened_stubs_turn_with_the_forearm_and_leave_the_rest(knight):
    from gesture3d_addon.core.fitting.hinges import straightened_stubs, stub_slots
    from gesture3d_addon.core.kinematics import forward_kinematics
    sk, model = knight
    pose = _stub_pose(sk, model, -100.0)
    wrist, hand, fore = sk.index("wrist.l"), sk.index("hand.l"), sk.index("lowerarm.l")
    left = [k for k in stub_slots(model, sk) if sk.bone_names[model.posing_bones[k]].endswith(".l")]
    out = straightened_stubs(model, sk, pose, left)
    assert np.allclose(out[wrist], out[fore], atol=1e-12)
    assert np.allclose(out[hand], out[fore], atol=1e-12)
    assert not np.allclose(pose[wrist], pose[fore], atol=1e-3)
    changed = {wrist, hand} | {b for b in range(sk.n_bones) if not sk.posing[b] and
                               sk.parents[b] in (wrist, hand)}
    for b in range(sk.n_bones):
        if b not in changed:
            assert np.allclose(out[b], pose[b], atol=1e-12), sk.bone_names[b]
    h0, _ = forward_kinematics(sk, pose, np.zeros(3))
    h1, t1 = forward_kinematics(sk, out, np.zeros(3))
    assert np.allclose(h1[wrist], h0[wrist], atol=1e-9)      # the wrist joint stays put
    # the hand now points along the forearm's rest-relative direction
    h_bind, t_bind = forward_kinematics(sk, np.tile(np.eye(3), (sk.n_bones, 1, 1)), np.zeros(3))
    rest_rel = out[fore] @ (t_bind[wrist] - h_bind[wrist])
    assert np.allclose(t1[wrist] - h1[wrist], rest_rel, atol=1e-9)


@pytest.mark.parametrize("drawn_turn_deg, start_turn_deg, tolerance, straightened", [
    (0.0, -100.0, 0.01, True),    # drawn straight, fitted turned: back to the rest bend
    (-100.0, -100.0, 0.0, False),  # drawn turned: straightening raises the energy, refused
    (0.0, -100.0, -1.0, False),   # the step switched off
])
def test_the_fit_straightens_a_stub_only_when_the_drawing_agrees(knight, drawn_turn_deg,
                                                                  start_turn_deg, tolerance,
                                                                  straightened):
    from gesture3d_addon.core.fitting import FitOptions
    from gesture3d_addon.core.fitting.fit import _Problem, _straighten_stubs
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    sk, model = knight
    scale = 0.005
    drawing = render_contour_drawing(sk, _stub_pose(sk, model, drawn_turn_deg), np.zeros(3), scale)
    opts = FitOptions(stub_tolerance=tolerance)
    problem = _Problem(sk, model, drawing, scale, opts)
    start = _stub_pose(sk, model, start_turn_deg)
    ev = problem.evaluate(start, np.zeros(3))
    e_start = problem.data_energy(ev, opts.sigma_eval) + problem.hinge_energy(start)
    out, _, e_out = _straighten_stubs(problem, start, np.zeros(3), e_start)
    wrist, fore = sk.index("wrist.l"), sk.index("lowerarm.l")
    assert np.allclose(out[wrist], out[fore], atol=1e-9) == straightened
    if straightened:
        assert e_out < e_start                  # the drawing is of the straight wrist
    else:
        # (the right arm's stubs are straight already: straightening them is a no-op)
        assert np.allclose(out, start, atol=1e-12) and e_out == pytest.approx(e_start, abs=1e-12)


def test_a_bent_stub_is_straightened_with_its_limb_refitted_when_the_drawing_agrees(knight):
    """The drawing has the left arm raised 50° with the wrist straight; the start has the
    arm 10° lower and the wrist turned 60° up toward the drawn hand. Straightening the
    wrist where it is raises the energy (0.045 -> 0.052: refused at tolerance 0), but
    straightened with the arm's other bones refitted (the rest of the pose held) the pose
    ends on the drawing (0.028, the upper arm within 1.3°): the step takes that, with the
    wrist straight and the root where it was."""
    from gesture3d_addon.core.fitting import FitOptions
    from gesture3d_addon.core.fitting.fit import _Problem, _straighten_stubs
    from gesture3d_addon.core.fitting.hinges import straightened_stubs, stub_slots
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    sk, model = knight
    scale = 0.005
    drawing = render_contour_drawing(sk, _stub_pose(sk, model, 0.0), np.zeros(3), scale)
    problem = _Problem(sk, model, drawing, scale, FitOptions(stub_tolerance=0.0))
    upper, wrist, fore = sk.index("upperarm.l"), sk.index("wrist.l"), sk.index("lowerarm.l")
    start = _turned(sk, _stub_pose(sk, model, 60.0), upper, [0.0, np.radians(-10), 0.0])
    e_start = problem.energy_at(start, np.zeros(3))
    left = [k for k in stub_slots(model, sk) if sk.bone_names[model.posing_bones[k]].endswith(".l")]
    assert problem.energy_at(straightened_stubs(model, sk, start, left), np.zeros(3)) > e_start
    out, t, e_out = _straighten_stubs(problem, start, np.zeros(3), e_start)
    assert e_out < e_start
    assert np.array_equal(t, np.zeros(3))                          # the root is held
    assert np.allclose(out[wrist], out[fore], atol=1e-9)            # the wrist is straight
    truth = _stub_pose(sk, model, 0.0)
    arm_off = lambda d: np.degrees(np.arccos(np.clip((np.trace(d[upper].T @ truth[upper]) - 1) / 2, -1, 1)))
    assert arm_off(start) == pytest.approx(10.0, abs=0.1)
    assert arm_off(out) < 2.0                                       # the arm went back too


@pytest.mark.parametrize("bone_flips", [True, False])
def test_the_basin_hop_flips_an_upper_arm_in_depth_without_a_folded_elbow(knight, bone_flips):
    """The drawing has the left upper arm swung 40° toward the viewer and the elbow bent 45°
    the rest way; the start has the upper arm alone mirrored through the picture plane (the
    elbow behind the shoulder, bent 125° the rest way: no fold for the hinge flips to see).
    With ``hop_limb_bone_flips`` (the default) the hop offers the elbow's four depth flips
    anyway and the fit ends with the upper arm toward the viewer; without them it keeps the
    start's depth (pinned: both outcomes were checked; energies 0.014 and 0.017)."""
    from gesture3d_addon.core.fitting import fit_pose_to_drawing
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    from gesture3d_addon.core.fitting.search import depth_flipped_limb
    from gesture3d_addon.core.kinematics import forward_kinematics
    from gesture3d_addon.core.skeleton import build_joint_graph
    sk, model = knight
    pairs = hinge_pairs(model, sk)
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    upper, lower = sk.index("upperarm.l"), sk.index("lowerarm.l")
    i = _pair(sk, pairs, "lowerarm.l")
    truth = _turned(sk, bind, upper, [0.0, 0.0, np.radians(-40)])
    truth = _turned(sk, truth, lower, pairs.rest_axis[i] * np.radians(45))
    slot = {int(b): k for k, b in enumerate(model.posing_bones)}
    start = depth_flipped_limb(model, sk, truth, [slot[upper]])
    assert signed_bends(start, pairs)[i] > np.radians(90)          # bent the rest way
    h0, t0 = forward_kinematics(sk, truth, np.zeros(3))
    assert (t0[upper] - h0[upper])[1] < -0.1                         # toward the viewer
    scale = 0.005
    drawing = render_contour_drawing(sk, truth, np.zeros(3), scale)
    res = fit_pose_to_drawing(sk, build_joint_graph(sk), drawing, scale, [(start, np.zeros(3))],
                              options={"hop_limb_bone_flips": bone_flips})
    h, t = forward_kinematics(sk, res.deltas, res.root_translation)
    toward_viewer = (t[upper] - h[upper])[1] < 0
    assert toward_viewer == bone_flips


def test_perpendicular_is_a_unit_vector_across_a_and_takes_the_second_axis_along_the_first():
    from gesture3d_addon.core.rotations import perpendicular
    rng = np.random.default_rng(5)
    for a in list(rng.normal(size=(20, 3))) + [np.array([2.0, 0.0, 0.0]), np.array([0.0, 0.0, -3.0])]:
        for first, then in (((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))):
            p = perpendicular(a, first, then)
            assert np.isclose(np.linalg.norm(p), 1.0) and abs(p @ a) < 1e-12 * np.linalg.norm(a)
    # along the first axis, the cross product with the second is taken
    np.testing.assert_allclose(perpendicular(np.array([2.0, 0.0, 0.0])), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(perpendicular(np.array([0.0, 0.0, 3.0]), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
                               [0.0, 1.0, 0.0])
    # elsewhere the first: a x first, normalised
    np.testing.assert_allclose(perpendicular(np.array([0.0, 2.0, 0.0])), [0.0, 0.0, -1.0])
