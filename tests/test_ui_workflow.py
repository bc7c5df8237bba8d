"""The artist's workflow through bpy.ops, headless: Draw Here, Pose from Drawing (feedback,
undo, bad drawings), Previous/Next solution, the fit overlay and the storyboard.

Each test starts from an empty factory scene with the KayKit Knight imported. The workflow
tests use the ``bind`` baseline (instant, and independent of the solver's progress); one test
runs the pipeline's default method on the bundled example drawing.
"""
import copy
import os
import types

import bpy
import numpy as np
import pytest

from gesture3d_addon.blender.session import CharacterSession
from gesture3d_addon.core.kinematics import forward_kinematics, local_pose
from gesture3d_addon.core.rotations import axis_angle_to_matrix
from gesture3d_addon.ui import overlay, state
from gp_helpers import GP_OBJECT_TYPE, GP_PAINT_MODE, add_strokes as add_gp_strokes, new_gp_data
from gesture3d_addon.ui.operators import GESTURE3D_OT_pose_from_drawing
from gesture3d_addon.ui.storyboard import GESTURE3D_OT_pose_all_frames, StoryboardJob

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KNIGHT = os.path.join(ROOT, "assets", "kaykit", "Knight.glb")


pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture
def knight():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    state.clear()
    bpy.ops.import_scene.gltf(filepath=KNIGHT)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    bpy.context.scene.gesture3d.armature = arm
    bpy.context.scene.gesture3d.method = "bind"
    return arm


# ---------------------------------------------------------------- helpers

def figure_strokes(lo, hi, lean=0.0):
    """A stick figure (world XZ points, y = 0) spanning the box lo..hi."""
    cx, h, z0 = (lo[0] + hi[0]) / 2, hi[2] - lo[2], lo[2]
    w = hi[0] - lo[0]
    return [
        [(cx + lean, z0 + 0.95 * h), (cx, z0 + 0.5 * h)],                      # head to hips
        [(cx - 0.5 * w, z0 + 0.75 * h), (cx + 0.5 * w, z0 + 0.75 * h)],        # arms
        [(cx, z0 + 0.5 * h), (cx - 0.2 * w, z0)],                              # leg
        [(cx, z0 + 0.5 * h), (cx + 0.2 * w, z0)],                              # leg
    ]


def add_strokes(gp_frame, strokes):
    """Strokes of (x, z) points on the frame's y = 0 plane."""
    add_gp_strokes(gp_frame, [[(x, 0.0, z) for x, z in s] for s in strokes])


def make_gp(arm, frames=(1, 5, 9), empty_frames=()):
    """A Grease Pencil object with one layer and a stick figure on each of ``frames``."""
    from gesture3d_addon.ui.operators import world_bounds
    lo, hi = world_bounds(arm)
    data = new_gp_data("Storyboard")
    obj = bpy.data.objects.new("Storyboard", data)
    bpy.context.scene.collection.objects.link(obj)
    layer = data.layers.new("Poses")
    for i, f in enumerate(frames):
        fr = layer.frames.new(f)
        if f not in empty_frames:
            add_strokes(fr, figure_strokes(lo, hi, lean=0.1 * i))
    s = bpy.context.scene.gesture3d
    s.source = "GREASE_PENCIL"
    s.grease_pencil = obj
    return obj


def fcurves(obj):
    """The object's F-curves: Blender 5.0 layered actions, or 4.x ``action.fcurves``."""
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return []
    act = ad.action
    if getattr(act, "layers", None) and len(act.layers):
        return list(act.layers[0].strips[0].channelbag(ad.action_slot).fcurves)
    return list(act.fcurves)


def keys(obj):
    return {(fc.data_path, fc.array_index): [tuple(k.co) for k in fc.keyframe_points] for fc in fcurves(obj)}


def pose_values(obj):
    return {pb.name: (tuple(pb.location), tuple(pb.rotation_quaternion), tuple(pb.rotation_euler),
                      tuple(pb.scale)) for pb in obj.pose.bones}


def snapshot(obj):
    return pose_values(obj), keys(obj), sorted(o.name for o in bpy.data.objects), bpy.context.scene.frame_current


def key_frames(obj, bone):
    frames = set()
    for fc in fcurves(obj):
        if fc.data_path == f'pose.bones["{bone}"].rotation_quaternion':
            frames |= {int(round(k.co[0])) for k in fc.keyframe_points}
    return frames


class FakeOperator(types.SimpleNamespace):
    """Stands in for ``self`` to read an operator's return value (bpy.ops turns an ERROR
    report into a RuntimeError and hides it)."""

    def report(self, level, message):
        self.reports.append((set(level), message))


# ---------------------------------------------------------------- Draw Here

def test_draw_here_makes_v3_data_where_blender_has_both_kinds():
    """Blender 4.3-4.5 have both collections: ``grease_pencils_v3`` (the kind objects take)
    and the legacy ``grease_pencils``. Draw Here's data comes from the v3 one even while it
    is empty (an empty collection is falsy: ``v3 or legacy`` made legacy data, and
    ``objects.new`` refused it)."""
    from gesture3d_addon.ui.operators import new_grease_pencil_data

    class Collection(list):
        def __init__(self, kind):
            super().__init__()
            self.kind = kind

        def new(self, name):
            self.append(name)
            return self.kind, name

    both = types.SimpleNamespace(grease_pencils_v3=Collection("v3"), grease_pencils=Collection("legacy"))
    assert new_grease_pencil_data("Gesture Drawing", both) == ("v3", "Gesture Drawing")
    assert both.grease_pencils == []
    only = types.SimpleNamespace(grease_pencils=Collection("v3 in 5.x, legacy in 4.2"))
    assert new_grease_pencil_data("Gesture Drawing", only)[0] == "v3 in 5.x, legacy in 4.2"


def test_draw_here_front_view_makes_drawing_in_front(knight):
    from gesture3d_addon.ui.operators import world_bounds
    assert bpy.ops.gesture3d.draw_here() == {"FINISHED"}
    s = bpy.context.scene.gesture3d
    gp = s.grease_pencil
    assert gp is not None and gp.type == GP_OBJECT_TYPE and s.source == "GREASE_PENCIL"
    assert bpy.context.view_layer.objects.active == gp
    assert bpy.context.mode == GP_PAINT_MODE
    lo, _ = world_bounds(knight)
    assert gp.matrix_world.translation.y < lo[1]  # in front of the character (viewer at -Y)
    assert np.allclose(np.array(gp.matrix_world.to_3x3()), np.eye(3), atol=1e-6)
    assert [f.frame_number for f in gp.data.layers[0].frames] == [bpy.context.scene.frame_current]
    assert gp.data.materials[0].is_grease_pencil
    ts = bpy.context.scene.tool_settings
    assert ts.gpencil_stroke_placement_view3d == "ORIGIN" and ts.gpencil_sculpt.lock_axis == "AXIS_Y"


