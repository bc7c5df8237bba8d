"""``--scale auto`` with the default method: quick mesh fits try the box estimate's scale
(core/fitting/scale.py)."""
import numpy as np
import pytest

from gesture3d_addon.core.fitting.scale import PROBE_FACTORS, REFINE_FACTORS, best_factor, probe_scale, refine_scale
from gesture3d_addon.core.pipeline import estimate_scale


def test_best_factor_is_the_vertex_of_the_parabola_in_log_factor():
    f = np.exp(np.linspace(np.log(0.5), np.log(2.0), 9))
    vertex = 1.13
    e = (np.log(f) - np.log(vertex)) ** 2 + 0.2
    assert best_factor(f, e) == pytest.approx(vertex, rel=1e-9)
    # at most half a step from the lowest rung; the ladder's ends as they are
    step = np.log(f[1] / f[0])
    skewed = np.array([9, 9, 9, 1.0, 0.9, 0.95, 9, 9, 9])
    assert abs(np.log(best_factor(f, skewed) / f[4])) <= 0.5 * step + 1e-12
    assert best_factor(f, np.arange(9.0)) == f[0]
    assert best_factor(f, -np.arange(9.0)) == f[-1]
    with pytest.raises(ValueError):
        best_factor(f, np.ones(8))


@pytest.mark.parametrize("off", [1.3, 0.65])
def test_probe_finds_the_scale_a_drawing_was_made_at(knight, off):
    """A Knight with its arms raised, drawn at scale 0.005, and a first estimate 30% too
    large or 35% too small (the box estimate is that far off for a crouch, or for the Fox
    seen from the side): the probe's quick fits find the scale within 5%; the ladder split
    over a forked child gives the very energies of one process."""
    from conftest import posed_from_bind
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    _, session = knight
    sk, g = session.skeleton, session.graph
    scale = 0.005
    pose = posed_from_bind(sk, {"upperarm.l": (0.0, 1.3, 0.0), "upperarm.r": (0.0, -1.3, 0.0)})
    drawing = render_contour_drawing(sk, pose, np.zeros(3), scale)
    assert estimate_scale(drawing, g, sk) == pytest.approx(scale, rel=0.02)
    probed, energies = probe_scale(sk, g, drawing, off * scale, workers=1)
    assert abs(probed / scale - 1) < 0.05, (probed / scale, energies)
    assert energies.shape == (len(PROBE_FACTORS),) and np.all(np.isfinite(energies))
    again, energies_2 = probe_scale(sk, g, drawing, off * scale, workers=2)
    assert again == probed and np.array_equal(energies, energies_2)


@pytest.mark.parametrize("off, moved", [(1.07, False), (1.07, True), (0.94, True)])
def test_refine_finds_the_scale_about_a_fitted_pose(knight, off, moved):
    """The pose a drawing was made from, fitted at a scale 7% too large or 6% too small
    with its root drawn where the drawing's is: its quick refits about that scale find the
    drawing's within 1.5% (the probe's bind-pose fits get 5%), also for a rig that stands
    away from the world origin (its root's rest head off the drawing's origin: the refits
    keep the root where it is drawn); the forked split gives the very energies of one
    process."""
    import bpy
    from conftest import posed_from_bind
    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    from gesture3d_addon.core.fitting.scale import root_kept_translation
    from gesture3d_addon.core.kinematics import forward_kinematics
    arm, session = knight
    if moved:
        arm.location = (2.0, 0.0, 0.5)
        bpy.context.view_layer.update()
        session = CharacterSession(arm)
    sk, g = session.skeleton, session.graph
    root = int(np.flatnonzero(sk.parents < 0)[0])
    assert np.allclose(sk.rest_heads[root][[0, 2]], [2.0, 0.5] if moved else [0.0, 0.0], atol=1e-6)
    scale = 0.005
    pose = posed_from_bind(sk, {"upperarm.l": (0.0, 1.3, 0.0), "upperarm.r": (0.0, -1.3, 0.0),
                                "upperleg.l": (0.4, 0.0, 0.0)})
    drawing = render_contour_drawing(sk, pose, np.zeros(3), scale)
    # at off x the scale, the root drawn where the drawing has it
    t_off = root_kept_translation(sk, np.zeros(3), off)
    drawn = forward_kinematics(sk, pose, t_off)[0][root][[0, 2]] / (off * scale)
    assert np.allclose(drawn, forward_kinematics(sk, pose)[0][root][[0, 2]] / scale, atol=1e-9)
    refined, energies = refine_scale(sk, g, drawing, off * scale, pose, t_off, workers=1)
    assert abs(refined / scale - 1) < 0.015, (refined / scale, energies)
    assert energies.shape == (len(REFINE_FACTORS),) and np.all(np.isfinite(energies))
    if not moved:
        again, energies_2 = refine_scale(sk, g, drawing, off * scale, pose, t_off, workers=2)
        assert again == refined and np.array_equal(energies, energies_2)


