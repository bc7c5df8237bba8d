"""Limbs the drawing leaves out go back to their bind bend (core/fitting/undrawn.py)."""
import numpy as np
from scipy.spatial import cKDTree

from gesture3d_addon.core.drawing import Drawing
from gesture3d_addon.core.fitting import FitOptions, fit_pose_to_drawing, skin, slot_transforms
from gesture3d_addon.core.fitting.fit import _Problem
from gesture3d_addon.core.fitting.mesh import project, render_contour_drawing
from gesture3d_addon.core.fitting.undrawn import part_slots, restore_undrawn_limbs
from gesture3d_addon.core.kinematics import joint_positions, propagate_deltas
from gesture3d_addon.core.rotations import axis_angle_to_matrix


SCALE = 0.005


def _leg_slots(sk, model):
    """Posing slots of both legs (upper legs and everything below)."""
    slot = {sk.bone_names[b]: k for k, b in enumerate(model.posing_bones)}
    return np.concatenate([part_slots(model, slot["upperleg.l"]), part_slots(model, slot["upperleg.r"])])


def _without(sk, model, deltas, drawing, slots):
    """``drawing`` with the strokes of the parts ``slots`` left out: each two-point stroke
    of :func:`render_contour_drawing` goes with the posed vertex nearest its middle."""
    R, T, _ = slot_transforms(model, sk, deltas, np.zeros(3))
    p2 = project(skin(model, R, T), SCALE)
    owner = np.argmax(model.weights[:, :model.n_slots], axis=1)
    mids = np.array([s.mean(axis=0) for s in drawing.strokes])
    keep = ~np.isin(owner[cKDTree(p2).query(mids)[1]], slots)
    return Drawing([s for s, k in zip(drawing.strokes, keep) if k], source="legs left out")


def _turned_below(sk, deltas, bones, angle_deg):
    """``deltas`` with each of ``bones`` and everything below it turned ``angle_deg`` about
    the view's x axis (world frame)."""
    turn = axis_angle_to_matrix(np.array([np.radians(angle_deg), 0.0, 0.0]))
    out = deltas.copy()
    for name in bones:
        top = sk.index(name)
        for b in range(sk.n_bones):
            a = b
            while a >= 0 and a != top:
                a = sk.parents[a]
            if a == top:
                out[b] = turn @ deltas[b]
    return propagate_deltas(sk, out)


def _folded_legs(sk, deltas, angle_deg=100.0):
    """``deltas`` with both legs turned ``angle_deg`` about the view's x axis at the hip
    (toward the viewer and up)."""
    return _turned_below(sk, deltas, ("upperleg.l", "upperleg.r"), angle_deg)


def _foot_error(sk, g, deltas, truth, H):
    """Largest 2D distance (fraction of the drawing diagonal) of a foot or toe joint."""
    err = np.linalg.norm((joint_positions(sk, g, deltas) - joint_positions(sk, g, truth))[:, [0, 2]],
                         axis=1) / SCALE / H
    feet = [j for j, n in enumerate(g.names) if n.startswith(("foot", "toes"))]
    assert feet
    return float(err[feet].max())


def test_legs_left_out_of_the_drawing_come_back_to_their_bind_bend(knight_rig):
    """The drawing shows the Knight in its bind pose without legs; a pose with both legs
    folded up (explaining no strokes) gets them back hanging as in the bind pose, at the
    cost of some outline on empty paper, and FitResult.undrawn says where."""
    sk, g, model = knight_rig
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    legs = _leg_slots(sk, model)
    drawing = _without(sk, model, bind, render_contour_drawing(sk, bind, np.zeros(3), SCALE), legs)
    H = drawing.diagonal()
    folded = _folded_legs(sk, bind)
    assert _foot_error(sk, g, folded, bind, H) > 0.1
    problem = _Problem(sk, model, drawing, SCALE, FitOptions())
    d, energy, restored = restore_undrawn_limbs(problem, folded, np.zeros(3))
    names = {sk.bone_names[model.posing_bones[k]] for k in restored}
    assert names == {"upperleg.l", "upperleg.r"}, names
    assert _foot_error(sk, g, d, bind, H) < 0.01
    assert np.isfinite(energy)
    # the same through the fit: the LM has no strokes to pull the legs down; the last step does
    opts = {"search": "none", "coarse_iterations": 3, "iterations": 6}
    res = fit_pose_to_drawing(sk, g, drawing, SCALE, [(folded, np.zeros(3))], options=opts)
    assert {sk.bone_names[b] for b in res.undrawn} == names
    assert _foot_error(sk, g, res.deltas, bind, H) < 0.03
    kept = fit_pose_to_drawing(sk, g, drawing, SCALE, [(folded, np.zeros(3))],
                               options=dict(opts, undrawn_support=-1))
    assert kept.undrawn == [] and _foot_error(sk, g, kept.deltas, bind, H) > 0.1


def test_drawn_limbs_and_costly_guesses_are_left_alone(knight_rig):
    """Legs that are drawn (bent at the knee) explain their strokes and stay as posed; and
    with no energy rise allowed the undrawn legs are not put back either (the guess adds
    outline on empty paper)."""
    sk, g, model = knight_rig
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    bent = _turned_below(sk, bind, ("lowerleg.l", "lowerleg.r"), -60.0)
    drawing = render_contour_drawing(sk, bent, np.zeros(3), SCALE)
    problem = _Problem(sk, model, drawing, SCALE, FitOptions())
    d, _, restored = restore_undrawn_limbs(problem, bent, np.zeros(3))
    assert restored == [] and np.array_equal(d, propagate_deltas(sk, bent))
    # undrawn legs, but nothing may rise: kept folded
    legless = _without(sk, model, bind, render_contour_drawing(sk, bind, np.zeros(3), SCALE),
                       _leg_slots(sk, model))
    problem = _Problem(sk, model, legless, SCALE, FitOptions())
    folded = _folded_legs(sk, bind)
    d, _, restored = restore_undrawn_limbs(problem, folded, np.zeros(3), max_energy_rise=0.0)
    assert restored == [] and np.array_equal(d, folded)


def test_the_pipeline_names_the_limbs_the_drawing_leaves_out(knight_rig):
    """The default method on the legless bind drawing: both legs end hanging as in the bind
    pose, and the result (and its one-line report) names them."""
    from gesture3d_addon.core.pipeline import solve_pose
    sk, g, model = knight_rig
    bind = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    drawing = _without(sk, model, bind, render_contour_drawing(sk, bind, np.zeros(3), SCALE),
                       _leg_slots(sk, model))
    res = solve_pose(sk, drawing, SCALE, method="gesture3d_fit", graph=g, anchor="drawing")
    assert {"upperleg.l", "upperleg.r"} <= set(res.undrawn_bones), res.undrawn_bones
    assert "upperleg.l" in res.undrawn_note() and "upperleg.r" in res.undrawn_note()
    assert res.energy["fit_undrawn_parts"] == len(res.undrawn_bones)
    assert _foot_error(sk, g, res.deltas, bind, drawing.diagonal()) < 0.05
    plain = solve_pose(sk, drawing, SCALE, method="gesture3d", graph=g, anchor="drawing")
    assert plain.undrawn_bones == [] and plain.undrawn_note() == ""