def test_draw_here_faces_the_camera_and_poses_from_it(knight):
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    cam.data.type = "ORTHO"
    bpy.context.scene.collection.objects.link(cam)
    cam.location = (6.0, -6.0, 1.0)
    cam.rotation_euler = (np.pi / 2, 0.0, np.pi / 4)
    bpy.context.scene.camera = cam
    bpy.ops.gesture3d.draw_here()
    bpy.ops.object.mode_set(mode="OBJECT")
    gp = bpy.context.scene.gesture3d.grease_pencil
    away = np.array(gp.matrix_world.to_3x3().col[1])
    cam_forward = -np.array(cam.matrix_world.to_3x3().col[2])
    assert np.allclose(away, cam_forward, atol=1e-6)
    assert bpy.context.scene.tool_settings.gpencil_sculpt.lock_axis == "VIEW"
    # Strokes drawn on the plane (local XZ) pose the character through the camera.
    add_strokes(gp.data.layers[0].frames[0], [[(0, -0.9), (0, 0.9)], [(-0.5, 0.5), (0.5, 0.5)]])
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    assert key_frames(knight, "hips") == {1}


# ---------------------------------------------------------------- Pose from Drawing

def test_pose_from_drawing_keys_and_reports(knight):
    make_gp(knight, frames=(1,))
    op = FakeOperator(reports=[])
    assert GESTURE3D_OT_pose_from_drawing.execute(op, bpy.context) == {"FINISHED"}
    (level, msg), = op.reports
    assert level == {"INFO"}
    assert "Posed 20 bones of 'Rig_Medium' at frame 1 with the bind baseline" in msg and " s" in msg
    assert key_frames(knight, "upperarm.l") == {1}
    assert state.lookup(bpy.context).count == 1


def test_default_method_poses_the_example_drawing(knight):
    from gesture3d_addon.core.pipeline import DEFAULT_METHOD
    s = bpy.context.scene.gesture3d
    s.method = DEFAULT_METHOD
    s.source, s.svg_path = "SVG", os.path.join(ROOT, "examples", "knight_throw.svg")
    s.auto_scale, s.scale = False, 0.0051  # the scale `make demo` uses
    op = FakeOperator(reports=[])
    assert GESTURE3D_OT_pose_from_drawing.execute(op, bpy.context) == {"FINISHED"}
    # one report: no warning that the keyed pose is off the solved one (the fit's deltas
    # are rotations to the last digit, so its keys give the very pose it solved)
    (level, msg), = op.reports
    assert level == {"INFO"} and msg.startswith("Posed 20 bones of 'Rig_Medium' at frame 1")
    sol = state.lookup(bpy.context)
    assert sol.current.method == DEFAULT_METHOD
    d = sol.current.deltas
    assert np.abs(d @ d.transpose(0, 2, 1) - np.eye(3)).max() < 1e-12
    assert sol.session.last_pose_gap[0] < 1e-4
    assert key_frames(knight, "upperarm.l") == {1}
    # The solver's own ranked alternatives (up to 2 by default) are what Previous/Next cycles;
    # how many it finds depends on the drawing (the mechanism is tested above with fixed ones).
    assert 1 <= sol.count <= 1 + s.alternatives
    if sol.count == 1:
        return
    assert f"{sol.count} solutions (Previous/Next to pick)" in msg
    before = np.array(knight.pose.bones["upperarm.l"].rotation_quaternion)
    assert bpy.ops.gesture3d.cycle_solution(step=1) == {"FINISHED"} and sol.index == 1
    assert sol.current is sol.results[1] and key_frames(knight, "upperarm.l") == {1}
    after = {pb.name: tuple(pb.rotation_quaternion) for pb in knight.pose.bones}
    bpy.ops.gesture3d.cycle_solution(step=-1)
    assert np.allclose(np.array(knight.pose.bones["upperarm.l"].rotation_quaternion), before, atol=1e-6)
    assert after != {pb.name: tuple(pb.rotation_quaternion) for pb in knight.pose.bones}
    s.show_overlay = True
    geo = overlay.current_geometry(bpy.context)
    assert geo["joints"].shape == (sol.session.graph.n_joints, 3)
    if sol.current.matched_segments:  # the matcher's segments, drawn from its resampled strokes
        assert geo["matched"] and all(p.shape[1] == 3 and len(p) >= 2 for p, _ in geo["matched"])
    s.show_overlay = False


def test_undo_restores_the_earlier_pose_and_keys(knight):
    """Real memfile undo in bpy module mode: the factory scene has a window and screen, so
    ``ed.undo`` polls once the stack has two steps. Operators called from Python do not push
    their own undo step (a UI button does, from the UNDO flag), so the test pushes the step
    the UI would push."""
    make_gp(knight, frames=(1,))
    name = knight.name
    pb = knight.pose.bones["upperarm.l"]
    pb.rotation_quaternion = (0.8, 0.6, 0.0, 0.0)
    pb.keyframe_insert("rotation_quaternion", frame=1)
    before = snapshot(knight)
    bpy.ops.ed.undo_push(message="Earlier pose")
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Pose from Drawing")
    posed = snapshot(bpy.data.objects[name])
    assert posed[0] != before[0] and posed[1] != before[1]
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert snapshot(bpy.data.objects[name]) == before  # undo replaced the data blocks: look up by name
    assert bpy.ops.ed.redo() == {"FINISHED"}
    assert snapshot(bpy.data.objects[name])[:2] == posed[:2]


def _delete(obj):
    """Delete ``obj`` as the artist does (X in the viewport): the panel's pointer keeps the
    object alive in ``bpy.data``, outside every scene."""
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.delete()
    assert obj.name in bpy.data.objects and obj.name not in bpy.context.scene.objects


