"""The limb search's coverage radius (search._coverage_grid, FitOptions.search_coverage) and
the move that refits the search's proposals at another radius (search.limb_proposals,
fit._coverage_move_fit)."""
import numpy as np

from conftest import bones_below, bones_error, posed_from_bind, search_energy_problem
from gesture3d_addon.core.fitting import FitOptions, fit as F
from gesture3d_addon.core.fitting.mesh import render_contour_drawing
from gesture3d_addon.core.fitting.penetration import posed_heads
from gesture3d_addon.core.fitting.search import (DistanceField, _coverage_grid, limb_chains,
                                                 limb_proposals)

SCALE = 0.005


def _right_arm_forward():
    """The right arm swung 50 deg toward the viewer, the elbow bent 80 deg (the hand in
    front of the chest), and the same pose with that arm swung back behind the body."""
    forward = {"upperarm.r": [0.0, 0.0, np.radians(-50.0)], "lowerarm.r": [np.radians(80.0), 0.0, 0.0]}
    back = {"upperarm.r": [0.0, 0.0, np.radians(-80.0)]}
    return forward, back


def test_the_coverage_radius_sets_the_cells_and_what_a_miss_costs(knight_rig):
    sk, g, model = knight_rig
    truth = posed_from_bind(sk, _right_arm_forward()[0])
    drawing = render_contour_drawing(sk, truth, np.zeros(3), SCALE)
    prob = F._Problem(sk, model, drawing, SCALE, FitOptions())
    tau = 0.05 * prob.H
    q, w, lo, cell, shape = _coverage_grid(prob, tau)
    q3, w3, lo3, cell3, shape3 = _coverage_grid(prob, tau, tau / 3)
    assert cell == tau / 2 and np.isclose(cell3, tau / 6)
    np.testing.assert_allclose(w3, 3 * w)            # a sample weighs its length in radii
    np.testing.assert_array_equal(lo, lo3)
    assert shape3[0] > 2.5 * shape[0] and shape3[1] > 2.5 * shape[1]
    # the default radius is the search's tau: the same grid as without one
    assert _coverage_grid(prob, tau, 1.0 * tau)[3] == cell


def test_limb_proposals_turn_one_limb_each(knight_rig):
    sk, g, model = knight_rig
    forward, back = _right_arm_forward()
    drawing = render_contour_drawing(sk, posed_from_bind(sk, forward), np.zeros(3), SCALE)
    start = posed_from_bind(sk, back)
    prob = F._Problem(sk, model, drawing, SCALE, FitOptions())
    field = DistanceField(drawing)
    chains = limb_chains(model)[0]
    subtrees = [set(bones_below(sk, sk.bone_names[model.posing_bones[ch[0]]])) for ch in chains]
    for coverage in (1.0, 0.33):
        poses = limb_proposals(prob, start, np.zeros(3), field, n_per_chain=3, coverage=coverage)
        assert 0 < len(poses) <= 3 * len(chains)
        for p in poses:
            changed = set(np.flatnonzero(np.abs(p - start).max(axis=(1, 2)) > 1e-12).tolist())
            assert changed and any(changed <= sub for sub in subtrees), changed


def test_coverage_move_brings_a_hidden_arm_onto_its_strokes(knight_rig):
    """The drawn right arm is in front of the chest; the pose has it swung back behind the
    body, where the plain refit leaves it. The move's proposals, refitted, put it on its
    strokes and lower the energy; at the true pose nothing is taken."""
    sk, g, model = knight_rig
    forward, back = _right_arm_forward()
    truth = posed_from_bind(sk, forward)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), SCALE)
    start = posed_from_bind(sk, back)
    opts = FitOptions(coverage_moves=4, coverage_move_radius=1.0)
    prob, energy = search_energy_problem(sk, model, drawing, SCALE, opts)
    field = DistanceField(drawing)
    t = np.zeros(3)
    H = drawing.diagonal()
    arm = bones_below(sk, "upperarm.r")

    def arm_error(d, tt):
        return bones_error(sk, arm, d, tt, truth, t, SCALE * H)

    e_start = prob.energy_at(start, t)
    assert arm_error(F._full_refit(prob, start, t).d, t) > 0.15    # a local fit stays behind
    run = F._coverage_move_fit(prob, field, start, t, e_start, energy, opts)
    assert run is not None and run.eval_energy() < e_start
    # 0.20 H -> 0.035 H here
    assert arm_error(start, t) > 0.15 and arm_error(run.d, run.t) < 0.06, arm_error(run.d, run.t)
    assert F._coverage_move_fit(prob, field, truth, t, prob.energy_at(truth, t), energy, opts) is None


