"""The pipeline's result frames: 2D embedding, posed joints and the drawing agree."""
import numpy as np
import pytest

from conftest import FIGURE_SVG
from gesture3d_addon.core.errors import Gesture3DInputError
from gesture3d_addon.core.kinematics import joint_positions, project_to_drawing
from gesture3d_addon.core.svg_reader import read_svg


@pytest.mark.parametrize("anchor", ["ground", "drawing"])
def test_bind_embedding_is_the_projection_of_the_posed_joints(knight, anchor):
    _, session = knight
    drawing = read_svg(FIGURE_SVG)
    r = session.solve(drawing, scale=0.004, method="bind", anchor=anchor)
    posed = joint_positions(session.skeleton, session.graph, r.deltas, r.root_translation)
    assert np.allclose(project_to_drawing(posed, r.scale, r.offset), r.joints_2d, atol=1e-9)
    # The baseline is centred on the drawing's box, whatever the placement.
    lo, hi = drawing.bbox()
    box = r.joints_2d.min(axis=0), r.joints_2d.max(axis=0)
    assert np.allclose((box[0] + box[1]) / 2, (lo + hi) / 2, atol=1e-6)
    if anchor == "drawing":
        assert np.allclose(r.offset, 0.0)
    else:  # the root keeps its x and the lowest joint its z
        root = int(np.flatnonzero(session.graph.parents < 0)[0])
        assert posed[root, 0] == pytest.approx(session.graph.positions[root, 0])
        assert posed[:, 2].min() == pytest.approx(session.graph.positions[:, 2].min())


def test_gesture3d_result_lies_on_the_drawing(knight):
    _, session = knight
    drawing = read_svg(FIGURE_SVG)
    r = session.solve(drawing, scale=0.004, n_alternatives=1)
    assert r.method == "gesture3d_fit" and r.status and r.timings["fit_mesh"] > 0
    lo, hi = drawing.bbox()
    # the fit lays the mesh's outline on the strokes: on this stick figure the Knight's fist
    # ends past the end of the thin arm line (by 11% of the drawing's width at f66f0d5)
    margin = 0.15 * (hi - lo)
    for pts in (r.joints_2d, project_to_drawing(r.heads, r.scale, r.offset)):
        assert np.all(pts >= lo - margin) and np.all(pts <= hi + margin)
    # The matcher's samples are in the drawing's own frame.
    assert np.allclose(np.concatenate(r.samples).min(axis=0), lo, atol=0.05 * np.linalg.norm(hi - lo))
    assert len(r.alternatives) <= 1
    for alt in r.alternatives:
        assert alt.deltas.shape == r.deltas.shape


def test_unknown_method_is_an_input_error(knight):
    _, session = knight
    with pytest.raises(Gesture3DInputError, match="Unknown method"):
        session.solve(read_svg(FIGURE_SVG), method="magic")


def test_a_drawing_of_100k_points_is_solved_with_bounded_samples(knight):
    """100,000 points of scribble: the matcher works on a bounded resampling."""
    from gesture3d_addon.core.drawing import Drawing
    _, session = knight
    rng = np.random.default_rng(0)
    strokes = [np.cumsum(rng.normal(scale=3, size=(100, 2)), axis=0) + rng.uniform([0, 0], [500, 700])
               for _ in range(1000)]
    r = session.solve(Drawing(strokes, "scribble"), scale=0.0051, method="gesture3d")
    assert np.all(np.isfinite(r.deltas)) and np.all(np.isfinite(r.heads))
    assert sum(len(s) for s in r.samples) <= 60_000


def test_the_restart_of_a_much_shorter_drawing_starts_with_its_top_on_the_drawings_top(
        knight, monkeypatch):
    """A Knight drawn at 80% of its standing height (a crouch): the fit's restart gets its
    bind starts with the skin's top on the drawing's top
    (``pipeline.FIT_RESTART_TOP_WHEN_SHORTER``), not centred a tenth of the height above."""
    from conftest import bind_drawing_cut, posed_skin_2d
    from gesture3d_addon.core import fitting, pipeline
    _, session = knight
    sk, scale = session.skeleton, 0.005
    full, short = bind_drawing_cut(sk, scale, 0.8)
    lo, hi = full.bbox()
    seen = {}

    class Stop(Exception):
        pass

    def fit_ahead(skeleton, graph, drawing, s, restarts, **kw):
        seen["restarts"] = restarts
        raise Stop

    monkeypatch.setattr(fitting, "FitAhead", fit_ahead)
    with pytest.raises(Stop):
        session.solve(short, scale=scale, method="gesture3d_fit")
    (starts,) = seen["restarts"]
    assert len(starts) == len(pipeline.FIT_RESTART_YAWS_DEG)
    for d, t in starts:
        top = posed_skin_2d(sk, d, t, scale)[:, 1].min()        # SVG y points down
        assert abs(top - short.bbox()[0][1]) < 1e-6 * (hi[1] - lo[1])