@pytest.mark.parametrize("bad", ["empty_layer", "missing_svg", "no_gp", "no_armature", "deleted_armature",
                                 "deleted_gp", "edit_mode", "gp_wrong_scale"])
def test_bad_drawing_reports_and_changes_nothing(knight, bad, tmp_path):
    s = bpy.context.scene.gesture3d
    pb = knight.pose.bones["upperarm.l"]
    pb.rotation_quaternion = (0.8, 0.6, 0.0, 0.0)
    pb.keyframe_insert("rotation_quaternion", frame=1)
    bpy.context.scene.frame_set(3)
    expected = {"empty_layer": "no strokes", "missing_svg": "does not exist", "no_gp": "No Grease Pencil",
                "no_armature": "No armature", "deleted_armature": "is not in the scene",
                "deleted_gp": "is not in the scene", "edit_mode": "Edit Mode",
                "gp_wrong_scale": "times smaller than the character"}[bad]
    if bad == "empty_layer":
        make_gp(knight, frames=(1,), empty_frames=(1,))
        s.use_current_frame = False
        s.frame = 1
    elif bad == "missing_svg":
        s.source = "SVG"
        s.svg_path = str(tmp_path / "nowhere.svg")
    elif bad == "no_gp":
        s.source = "GREASE_PENCIL"
    elif bad == "no_armature":
        make_gp(knight, frames=(1,))
        s.armature = None
    elif bad == "deleted_armature":
        make_gp(knight, frames=(1,))
        _delete(knight)
    elif bad == "deleted_gp":
        _delete(make_gp(knight, frames=(1,)))
    elif bad == "edit_mode":
        make_gp(knight, frames=(1,))
        bpy.context.view_layer.objects.active = knight
        bpy.ops.object.mode_set(mode="EDIT")
    else:  # a thumbnail sketched a twentieth of the character's size, not over it
        gp = make_gp(knight, frames=(3,))
        gp.scale = (0.05, 0.05, 0.05)
        bpy.context.view_layer.update()
    before = snapshot(knight)
    with pytest.raises(RuntimeError, match=expected):
        bpy.ops.gesture3d.pose_from_drawing()
    assert snapshot(knight) == before
    op = FakeOperator(reports=[])
    assert GESTURE3D_OT_pose_from_drawing.execute(op, bpy.context) == {"CANCELLED"}
    (level, msg), = op.reports
    assert level == {"ERROR"} and expected in msg and ":" in msg  # what is wrong: what to do
    assert snapshot(knight) == before
    assert state.lookup(bpy.context) is None


# ---------------------------------------------------------------- Previous / Next

def _with_alternatives(monkeypatch, n_alt=2):
    """Make the solver return the left arm raised as the best solution and, as alternatives,
    its left/right mirror and a depth flip (the ambiguities a drawing leaves)."""
    real = CharacterSession.solve
    made = []

    def turn(sk, deltas, bone, rot):
        d = deltas.copy()
        b = sk.index(bone)
        sub = [b]
        for i in range(sk.n_bones):
            if sk.parents[i] in sub:
                sub.append(i)
        for i in sub:
            d[i] = rot @ d[i]
        return d

    def solve(self, drawing, **kw):
        best = real(self, drawing, **kw)
        sk = self.skeleton
        best.deltas = turn(sk, best.deltas, "upperarm.l", axis_angle_to_matrix(np.array([0.0, 1.2, 0.0])))
        mirror = copy.copy(best)
        mirror.deltas = turn(sk, real(self, drawing, **kw).deltas, "upperarm.r",
                             axis_angle_to_matrix(np.array([0.0, -1.2, 0.0])))
        depth = copy.copy(best)
        depth.deltas = turn(sk, best.deltas, "upperarm.l", axis_angle_to_matrix(np.array([0.0, 0.0, 0.9])))
        best.alternatives = [mirror, depth][:n_alt]
        made[:] = [best] + best.alternatives
        return best

    monkeypatch.setattr(CharacterSession, "solve", solve)
    return made


def _expected_quat(sk, result, bone):
    quats, _ = local_pose(sk, result.deltas, result.root_translation)
    return quats[sk.index(bone)]


def test_previous_next_swaps_poses_in_place(knight, monkeypatch):
    made = _with_alternatives(monkeypatch)
    make_gp(knight, frames=(1,))
    assert not GESTURE3D_OT_cycle_poll()
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    sol = state.lookup(bpy.context)
    assert sol.count == 3 and sol.index == 0
    sk = sol.session.skeleton

    def current(bone):
        return np.array(knight.pose.bones[bone].rotation_quaternion)

    def same(q1, q2):
        return abs(abs(float(np.dot(q1, q2))) - 1.0) < 1e-5

    assert same(current("upperarm.l"), _expected_quat(sk, made[0], "upperarm.l"))
    assert GESTURE3D_OT_cycle_poll()
    assert bpy.ops.gesture3d.cycle_solution(step=1) == {"FINISHED"}
    assert sol.index == 1
    assert same(current("upperarm.r"), _expected_quat(sk, made[1], "upperarm.r"))
    assert same(current("upperarm.l"), _expected_quat(sk, made[1], "upperarm.l"))
    assert not same(current("upperarm.l"), _expected_quat(sk, made[0], "upperarm.l"))
    bpy.ops.gesture3d.cycle_solution(step=1)
    assert sol.index == 2 and same(current("upperarm.l"), _expected_quat(sk, made[2], "upperarm.l"))
    bpy.ops.gesture3d.cycle_solution(step=1)  # wraps to the best
    assert sol.index == 0 and same(current("upperarm.l"), _expected_quat(sk, made[0], "upperarm.l"))
    bpy.ops.gesture3d.cycle_solution(step=-1)
    assert sol.index == 2
    # The key at the frame is replaced, not added to.
    assert key_frames(knight, "upperarm.l") == {1}
    fc = next(f for f in fcurves(knight) if f.data_path == 'pose.bones["upperarm.l"].rotation_quaternion'
              and f.array_index == 0)
    assert len(fc.keyframe_points) == 1
    assert abs(abs(fc.keyframe_points[0].co[1]) - abs(_expected_quat(sk, made[2], "upperarm.l")[0])) < 1e-5


def GESTURE3D_OT_cycle_poll():
    return bpy.ops.gesture3d.cycle_solution.poll()


def test_single_solution_has_nothing_to_cycle(knight):
    make_gp(knight, frames=(1,))
    bpy.ops.gesture3d.pose_from_drawing()
    assert not GESTURE3D_OT_cycle_poll()