def test_restart_options_take_their_own_coverage_radius():
    opts = FitOptions(restart_search_coverage=0.33)
    restart = F._restart_options(opts)
    assert restart.search_coverage == 0.33 and opts.search_coverage == 1.0
    assert restart == FitOptions(restart_search_coverage=0.33, search_coverage=0.33)
    default = FitOptions()
    assert F._restart_options(default) is default


def test_the_hops_search_at_their_own_coverage_radius(knight_rig, monkeypatch):
    """``hop_search_coverage``: the starts' limb search keeps ``search_coverage``, the
    basin hops' limb and pair searches take the hops' radius."""
    from gesture3d_addon.core.fitting import search as S
    sk, g, model = knight_rig
    forward, back = _right_arm_forward()
    drawing = render_contour_drawing(sk, posed_from_bind(sk, forward), np.zeros(3), SCALE)
    seen = []

    def recording(fn, kind):
        def call(*args, **kwargs):
            seen.append((kind, kwargs["coverage"]))
            return fn(*args, **kwargs)
        return call
    monkeypatch.setattr(S, "search_limbs", recording(S.search_limbs, "limbs"))
    monkeypatch.setattr(S, "search_limb_pairs", recording(S.search_limb_pairs, "pairs"))
    opts = FitOptions(hop_search_coverage=0.4, hop_rounds=1, coarse_iterations=2, iterations=4,
                      keep_starts=1, search="replace", mirror_copies=0)
    F.fit_pose_to_drawing(sk, g, drawing, SCALE, [(posed_from_bind(sk, back), np.zeros(3))],
                          options=opts, workers=1)
    assert seen[0] == ("limbs", 1.0)                 # the start's search
    assert ("pairs", 0.4) in seen and ("limbs", 0.4) in seen
    assert all(c == 0.4 for kind, c in seen[1:])


def test_the_last_moves_go_again_from_the_pose_they_reached(knight_rig, monkeypatch):
    """``last_move_rounds``: the coverage move runs again from the pose a round reached while
    the round lowers the energy, at most that many rounds; one round by default."""
    sk, g, model = knight_rig
    forward, back = _right_arm_forward()
    drawing = render_contour_drawing(sk, posed_from_bind(sk, forward), np.zeros(3), SCALE)
    start = (posed_from_bind(sk, back), np.zeros(3))
    seen = []

    def lower_once(problem, field, deltas, t, e_best, energy, opts):
        """the first call's move lowers the energy by 0.01 (the same pose), the next do not"""
        seen.append(e_best)
        if len(seen) > 1:
            return None
        run = F._Run(problem, deltas, t)
        run.eval_energy = lambda: e_best - 0.01
        return run
    monkeypatch.setattr(F, "_coverage_move_fit", lower_once)
    base = dict(hop_rounds=0, coarse_iterations=2, iterations=4, keep_starts=1, search="none",
                mirror_copies=0, cross_grafts=False, stub_tolerance=-1.0, undrawn_support=-1.0)
    # search="none" runs no last move: the hops' block is the search's
    F.fit_pose_to_drawing(sk, g, drawing, SCALE, [start], options=FitOptions(**base), workers=1)
    assert seen == []
    base["search"] = "replace"
    for rounds, calls in ((1, 1), (3, 2)):
        seen.clear()
        F.fit_pose_to_drawing(sk, g, drawing, SCALE, [start],
                              options=FitOptions(last_move_rounds=rounds, **base), workers=1)
        assert len(seen) == calls, (rounds, seen)
    assert np.isclose(seen[1], seen[0] - 0.01)        # the second round starts where the first ended


def test_the_flip_move_brings_a_depth_flipped_arm_back_in_front(knight_rig):
    """``flip_moves``: the right arm, drawn swung toward the viewer, mirrored through the
    picture plane (behind the body, the same 2D outline but what it hides): a refitted flip
    takes it back in front; from the true pose it stays at the truth."""
    from gesture3d_addon.core.fitting.search import depth_flipped_limb
    sk, g, model = knight_rig
    forward, _ = _right_arm_forward()
    truth = posed_from_bind(sk, forward)
    drawing = render_contour_drawing(sk, truth, np.zeros(3), SCALE)
    opts = FitOptions(flip_moves=4)
    prob, energy = search_energy_problem(sk, model, drawing, SCALE, opts)
    chains = limb_chains(model)[0]
    arm_chain = next(ch for ch in chains
                     if sk.bone_names[model.posing_bones[ch[0]]] == "upperarm.r")
    t = np.zeros(3)
    start = depth_flipped_limb(model, sk, truth, arm_chain)
    arm = bones_below(sk, "upperarm.r")

    def arm_error(d, tt):
        return bones_error(sk, arm, d, tt, truth, t, SCALE * drawing.diagonal())

    assert arm_error(start, t) > 0.1
    run = F._flip_move_fit(prob, start, t, prob.energy_at(start, t), chains, energy, opts)
    assert run is not None and run.eval_energy() < prob.energy_at(start, t)
    assert arm_error(run.d, run.t) < 0.03, arm_error(run.d, run.t)
    kept = F._flip_move_fit(prob, truth, t, prob.energy_at(truth, t), chains, energy, opts)
    if kept is not None:             # a refit may end a little below the truth's energy
        every = list(range(sk.n_bones))
        assert bones_error(sk, every, kept.d, kept.t, truth, t, SCALE * drawing.diagonal()) < 0.03