@pytest.mark.parametrize("scale, words", [(1e308, "immeasurably smaller"), (1e-9, "times larger")])
def test_a_scale_far_off_says_which_way(knight, scale, words):
    """A given scale far off the drawing's size is refused with the direction it is off
    (at scale s the character spans its size / s drawing units), even past float range."""
    from gesture3d_addon.core.errors import Gesture3DScaleError
    _, session = knight
    with pytest.raises(Gesture3DScaleError, match=words) as info:
        session.solve(read_svg(FIGURE_SVG), scale=scale, method="bind")
    assert info.value.character_larger == (scale < 1)


@pytest.mark.parametrize("scale", [0.0051, "auto"])
def test_the_previous_drawings_pose_is_one_more_start_of_the_fit(knight, monkeypatch, scale):
    """``previous`` (a storyboard's drawing before): the fit gets that pose as its last
    start, the bone deltas as they are and its joints' 2D box centred on the drawing's at
    the scale solved at (at ``auto`` the probed one); without it the starts are the same
    less that one. Other methods ignore it; a start of the wrong shape is refused."""
    from gesture3d_addon.core import fitting
    from gesture3d_addon.core.pipeline import solve_pose
    from gesture3d_addon.core.rotations import axis_angle_to_matrix
    _, session = knight
    sk, graph = session.skeleton, session.graph
    drawing = read_svg(FIGURE_SVG)
    before = session.solve(drawing, scale=0.0051, method="bind")
    before.deltas = before.deltas.copy()
    before.deltas[sk.index("upperarm.l")] = axis_angle_to_matrix(np.array([0.0, 0.9, 0.0]))
    seen = []

    class Stop(Exception):
        pass

    def fit(skeleton, graph, drawing, s, starts, **kw):
        seen.append((s, starts))
        raise Stop

    monkeypatch.setattr(fitting, "fit_pose_to_drawing", fit)
    for previous in (None, (before, sk)):
        with pytest.raises(Stop):
            session.solve(drawing, scale=scale, method="gesture3d_fit", previous=previous)
    (s, alone), (s_followed, followed) = seen
    assert s == s_followed and (scale == "auto" or s == scale)
    assert len(followed) == len(alone) + 1
    for (d0, t0), (d1, t1) in zip(alone, followed):
        assert np.array_equal(d0, d1) and np.array_equal(t0, t1)
    d, t = followed[-1]
    assert np.array_equal(d, before.deltas)
    p2 = project_to_drawing(joint_positions(sk, graph, d, t), s, (0.0, 0.0))
    lo, hi = drawing.bbox()
    assert np.allclose((p2.min(axis=0) + p2.max(axis=0)) / 2, (lo + hi) / 2, atol=1e-9 * drawing.diagonal())
    if scale == "auto":
        return
    # the bind baseline has no fit: the same result with or without it
    alone_bind = session.solve(drawing, scale=0.0051, method="bind")
    followed_bind = session.solve(drawing, scale=0.0051, method="bind", previous=(before, sk))
    assert np.array_equal(alone_bind.deltas, followed_bind.deltas)
    with pytest.raises(ValueError, match="start_pose"):
        solve_pose(sk, drawing, scale=0.0051, method="bind", graph=graph, start_pose=np.eye(3))