def test_cycle_survives_undo(knight, monkeypatch):
    _with_alternatives(monkeypatch, n_alt=1)
    make_gp(knight, frames=(1,))
    name = knight.name
    bpy.ops.ed.undo_push(message="start")
    bpy.ops.gesture3d.pose_from_drawing()
    bpy.ops.ed.undo_push(message="Pose from Drawing")
    bpy.ops.gesture3d.cycle_solution(step=1)
    bpy.ops.ed.undo_push(message="Next Solution")
    bpy.ops.ed.undo()  # back to the best solution; the stale armature pointer is re-bound
    assert bpy.ops.gesture3d.cycle_solution(step=1) == {"FINISHED"}
    assert bpy.data.objects[name].animation_data is not None


def test_cycle_survives_undo_and_redo(knight, monkeypatch):
    """Undo then redo replaces the scene: the kept session finds its scene again by name,
    and Next Solution still swaps the pose in place."""
    _with_alternatives(monkeypatch, n_alt=1)
    make_gp(knight, frames=(1,))
    bpy.ops.ed.undo_push(message="start")
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Pose from Drawing")
    assert bpy.ops.ed.undo() == {"FINISHED"} and bpy.ops.ed.redo() == {"FINISHED"}
    assert bpy.ops.gesture3d.cycle_solution(step=1) == {"FINISHED"}
    assert state.lookup(bpy.context).index == 1


# ---------------------------------------------------------------- overlay

def test_overlay_toggle_and_geometry(knight, monkeypatch):
    make_gp(knight, frames=(1,))
    s = bpy.context.scene.gesture3d
    real = CharacterSession.solve

    def solve(self, drawing, **kw):
        r = real(self, drawing, **kw)
        r.matched_segments = {"hips": [(0, 0, 1)], "upperarm.l": [(1, 0, 1)], "ghost": [(99, 0, 3)]}
        return r

    monkeypatch.setattr(CharacterSession, "solve", solve)
    bpy.ops.gesture3d.pose_from_drawing()
    assert not overlay.is_enabled()
    s.show_overlay = True
    assert overlay.is_enabled()
    geo = overlay.current_geometry(bpy.context)
    sol = state.lookup(bpy.context)
    j = sol.session.graph.n_joints
    assert geo["joints"].shape == (j, 3)
    assert geo["bones"].shape == (2 * (j - 1), 3)
    # Front view, scale 1, offset 0: world x = u, z = -v.
    assert np.allclose(geo["joints"][:, 0], sol.current.joints_2d[:, 0])
    assert np.allclose(geo["joints"][:, 2], -sol.current.joints_2d[:, 1])
    assert len(geo["matched"]) == 2  # the stroke index 99 does not exist and is skipped
    (pts, colour), _ = geo["matched"]
    assert pts.shape == (2, 3) and len(colour) == 4
    s.show_overlay = False
    assert not overlay.is_enabled()


# ---------------------------------------------------------------- storyboard

def test_grease_pencil_keyframes_become_pose_keys(knight):
    make_gp(knight, frames=(1, 5, 9))
    assert bpy.ops.gesture3d.pose_all_frames() == {"FINISHED"}
    for bone in ("hips", "upperarm.l", "lowerleg.r"):
        assert key_frames(knight, bone) == {1, 5, 9}
    assert {k[1] for k in state.SOLUTIONS} == {1, 5, 9}


def _write_svgs(folder, names):
    for i, n in enumerate(names):
        (folder / n).write_text(
            '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 200">'
            f'<path d="M50 10 L50 100 L{30 + i} 190 M50 100 L70 190 M20 50 L80 50" '
            'stroke="black" fill="none"/></svg>')


def test_svg_folder_storyboard_keys_start_plus_step(knight, tmp_path):
    _write_svgs(tmp_path, ["b.svg", "a.svg", "c.svg"])
    (tmp_path / "notes.txt").write_text("not a drawing")
    s = bpy.context.scene.gesture3d
    s.source, s.svg_folder, s.start_frame, s.frame_step = "SVG", str(tmp_path), 10, 5
    job = StoryboardJob(bpy.context, s)
    assert [os.path.basename(p) for p, _ in job.items] == ["a.svg", "b.svg", "c.svg"]
    assert [f for _, f in job.items] == [10, 15, 20]
    assert bpy.ops.gesture3d.pose_all_frames() == {"FINISHED"}
    assert key_frames(knight, "hips") == {10, 15, 20}


def test_storyboard_escape_keeps_keys_made(knight):
    make_gp(knight, frames=(1, 5, 9))
    job = StoryboardJob(bpy.context, bpy.context.scene.gesture3d)
    assert job.handle_event("MOUSEMOVE") == "PASS"
    assert job.handle_event("TIMER") == "STEP"
    assert job.handle_event("ESC") == "CANCEL"
    assert key_frames(knight, "hips") == {1}
    level, msg = job.summary(cancelled=True)
    assert level == "WARNING" and "1 of 3" in msg and "kept" in msg
    # The operator's modal handler does the same with real events.
    fake = _modal_fake()
    ev = types.SimpleNamespace
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev(type="TIMER", value="NOTHING")) == {"RUNNING_MODAL"}
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev(type="TIMER", value="NOTHING")) == {"RUNNING_MODAL"}
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev(type="ESC", value="PRESS")) == {"FINISHED"}
    assert key_frames(knight, "hips") == {1, 5}
    assert fake.reports[-1][0] == {"WARNING"}


def test_storyboard_runs_to_the_end_modally(knight):
    make_gp(knight, frames=(2, 4))
    fake = _modal_fake()
    ev = types.SimpleNamespace(type="TIMER", value="NOTHING")
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev) == {"RUNNING_MODAL"}
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev) == {"FINISHED"}
    assert fake.reports[-1][0] == {"INFO"} and "2 of 2" in fake.reports[-1][1]