def _scaled_result(scale, fit_energy):
    from gesture3d_addon.core.pipeline import PoseResult
    deltas = np.tile(np.eye(3), (2, 1, 1))
    return PoseResult("gesture3d_fit", scale, np.array([0.1, -0.2]), deltas, np.array([1.1, 0.0, 0.8]),
                      np.zeros((2, 2)), energy={"fit": fit_energy}, timings={"total": 1.0})


@pytest.mark.parametrize("refined, energies, kept", [
    (0.00522, {0.0052: 0.08}, 0.0052),                  # moved 0.4%: not solved again
    (0.0054, {0.0052: 0.08, 0.0054: 0.05}, 0.0054),     # moved 3.8%: solved again there
    (0.0054, {0.0052: 0.05, 0.0054: 0.08}, 0.0054),     # ... even at a higher fit energy
])
def test_auto_scale_solves_again_where_the_refined_scale_moved(knight, monkeypatch, refined, energies,
                                                               kept):
    """``scale='auto'`` with the default method: the drawing is solved at the probed scale,
    the scale refined about that pose (from its root at offset 0), and solved again at the
    refined one where it moved by more than AUTO_SCALE_REFINE_MIN, which is then the result;
    its energies and timings say how the scale was found."""
    from conftest import bind_drawing_cut
    from gesture3d_addon.core import pipeline
    from gesture3d_addon.core.fitting import scale as scale_module
    _, session = knight
    sk = session.skeleton
    _, short = bind_drawing_cut(sk, 0.005, 0.7)
    box = estimate_scale(short, session.graph, sk)
    solved, refine_calls = [], []
    monkeypatch.setattr(scale_module, "probe_scale",
                        lambda skeleton, graph, drawing, s_box: (0.0052, np.ones(len(PROBE_FACTORS))))

    def refine(skeleton, graph, drawing, scale, deltas, root_translation):
        refine_calls.append((scale, root_translation))
        return refined, np.ones(len(REFINE_FACTORS))
    monkeypatch.setattr(scale_module, "refine_scale", refine)
    solve = pipeline.solve_pose

    def solve_at(skeleton, drawing, scale, method, *args):
        solved.append((scale, method))
        return _scaled_result(scale, energies[scale])
    monkeypatch.setattr(pipeline, "solve_pose", solve_at)
    result = solve(sk, short, "auto", graph=session.graph)
    assert solved == [(s, "gesture3d_fit") for s in energies]
    (s_refined_at, root_t), = refine_calls
    assert s_refined_at == 0.0052 and np.allclose(root_t, [1.0, 0.0, 1.0])   # offset taken off
    assert result.scale == kept
    assert result.energy["scale_box"] == box and result.energy["scale_probe_factor"] == 0.0052 / box
    assert result.energy["scale_refined_factor"] == refined / box
    assert {"scale_probe", "scale_refine"} <= set(result.timings) and result.timings["total"] != 1.0


def test_auto_scale_is_found_only_for_the_default_method(knight, monkeypatch):
    """A given scale is used as it is, and ``gesture3d`` keeps the box estimate: no probe."""
    from conftest import bind_drawing_cut
    from gesture3d_addon.core import pipeline
    from gesture3d_addon.core.fitting import scale as scale_module
    _, session = knight
    sk = session.skeleton
    _, short = bind_drawing_cut(sk, 0.005, 0.7)
    box = estimate_scale(short, session.graph, sk)

    def probe(*args):
        raise AssertionError("probed")
    monkeypatch.setattr(scale_module, "probe_scale", probe)
    given = pipeline.solve_pose(sk, short, 0.005, method="gesture3d", graph=session.graph)
    paper = pipeline.solve_pose(sk, short, "auto", method="gesture3d", graph=session.graph)
    assert given.scale == 0.005 and paper.scale == box