def test_the_turn_move_turns_a_figure_back_about_its_long_axis(knight_rig):
    """``turn_moves``: the Knight, drawn with its right arm swung toward the viewer, starts
    turned 40 deg about its own long axis (a figure's outline barely shows its turn); the
    refitted turn puts it back, and from the true pose it stays at the truth."""
    from gesture3d_addon.core.fitting.search import turned_body
    sk, g, model = knight_rig
    truth = posed_from_bind(sk, _right_arm_forward()[0])
    t = np.zeros(3)
    drawing = render_contour_drawing(sk, truth, t, SCALE)
    axes = F.torso_turn_axes(model, posed_heads(model, sk, truth, t))
    assert abs(axes[0] @ [0.0, 0.0, 1.0]) > 0.95          # a humanoid's long axis is the vertical
    assert len(axes) == 2 and np.allclose(axes[1], [1.0, 0.0, 0.0])   # ... so z is not tried twice
    opts = FitOptions(turn_moves=3)
    prob, energy = search_energy_problem(sk, model, drawing, SCALE, opts)
    start = turned_body(model, sk, truth, axes[0] * np.radians(40.0))
    every = list(range(sk.n_bones))

    def error(d, tt):
        return bones_error(sk, every, d, tt, truth, t, SCALE * drawing.diagonal())

    assert error(start, t) > 0.1
    run = F._turn_move_fit(prob, start, t, prob.energy_at(start, t), [], energy, opts)
    assert run is not None and run.eval_energy() < prob.energy_at(start, t)
    assert error(run.d, run.t) < 0.03, error(run.d, run.t)
    kept = F._turn_move_fit(prob, truth, t, prob.energy_at(truth, t), [], energy, opts)
    if kept is not None:             # a refit may end a little below the truth's energy
        assert error(kept.d, kept.t) < 0.03


def test_the_turn_move_turns_an_unpaired_chain_back_about_its_own_axis(knight_rig):
    """``turn_move_chains``: the Knight's head (a chain without a left/right partner) starts
    turned 40 deg about its own axis; the refitted turn of that chain puts it back."""
    from gesture3d_addon.core.fitting.search import _turn_chain, mirror_chain_pairs
    from gesture3d_addon.core.rotations import axis_angle_to_matrix
    sk, g, model = knight_rig
    truth = posed_from_bind(sk, _right_arm_forward()[0])
    t = np.zeros(3)
    drawing = render_contour_drawing(sk, truth, t, SCALE)
    paired = [ch for pair in mirror_chain_pairs(model, sk) for ch in pair]
    unpaired = [ch for ch in limb_chains(model)[0] if ch not in paired]
    names = [sk.bone_names[model.posing_bones[ch[0]]] for ch in unpaired]
    assert names == ["head"], names
    head = unpaired[0]
    b = int(model.posing_bones[head[0]])
    own = sk.rest_tails[b] - sk.rest_heads[b]
    own = truth[b] @ (own / np.linalg.norm(own))
    start = _turn_chain(model, sk, truth, head[0], None,
                        axis_angle_to_matrix(own * np.radians(40.0)), None)
    opts = FitOptions(turn_moves=3, turn_move_chains=True)
    prob, energy = search_energy_problem(sk, model, drawing, SCALE, opts)
    unit = SCALE * drawing.diagonal()
    head_bones = bones_below(sk, "head")

    def turned(d):
        # the head's turn from the truth, degrees (a turn about its own axis moves no joint)
        r = d[b] @ truth[b].T
        return np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)))

    assert turned(start) > 39.0 and bones_error(sk, head_bones, start, t, truth, t, unit) < 1e-6
    assert prob.energy_at(start, t) > prob.energy_at(truth, t)
    run = F._turn_move_fit(prob, start, t, prob.energy_at(start, t), unpaired, energy, opts)
    assert run is not None and run.eval_energy() < prob.energy_at(start, t)
    assert turned(run.d) < 5.0, turned(run.d)