def test_reports_name_the_limbs_left_out_of_the_drawing(knight):
    """The operator's INFO line and the storyboard's summary say which limbs the drawing
    left out (the fit left them at their bind bend); nothing is added when none were."""
    from gesture3d_addon.core.pipeline import PoseResult
    from gesture3d_addon.ui.operators import describe
    res = PoseResult("gesture3d_fit", 0.01, np.zeros(2), np.zeros((1, 3, 3)), np.zeros(3), np.zeros((1, 2)))
    data = {"posing_bones": ["hips"]}
    assert "bind bend" not in describe(res, data, "Rig", 1, 0.5)
    assert "scale" not in describe(res, data, "Rig", 1, 0.5)
    assert "(gesture3d_fit), scale 0.01 found by Auto Scale (now in Scale: untick Auto Scale to keep it) in 0.50 s" in describe(res, data, "Rig", 1, 0.5, scale_found=True)
    res.undrawn_bones = ["upperleg.l", "upperleg.r"]
    line = describe(res, data, "Rig", 1, 0.5)
    assert line.endswith("; no strokes of their own: upperleg.l, upperleg.r, left at the bind bend"), line
    make_gp(knight, frames=(2,))
    job = StoryboardJob(bpy.context, bpy.context.scene.gesture3d)
    assert job.handle_event("TIMER") == "DONE"
    level, msg = job.summary()
    assert level == "INFO" and "bind bend" not in msg
    job.undrawn.append((2, ["lowerarm.l"]))
    level, msg = job.summary()
    assert level == "INFO" and "1 frame(s) (frame 2: lowerarm.l) limbs with no strokes of their own" in msg, msg


def test_storyboard_bad_frame_is_reported_others_posed(knight):
    make_gp(knight, frames=(1, 5, 9), empty_frames=(5,))
    fake = FakeOperator(reports=[], _timer=None)
    assert GESTURE3D_OT_pose_all_frames.execute(_storyboard_fake(fake), bpy.context) == {"FINISHED"}
    level, msg = fake.reports[-1]
    assert level == {"WARNING"} and "2 of 3" in msg and "frame 5" in msg
    assert key_frames(knight, "hips") == {1, 9}


def test_storyboard_without_keyframes_cancels(knight):
    s = bpy.context.scene.gesture3d
    data = new_gp_data("Empty")
    obj = bpy.data.objects.new("Empty", data)
    bpy.context.scene.collection.objects.link(obj)
    data.layers.new("Poses")
    s.grease_pencil = obj
    before = snapshot(knight)
    with pytest.raises(RuntimeError, match="no keyframes"):
        bpy.ops.gesture3d.pose_all_frames()
    assert snapshot(knight) == before


def _modal_fake():
    """A stand-in for a running Pose All Frames operator: its job started on the panel's
    settings, its reports recorded, ``_finish`` the operator's own."""
    fake = FakeOperator(reports=[], _timer=None)
    fake._job = StoryboardJob(bpy.context, bpy.context.scene.gesture3d)
    fake._finish = lambda ctx, cancelled=False: GESTURE3D_OT_pose_all_frames._finish(fake, ctx, cancelled)
    return fake


def _storyboard_fake(fake):
    fake._start = lambda ctx: GESTURE3D_OT_pose_all_frames._start(fake, ctx)
    fake._finish = lambda ctx, cancelled=False: GESTURE3D_OT_pose_all_frames._finish(fake, ctx, cancelled)
    return fake


def test_wrong_svg_scale_says_which_way_it_is_off(knight):
    """A given scale 18 times the fitting one blows the drawing up to 18 times the
    character's size: the report says the character comes out smaller than the drawing."""
    s = bpy.context.scene.gesture3d
    s.source, s.svg_path = "SVG", os.path.join(ROOT, "examples", "knight_throw.svg")
    s.auto_scale = False
    for scale, size in ((0.1, "smaller"), (0.0001, "larger")):
        s.scale = scale
        op = FakeOperator(reports=[])
        assert GESTURE3D_OT_pose_from_drawing.execute(op, bpy.context) == {"CANCELLED"}
        (level, msg), = op.reports
        assert level == {"ERROR"} and f"makes the character" in msg and f"times {size} than the drawing" in msg, msg


def test_storyboard_with_no_drawing_posable_is_an_error(knight, tmp_path):
    (tmp_path / "a.svg").write_text("<svg><path d='M0 0 L 10 10'></svg")
    s = bpy.context.scene.gesture3d
    s.source, s.svg_folder = "SVG", str(tmp_path)
    before = snapshot(knight)
    with pytest.raises(RuntimeError, match="0 of 1 frames.*not well-formed"):
        bpy.ops.gesture3d.pose_all_frames()
    assert snapshot(knight) == before


def test_storyboard_on_a_deleted_armature_is_an_error(knight):
    make_gp(knight, frames=(1, 5))
    _delete(knight)
    before = snapshot(knight)
    with pytest.raises(RuntimeError, match="is not in the scene"):
        bpy.ops.gesture3d.pose_all_frames()
    assert snapshot(knight) == before


def test_undo_of_next_solution_keeps_the_panel_and_previous_in_step(knight, monkeypatch):
    """Ctrl+Z after Next puts solution 1 back on the rig: the panel says solution 1 again
    and Previous goes to the last one (it did nothing before: the index stayed at 2)."""
    made = _with_alternatives(monkeypatch, n_alt=2)
    make_gp(knight, frames=(1,))
    name = knight.name
    bpy.ops.ed.undo_push(message="start")
    bpy.ops.gesture3d.pose_from_drawing()
    bpy.ops.ed.undo_push(message="Pose from Drawing")
    sk = state.lookup(bpy.context).session.skeleton
    bpy.ops.gesture3d.cycle_solution(step=1)
    bpy.ops.ed.undo_push(message="Next Solution")
    assert state.lookup(bpy.context).index == 1
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert state.lookup(bpy.context).index == 0

    def on_rig(result):
        q = np.array(bpy.data.objects[name].pose.bones["upperarm.l"].rotation_quaternion)
        return abs(abs(float(np.dot(q, _expected_quat(sk, result, "upperarm.l")))) - 1.0) < 1e-5

    assert on_rig(made[0])
    assert bpy.ops.gesture3d.cycle_solution(step=-1) == {"FINISHED"}
    assert state.lookup(bpy.context).index == 2 and on_rig(made[2])
    bpy.ops.ed.undo_push(message="Previous Solution")
    # Undoing the pose itself leaves no solutions to pick from at that frame.
    assert bpy.ops.ed.undo() == {"FINISHED"} and bpy.ops.ed.undo() == {"FINISHED"}
    assert bpy.data.objects[name].animation_data is None or not key_frames(bpy.data.objects[name], "upperarm.l")
    assert state.lookup(bpy.context) is None and not bpy.ops.gesture3d.cycle_solution.poll()
    # ... and the panel says so, not that no pose was made
    from gesture3d_addon.ui.panels import GESTURE3D_PT_solutions
    from test_ui_panel import FakeLayout
    log = []
    GESTURE3D_PT_solutions.draw(types.SimpleNamespace(layout=FakeLayout(log)), bpy.context)
    assert ("label", "No solutions kept for the pose on the rig") in log, log
    state.clear()
    log = []
    GESTURE3D_PT_solutions.draw(types.SimpleNamespace(layout=FakeLayout(log)), bpy.context)
    assert ("label", "No pose made in this session yet") in log, log