def test_a_pose_is_carried_over_as_the_same_keyed_local_rotations(knight):
    """``pose_seen_here``: a pose solved by a session looking through one camera, brought into
    a session looking through another, or into the same rig turned 90 degrees by its object
    animation, keeps every bone's keyed local rotation; a skeleton with other bones (another
    rig's) gives None."""
    import bpy
    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core.kinematics import local_pose, propagate_deltas
    from gesture3d_addon.core.rotations import axis_angle_to_matrix
    arm, _ = knight

    def camera_view(yaw_deg, pitch_deg):
        return (axis_angle_to_matrix(np.array([np.radians(pitch_deg), 0.0, 0.0]))
                @ axis_angle_to_matrix(np.array([0.0, 0.0, np.radians(yaw_deg)])))

    def same_local_pose(sk_a, d_a, sk_b, d_b):
        qa, _ = local_pose(sk_a, d_a)
        qb, _ = local_pose(sk_b, d_b)
        return np.max(1.0 - np.abs(np.sum(qa * qb, axis=1))) < 1e-9

    one = CharacterSession(arm, view_from_world=camera_view(30.0, 8.0))
    other = CharacterSession(arm, view_from_world=camera_view(-45.0, -5.0))
    sk = one.skeleton
    rng = np.random.default_rng(5)
    pose = one.solve(read_svg(FIGURE_SVG), scale=0.0051, method="bind")
    pose.deltas = propagate_deltas(sk, np.stack([axis_angle_to_matrix(rng.normal(size=3) * 0.4)
                                                 for _ in range(sk.n_bones)]))
    here = other.pose_seen_here(pose, sk)
    assert not np.allclose(here, pose.deltas, atol=1e-3)
    assert same_local_pose(sk, pose.deltas, other.skeleton, here)
    # the rig turned by object animation between the two drawings: the session rebuilds
    arm.rotation_mode = "XYZ"
    arm.rotation_euler = (0.0, 0.0, 0.0)
    arm.keyframe_insert("rotation_euler", frame=1)
    arm.rotation_euler = (0.0, 0.0, np.radians(90.0))
    arm.keyframe_insert("rotation_euler", frame=5)
    bpy.context.scene.frame_set(1)
    turning = CharacterSession(arm)
    before_sk = turning.skeleton
    before = turning.pose_seen_here(pose, sk)
    bpy.context.scene.frame_set(5)
    turning._follow(None)
    assert turning.skeleton is not before_sk
    pose.deltas = before
    after = turning.pose_seen_here(pose, before_sk)
    assert same_local_pose(before_sk, before, turning.skeleton, after)
    assert not np.allclose(after, before, atol=1e-3)
    # another rig's bones (here: the same bones in another order): nothing to carry over
    import dataclasses
    shuffled = dataclasses.replace(turning.skeleton, bone_names=list(reversed(turning.skeleton.bone_names)))
    assert turning.pose_seen_here(pose, shuffled) is None


def test_a_pose_over_the_same_view_is_carried_over_to_the_bit(knight):
    """The rig seen as before (one session, or another with the same view): the deltas come
    back exactly, not turned by a rotation times its transpose (the fit is sensitive to the
    last digits)."""
    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core.kinematics import deltas_for_skeleton
    from gesture3d_addon.core.rotations import axis_angle_to_matrix
    arm, session = knight
    sk = session.skeleton
    rng = np.random.default_rng(9)
    deltas = np.stack([axis_angle_to_matrix(rng.normal(size=3)) for _ in range(sk.n_bones)])
    assert np.array_equal(deltas_for_skeleton(deltas, sk, sk), deltas)
    again = CharacterSession(arm).skeleton
    assert again is not sk and np.array_equal(deltas_for_skeleton(deltas, sk, again), deltas)
    with pytest.raises(ValueError, match="shape|\\(.*3, 3\\)"):
        deltas_for_skeleton(deltas[:-1], sk, again)


def test_shared_scales_take_the_median_and_leave_a_drawing_at_another_size_its_own():
    """``shared_scales``: the median of the probed scales; a drawing probed more than
    ``SEQUENCE_SCALE_SPREAD`` off it (a close-up) and one that could not be probed get None
    (each finds its own)."""
    from gesture3d_addon.core.pipeline import SEQUENCE_SCALE_SPREAD, shared_scales
    probes = [(0.005, 0.0050, 1.0), (0.005, 0.0052, 1.0), None, (0.005, 0.0049, 1.0),
              (0.003, 0.0031, 1.0), (0.005, 0.0051, 1.0)]
    shared, scales = shared_scales(probes)
    assert shared == pytest.approx(0.0050)          # the median of 5.0, 5.2, 4.9, 3.1, 5.1
    assert scales == [shared, shared, None, shared, None, shared]
    edge = shared * SEQUENCE_SCALE_SPREAD
    assert shared_scales([(1, shared, 0), (1, shared, 0), (1, edge * 0.999, 0)])[1][2] == shared
    assert shared_scales([(1, shared, 0), (1, shared, 0), (1, shared / edge * shared * 0.999, 0)])[1][2] is None
    assert shared_scales([None, None]) == (None, [None, None])
    # not one size: two drawings 20% apart (their median is neither's), half and half
    assert shared_scales([(1, 1.0, 0), (1, 1.2, 0)]) == (None, [None, None])
    assert shared_scales([(1, 1.0, 0), (1, 1.0, 0), (1, 1.18, 0), (1, 1.18, 0)])[0] is None
    assert shared_scales([(1, 1.0, 0), (1, 1.04, 0)])[0] == pytest.approx(1.02)


def test_sequence_scales_of_knight_drawings_find_one_scale(knight):
    """``sequence_scales`` on three benchmark drawings of the Knight made at one scale, and
    the first of them drawn at 1.6 times the size: the shared scale is within 3% of the
    drawings' own, the enlarged one is left to find its own, and each probe is recorded on
    its result by ``note_sequence_scale``."""
    import os
    from conftest import ROOT
    from gesture3d_addon.core.drawing import Drawing
    from gesture3d_addon.core.pipeline import note_sequence_scale, sequence_scales
    _, session = knight
    drawings = [read_svg(os.path.join(ROOT, "benchmarks", "cases", f"knight_{c}_clean.svg"))
                for c in ("hit_b_f006", "pickup_f012", "throw_f020")]
    big = Drawing([np.asarray(s, float) * 1.6 for s in drawings[0].strokes], "enlarged")
    shared, scales, probes = sequence_scales(session.skeleton, drawings + [big], session.graph)
    assert abs(shared / 0.0051 - 1.0) < 0.03
    assert scales[:3] == [shared] * 3 and scales[3] is None
    assert abs(probes[3][1] * 1.6 / shared - 1.0) < 0.1
    result = session.solve(drawings[1], scale=shared, method="bind")
    total = result.timings["total"]
    note_sequence_scale(result, probes[1])
    assert result.energy["scale_shared_factor"] == pytest.approx(shared / probes[1][0])
    assert result.timings["total"] == pytest.approx(total + probes[1][2])


def test_auto_scale_uses_a_probe_made_already(knight, monkeypatch):
    """``scale_probe``: at ``auto`` a drawing probed already (a storyboard's drawing at
    another size) is solved at its probed scale without a second probe, and the probe's
    seconds count in its total; a probe whose box estimate is not this rig's is not used.
    (The fit is a stand-in: the bind baseline at the scale it is asked for.)"""
    from gesture3d_addon.core import pipeline
    from gesture3d_addon.core.fitting import scale as fitting_scale
    _, session = knight
    sk, graph = session.skeleton, session.graph
    drawing = read_svg(FIGURE_SVG)
    s_box = pipeline.estimate_scale(drawing, graph, sk)
    real, asked, probed = pipeline.solve_pose, [], []

    def fit_stand_in(skeleton, drawing, scale, method, *args, **kwargs):
        asked.append(scale)
        return real(skeleton, drawing, scale, "bind", *args, **kwargs)

    def probe(skeleton, graph, drawing, s):
        probed.append(s)
        return 0.97 * s, None
    monkeypatch.setattr(pipeline, "solve_pose", fit_stand_in)
    monkeypatch.setattr(fitting_scale, "probe_scale", probe)
    r = real(sk, drawing, "auto", graph=graph, scale_probe=(s_box, 1.05 * s_box, 2.5))
    assert probed == [] and asked == [pytest.approx(1.05 * s_box)]
    assert r.scale == pytest.approx(1.05 * s_box)
    assert r.timings["scale_probe"] == 2.5 and r.timings["total"] >= 2.5
    assert r.energy["scale_probe_factor"] == pytest.approx(1.05)
    asked.clear()
    r = real(sk, drawing, "auto", graph=graph, scale_probe=(2 * s_box, 1.05 * s_box, 2.5))
    assert probed == [pytest.approx(s_box)] and asked == [pytest.approx(0.97 * s_box)]
    assert r.timings["scale_probe"] < 2.5