@pytest.mark.parametrize("gone, says", [("armature", "Armature 'Rig_Medium'"),
                                         ("grease_pencil", "Grease Pencil object 'Storyboard'")])
def test_storyboard_stops_when_its_objects_go_during_the_run(knight, gone, says):
    """The modal run gives the event loop a turn between drawings: a rig, or the drawings'
    Grease Pencil object, deleted meanwhile ends the run with an ERROR that keeps the keys
    made, instead of a KeyError that leaves the timer and progress bar behind (or a failure
    for every drawing left)."""
    gp = make_gp(knight, frames=(1, 5, 9))
    fake = _modal_fake()
    ev = types.SimpleNamespace(type="TIMER", value="NOTHING")
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev) == {"RUNNING_MODAL"}
    _delete(knight if gone == "armature" else gp)
    assert GESTURE3D_OT_pose_all_frames.modal(fake, bpy.context, ev) == {"FINISHED"}
    (level, msg), = fake.reports
    assert level == {"ERROR"} and msg.startswith(f"Stopped at frame 5: {says}") and "deleted?" in msg \
        and "1 of 3" in msg and "kept" in msg, msg
    assert key_frames(knight, "hips") == {1}


def test_storyboard_internal_error_ends_the_run_and_keeps_the_keys(knight, monkeypatch):
    from gesture3d_addon.ui import storyboard
    make_gp(knight, frames=(1, 5, 9))
    real, calls = storyboard.solve, []

    def solve_then_break(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("a bug")
        return real(*args, **kwargs)
    monkeypatch.setattr(storyboard, "solve", solve_then_break)
    with pytest.raises(RuntimeError, match=r"Stopped at frame 5: internal error \(RuntimeError: a bug\).*1 of 3"):
        bpy.ops.gesture3d.pose_all_frames()
    assert key_frames(knight, "hips") == {1} and len(calls) == 2


def test_storyboard_holds_back_undo_while_it_runs(knight):
    """Ctrl+Z (or Cmd+Z, Ctrl+Shift+Z) during a modal run is swallowed: an undo would load
    another scene under the run; other keys still pass through to the viewport."""
    make_gp(knight, frames=(1, 5))
    fake = _modal_fake()
    ev = types.SimpleNamespace
    modal = GESTURE3D_OT_pose_all_frames.modal
    assert modal(fake, bpy.context, ev(type="TIMER", value="NOTHING")) == {"RUNNING_MODAL"}
    for keys in (dict(ctrl=True), dict(oskey=True), dict(ctrl=True, shift=True)):
        assert modal(fake, bpy.context, ev(type="Z", value="PRESS", **keys)) == {"RUNNING_MODAL"}
    assert modal(fake, bpy.context, ev(type="Z", value="PRESS", ctrl=False)) == {"PASS_THROUGH"}
    assert modal(fake, bpy.context, ev(type="MIDDLEMOUSE", value="PRESS", ctrl=True)) == {"PASS_THROUGH"}
    assert fake._job.index == 1 and key_frames(knight, "hips") == {1}
    assert modal(fake, bpy.context, ev(type="TIMER", value="NOTHING")) == {"FINISHED"}
    assert key_frames(knight, "hips") == {1, 5}


def _turning_camera(turn_deg=30.0, frames=(1, 5)):
    """An orthographic scene camera facing the character at ``frames[0]`` and turned
    ``turn_deg`` about the vertical, around it, at ``frames[1]`` (keyed)."""
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    cam.data.type = "ORTHO"
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    for f, deg in zip(frames, (0.0, turn_deg)):
        a = np.radians(deg)
        cam.location = (10.0 * np.sin(a), -10.0 * np.cos(a), 1.0)
        cam.rotation_euler = (np.pi / 2, 0.0, a)
        cam.keyframe_insert("location", frame=f)
        cam.keyframe_insert("rotation_euler", frame=f)
    bpy.context.scene.frame_set(frames[0])
    return cam


def _view_at(cam, frame):
    from gesture3d_addon.blender.grease_pencil import view_from_world
    from gesture3d_addon.blender.session import scene_at_frame
    with scene_at_frame(bpy.context.scene, frame):
        return view_from_world(cam)


def test_grease_pencil_is_seen_through_the_camera_of_its_own_frame(knight):
    """A camera keyed to turn between the storyboard's drawings: each drawing is read, and
    the rig seen, through the camera as it stands at the drawing's frame, as posing that
    frame alone with the scene there does; each frame keeps its own view."""
    cam = _turning_camera(30.0, frames=(1, 5))
    make_gp(knight, frames=(1, 5))
    front, turned = _view_at(cam, 1), _view_at(cam, 5)
    assert not np.allclose(front, turned, atol=1e-3)
    assert bpy.ops.gesture3d.pose_all_frames() == {"FINISHED"}
    sols = {f: state.SOLUTIONS[(knight.name, f)] for f in (1, 5)}
    assert np.allclose(sols[1].view_from_world, front, atol=1e-9)
    assert np.allclose(sols[5].view_from_world, turned, atol=1e-9)
    assert sols[1].session is not sols[5].session
    from_storyboard = sols[5].current.root_translation.copy()
    # the same frame posed alone, the scene standing at it
    bpy.context.scene.frame_set(5)
    s = bpy.context.scene.gesture3d
    s.use_current_frame = True
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    alone = state.SOLUTIONS[(knight.name, 5)]
    assert np.allclose(alone.view_from_world, turned, atol=1e-9)
    assert np.allclose(alone.current.root_translation, from_storyboard, atol=1e-9)
    # ... and posed at frame 5 from frame 1: the camera of frame 5 again, the scene kept at 1
    bpy.context.scene.frame_set(1)
    s.use_current_frame, s.frame = False, 5
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    again = state.SOLUTIONS[(knight.name, 5)]
    assert np.allclose(again.view_from_world, turned, atol=1e-9)
    assert np.allclose(again.current.root_translation, from_storyboard, atol=1e-9)


def test_auto_scale_puts_the_scale_it_found_in_scale(knight, tmp_path):
    """An SVG posed with Auto Scale: the INFO line gives the scale found and the panel's
    Scale holds it, so unticking Auto Scale keeps it for drawings made at that size; a
    given scale is left as it is."""
    _write_svgs(tmp_path, ["a.svg"])
    s = bpy.context.scene.gesture3d
    s.source, s.svg_path, s.auto_scale, s.scale = "SVG", str(tmp_path / "a.svg"), True, 0.5
    op = FakeOperator(reports=[])
    assert GESTURE3D_OT_pose_from_drawing.execute(op, bpy.context) == {"FINISHED"}
    found = state.lookup(bpy.context).current.scale
    assert found != 0.5 and s.scale == pytest.approx(found, rel=1e-6)
    (level, msg), = op.reports
    assert level == {"INFO"} and f"scale {found:.4g} found by Auto Scale" in msg, msg
    s.auto_scale, s.scale = False, 0.02
    op = FakeOperator(reports=[])
    assert GESTURE3D_OT_pose_from_drawing.execute(op, bpy.context) == {"FINISHED"}
    assert s.scale == pytest.approx(0.02) and state.lookup(bpy.context).current.scale == pytest.approx(0.02)
    assert "found by Auto Scale" not in op.reports[0][1]


@pytest.fixture
def frame_changes(knight):
    """The frames the scene is evaluated at from here on, one per ``frame_set``, in order."""
    seen = []

    def changed(scene, *_):
        seen.append(scene.frame_current)

    bpy.app.handlers.frame_change_post.append(changed)
    yield seen
    bpy.app.handlers.frame_change_post.remove(changed)


def test_posing_another_frame_goes_there_once(knight, frame_changes):
    """Pose from Drawing onto a frame other than the current one evaluates the scene once, at
    that frame (the drawing read, the rig seen and the pose keyed there) and stays there; a
    drawing that cannot be posed takes the scene back to where it was and changes nothing."""
    make_gp(knight, frames=(1, 5, 9), empty_frames=(9,))
    scene, s = bpy.context.scene, bpy.context.scene.gesture3d
    scene.frame_set(1)
    frame_changes.clear()
    s.use_current_frame, s.frame = False, 5
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    assert frame_changes == [5] and scene.frame_current == 5
    assert key_frames(knight, "hips") == {5}
    posed = state.SOLUTIONS[(knight.name, 5)].current
    # the same drawing posed with the scene already there: the same pose, no frame change
    frame_changes.clear()
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    assert frame_changes == []
    assert np.allclose(state.SOLUTIONS[(knight.name, 5)].current.root_translation, posed.root_translation)
    # frame 9's drawing is empty: the error, and the scene back at frame 5 as it was
    before = snapshot(knight)
    s.frame = 9
    with pytest.raises(RuntimeError, match="empty|no strokes|nothing"):
        bpy.ops.gesture3d.pose_from_drawing()
    assert frame_changes == [9, 5]
    assert snapshot(knight) == before


def test_storyboard_goes_to_each_drawing_frame_once(knight, frame_changes):
    """Pose All Frames evaluates the scene once per drawing, at the drawing's frame (none for
    the one on the current frame)."""
    make_gp(knight, frames=(1, 5, 9))
    bpy.context.scene.frame_set(1)
    frame_changes.clear()
    assert bpy.ops.gesture3d.pose_all_frames() == {"FINISHED"}
    assert frame_changes == [5, 9]
    assert key_frames(knight, "hips") == {1, 5, 9}


def test_a_session_poses_in_its_own_scene(knight):
    """A session made for a scene that is not the context's (a storyboard run while the
    window shows another scene) evaluates and keys the rig in its own scene, through a view
    layer that shows it: the frame moves there, the context's scene stays where it is."""
    from gesture3d_addon.core.svg_reader import read_svg
    shown = bpy.context.scene
    own = bpy.data.scenes.new("Own")
    character = bpy.data.collections.new("Character")
    own.collection.children.link(character)
    for o in [knight, *knight.children]:
        character.objects.link(o)
    # its first view layer leaves the character out; the second ("Shot") shows it
    own.view_layers.new("Shot")
    own.view_layers[0].layer_collection.children["Character"].exclude = True
    shown.frame_set(3)
    session = CharacterSession(knight, scene=own)
    assert session.scene == own
    drawing = read_svg(os.path.join(ROOT, "examples", "knight_throw.svg"))
    data = session.pose(drawing, scale=0.0051, frame=7, method="bind")
    assert own.frame_current == 7 and shown.frame_current == 3
    assert key_frames(knight, "hips") == {7}
    # a pose away from the bind pose, read back as that scene's Shot layer evaluates it
    sk = session.skeleton
    result = copy.copy(session.last_result)
    result.deltas = result.deltas.copy()
    arm_bones = [sk.index("upperarm.l")]
    arm_bones += [b for b in range(sk.n_bones) if sk.parents[b] in arm_bones]
    result.deltas[arm_bones] = axis_angle_to_matrix(np.array([0.0, 0.0, 1.2])) @ result.deltas[arm_bones]
    data = session.apply(result, frame=7)
    assert session.last_pose_gap[0] < 1e-4 and session.constraint_warning() is None
    # the §3 joints are the rig as its own scene evaluates it, at the solved pose
    heads, _ = forward_kinematics(sk, result.deltas, result.root_translation)
    assert np.allclose(data["joints"]["hand.l"]["head_3d"], heads[sk.index("hand.l")], atol=1e-5)


@pytest.mark.parametrize("follow", [True, False])
def test_storyboard_starts_each_fit_from_the_pose_before(knight, monkeypatch, follow):
    """One Sequence (on by default): each drawing after the first is solved with
    the last posed drawing's result and the skeleton it was solved over (its own camera
    view: the camera turns between the drawings) as a start; a drawing that fails leaves
    the last posed one as the next one's start. Off: each drawing is solved alone."""
    assert bpy.context.scene.gesture3d.sequence
    _turning_camera(30.0, frames=(1, 13))
    make_gp(knight, frames=(1, 5, 9, 13), empty_frames=(9,))
    bpy.context.scene.gesture3d.sequence = follow
    real = CharacterSession.solve
    calls = []

    def solve(self, drawing, **kw):
        result = real(self, drawing, **kw)
        calls.append((kw.get("frame"), kw.get("previous"), result, self.skeleton))
        return result

    monkeypatch.setattr(CharacterSession, "solve", solve)
    assert bpy.ops.gesture3d.pose_all_frames() == {"FINISHED"}
    frames = [c[0] for c in calls]
    assert frames == [1, 5, 13]                 # frame 9's drawing is empty: not solved
    previous = {c[0]: c[1] for c in calls}
    results = {c[0]: c[2] for c in calls}
    skeletons = {c[0]: c[3] for c in calls}
    # each drawing seen through the camera of its own frame: three skeletons, three views
    views = [skeletons[f].view_from_armature[:3, :3] for f in frames]
    assert not np.allclose(views[0], views[1], atol=1e-3) and not np.allclose(views[1], views[2], atol=1e-3)
    assert previous[1] is None
    if follow:
        assert previous[5][0] is results[1] and previous[5][1] is skeletons[1]
        assert previous[13][0] is results[5] and previous[13][1] is skeletons[5]
    else:
        assert previous[5] is None and previous[13] is None


@pytest.mark.parametrize("sequence", [True, False])
def test_svg_storyboard_at_auto_scale_finds_one_scale(knight, tmp_path, monkeypatch, sequence):
    """An SVG storyboard at Auto Scale with the default method, One Sequence on: a timer
    step probes each drawing, then each is posed at the median scale, but one probed more
    than 10% off finds its own from its probe (not probed again); the progress counts both
    phases and the report gives the scale. Off: no probes, each drawing at Auto Scale on its
    own. (The probe and the solve are stand-ins: the scales and probes passed are what is
    tested.)"""
    from conftest import stand_in_probes_and_solves
    from gesture3d_addon.core.pipeline import DEFAULT_METHOD
    _write_svgs(tmp_path, ["a.svg", "b.svg", "c.svg"])
    s = bpy.context.scene.gesture3d
    s.source, s.svg_folder, s.auto_scale, s.method, s.sequence = "SVG", str(tmp_path), True, DEFAULT_METHOD, sequence
    given = []
    scales = stand_in_probes_and_solves(monkeypatch, [0.0200, 0.0300, 0.0210], 0.02, 0.02, given)
    job = StoryboardJob(bpy.context, s)
    assert job.steps == (6 if sequence else 3)
    while job.step():
        assert job.steps_done <= job.steps
    assert job.steps_done == job.steps and job.done == [1, 2, 3]
    level, msg = job.summary()
    if sequence:
        assert scales == [0.021, "auto", 0.021]          # the median of 0.020, 0.030, 0.021
        assert given == [None, (0.02, 0.03, 0.25), None]
        assert ("scale 0.021 found by Auto Scale for the drawings, now in Scale (1 drawn at another "
                "size found their own)") in msg, msg
        assert s.scale == pytest.approx(0.021)
    else:
        assert scales == ["auto"] * 3 and given == [None] * 3 and "found by Auto Scale" not in msg


def test_svg_storyboard_probes_each_drawing_where_the_rig_stands_at_its_frame(knight, tmp_path, monkeypatch):
    """The storyboard's probes see the rig as each drawing's solve will: at the drawing's
    frame (object animation scales it 1 -> 2 over frames 1-3); an internal error while
    probing stops the run at the drawing being probed."""
    from gesture3d_addon.core import pipeline
    from gesture3d_addon.core.pipeline import DEFAULT_METHOD
    _write_svgs(tmp_path, ["a.svg", "b.svg", "c.svg"])
    s = bpy.context.scene.gesture3d
    s.source, s.svg_folder, s.auto_scale, s.method = "SVG", str(tmp_path), True, DEFAULT_METHOD
    knight.scale = (1.0, 1.0, 1.0)
    knight.keyframe_insert("scale", frame=1)
    knight.scale = (2.0, 2.0, 2.0)
    knight.keyframe_insert("scale", frame=3)
    bpy.context.scene.frame_set(1)
    heights = []

    def probe(sk, drawing, graph):
        heights.append(float(np.ptp(sk.vertices[:, 2])))
        if len(heights) == 2 and fail:
            raise RuntimeError("the probe broke")
        return (0.02, 0.02, 0.0)

    monkeypatch.setattr(pipeline, "sequence_probe", probe)
    fail = False
    job = StoryboardJob(bpy.context, s)
    for _ in range(3):
        job.step()
    assert heights[1] == pytest.approx(1.5 * heights[0], rel=1e-3)
    assert heights[2] == pytest.approx(2.0 * heights[0], rel=1e-3)
    assert job.scales == [0.02] * 3
    from gesture3d_addon.ui.storyboard import guarded_step
    heights.clear()
    fail = True
    job = StoryboardJob(bpy.context, s)
    while guarded_step(job):
        pass
    assert job.stopped[0] == 2 and "the probe broke" in job.stopped[1] and not job.done


def test_svg_storyboard_stops_when_the_rig_goes_while_it_finds_the_scale(knight, tmp_path, monkeypatch):
    """The probe phase also gives the event loop a turn between drawings: the rig deleted
    meanwhile stops the run at the drawing to be probed, with the panel's message, and
    nothing is keyed."""
    from conftest import stand_in_probes_and_solves
    from gesture3d_addon.core.pipeline import DEFAULT_METHOD
    _write_svgs(tmp_path, ["a.svg", "b.svg", "c.svg"])
    s = bpy.context.scene.gesture3d
    s.source, s.svg_folder, s.auto_scale, s.method = "SVG", str(tmp_path), True, DEFAULT_METHOD
    stand_in_probes_and_solves(monkeypatch, [0.02, 0.02, 0.02], 0.02, 0.02)
    job = StoryboardJob(bpy.context, s)
    assert job.step() and job.to_probe == [1, 2]
    _delete(knight)
    assert not job.step()
    frame, why = job.stopped
    assert frame == 2 and why.startswith("Armature 'Rig_Medium'") and not job.done
    level, msg = job.summary()
    assert level == "ERROR" and msg.startswith("Stopped at frame 2")
