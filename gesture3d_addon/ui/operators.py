"""Operators: thin wrappers over :class:`..blender.session.CharacterSession`.

* ``gesture3d.pose_from_drawing`` — solve the chosen drawing and key the pose (one undo step);
* ``gesture3d.draw_here`` — a Grease Pencil object facing the camera (or the Front view) in
  front of the character, in Draw mode;
* ``gesture3d.cycle_solution`` — Previous/Next of the solver's ranked solutions, in place.

The storyboard operator lives in :mod:`.storyboard`.
"""
import math
import time

import bpy
import numpy as np
from bpy.props import IntProperty
from mathutils import Matrix, Vector

from ..core.errors import Gesture3DInputError, Gesture3DScaleError
from ..core.svg_reader import read_svg
from . import state


def settings_drawing(scene, settings, frame=None, svg_path=None):
    """The drawing chosen in ``settings``: ``(drawing, scale, anchor, view_from_world)``.

    A Grease Pencil drawing is read as the scene stands at ``frame`` (None: the current
    frame): the scene's camera then (markers may switch it), where it and the strokes are
    then, the armature's depth then. ``svg_path``: this SVG file instead of the panel's."""
    from ..blender.grease_pencil import drawing_from_grease_pencil, view_from_world
    from ..blender.session import scene_at_frame
    if settings.source == "SVG":
        if svg_path is None:
            if not settings.svg_path:
                raise Gesture3DInputError("No SVG file chosen: pick the drawing's SVG file in the Gesture3D panel.")
            svg_path = bpy.path.abspath(settings.svg_path)
        return read_svg(svg_path), svg_scale(settings), "ground", None
    gp = require_grease_pencil(settings)
    with scene_at_frame(scene, frame):
        camera = scene.camera
        arm = settings.armature
        depth = arm.matrix_world.translation[:] if arm is not None else None
        drawing = drawing_from_grease_pencil(gp, settings.layer or None, frame, camera, depth)
        return drawing, 1.0, "drawing", view_from_world(camera)


def method(settings) -> str:
    """The chosen solve method, or the pipeline's default when the choice is unknown."""
    from ..core.pipeline import DEFAULT_METHOD, METHODS
    m = settings.method
    return m if m in METHODS else DEFAULT_METHOD


def solve(session, settings, drawing, scale, anchor, frame=None, previous=None, scale_probe=None):
    """``session.solve`` with the panel's method and number of alternatives, for the rig where
    it stands at ``frame`` (None: the current frame); ``previous``: the last drawing posed
    before's ``(result, skeleton)``, a start of the fit; ``scale_probe``: the drawing's
    probe at Auto Scale, made already (``session.probe_scale``)."""
    try:
        return session.solve(drawing, scale=scale, method=method(settings), anchor=anchor,
                             n_alternatives=int(settings.alternatives), frame=frame, previous=previous,
                             scale_probe=scale_probe)
    except Gesture3DScaleError as exc:
        if settings.source == "SVG":
            raise
        # Grease Pencil strokes are in scene units: there is no scale to set, the drawing is off
        size = "smaller" if exc.character_larger else "larger"
        raise Gesture3DInputError(
            f"The drawing {drawing.source} is {exc.factor:.0f} times {size} than the character "
            f"'{session.armature.name}': draw the figure over the character at its size (or scale the "
            f"Grease Pencil object to fit it).") from None


def svg_scale(settings):
    return "auto" if settings.auto_scale else settings.scale


def require_armature(settings):
    """The chosen armature, in the settings' scene and out of Edit Mode (an input error otherwise)."""
    arm = settings.armature
    if arm is None:
        raise Gesture3DInputError("No armature chosen: pick the character's armature in the Gesture3D panel.")
    if arm.name not in bpy.data.objects:
        raise Gesture3DInputError(f"Armature '{arm.name}' is no longer in the file: pick the character's armature again.")
    _require_in_scene(settings, arm, "Armature", "the character's armature")
    if arm.mode == "EDIT":
        raise Gesture3DInputError(
            f"Armature '{arm.name}' is in Edit Mode: switch to Object or Pose Mode (Tab), then pose again.")
    return arm


def require_grease_pencil(settings):
    """The chosen Grease Pencil object, in the settings' scene (an input error otherwise)."""
    gp = settings.grease_pencil
    if gp is None:
        raise Gesture3DInputError("No Grease Pencil object chosen: pick one in the Gesture3D panel, or press Draw Here.")
    _require_in_scene(settings, gp, "Grease Pencil object", "the drawing")
    return gp


def _require_in_scene(settings, obj, kind, what):
    # A deleted object the panel still points to lives on in bpy.data, outside every scene:
    # posing it (or from it) would key an invisible rig.
    scene = settings.id_data
    if scene not in obj.users_scene:
        raise Gesture3DInputError(
            f"{kind} '{obj.name}' is not in the scene '{scene.name}' (deleted?): pick {what} again in the Gesture3D panel.")


def target_frame(context, settings):
    return context.scene.frame_current if settings.use_current_frame else settings.frame


def describe(result, data, armature_name, frame, seconds, scale_found=False) -> str:
    """The one INFO line of a pose: bones posed, method, the scale when Auto Scale found it
    (``scale_found``: to type in for drawings made at that size), coverage, time, solutions,
    and the limbs that explain no strokes (left at their bind bend)."""
    label = " with the bind baseline" if result.is_baseline else f" ({result.method})"
    if scale_found:
        label += f", scale {result.scale:.4g} found by Auto Scale (now in Scale: untick Auto Scale to keep it)"
    cov = getattr(result, "coverage", float("nan"))
    cov_txt = f", drawing coverage {cov:.0%}" if cov == cov else ""
    n_alt = len(getattr(result, "alternatives", None) or [])
    alt_txt = f", {n_alt + 1} solutions (Previous/Next to pick)" if n_alt else ""
    return (f"Posed {len(data['posing_bones'])} bones of '{armature_name}' at frame {frame}{label}"
            f"{cov_txt}{alt_txt} in {seconds:.2f} s{result.undrawn_note()}")


class GESTURE3D_OT_pose_from_drawing(bpy.types.Operator):
    """Pose the armature from the drawing and key it at the target frame"""
    bl_idname = "gesture3d.pose_from_drawing"
    bl_label = "Pose from Drawing"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return getattr(context.scene, "gesture3d", None) is not None

    def execute(self, context):
        from ..blender.session import CharacterSession, scene_at_frame
        from . import overlay
        scene = context.scene
        settings = scene.gesture3d
        wm = context.window_manager
        t0 = time.perf_counter()
        wm.progress_begin(0, 4)
        try:
            arm = require_armature(settings)
            frame = target_frame(context, settings)
            # the scene goes to the target frame once (the drawing is read, the rig seen and
            # the pose keyed there), and back where it was when the pose fails
            with scene_at_frame(scene, frame, keep=True):
                drawing, scale, anchor, view = settings_drawing(scene, settings, frame)
                wm.progress_update(1)
                session = CharacterSession(arm, view_from_world=view, scene=scene)
                wm.progress_update(2)
                result = solve(session, settings, drawing, scale, anchor, frame)
                wm.progress_update(3)
                data = session.apply(result, frame=frame)
                wm.progress_update(4)
        except Gesture3DInputError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        state.remember(arm.name, frame, result, session, drawing, view)
        if scale == "auto":
            settings.scale = result.scale   # shown under Auto Scale: untick it to keep this one
        overlay.refresh(context)
        self.report({"INFO"}, describe(result, data, arm.name, frame, time.perf_counter() - t0,
                                       scale_found=scale == "auto"))
        warning = session.constraint_warning()
        if warning:
            self.report({"WARNING"}, warning)
        return {"FINISHED"}


class GESTURE3D_OT_cycle_solution(bpy.types.Operator):
    """Swap the pose for the solver's next (or previous) ranked solution, in place"""
    bl_idname = "gesture3d.cycle_solution"
    bl_label = "Next Solution"
    bl_options = {"REGISTER", "UNDO"}

    step: IntProperty(name="Step", default=1, description="+1: next solution, -1: previous")

    @classmethod
    def description(cls, context, properties):
        return ("Swap the pose for the solver's previous solution" if properties.step < 0
                else "Swap the pose for the solver's next solution")

    @classmethod
    def poll(cls, context):
        sol = state.lookup(context)
        return sol is not None and sol.count > 1 and sol.armature() is not None

    def execute(self, context):
        from . import overlay
        sol = state.lookup(context)
        if sol is None or sol.count < 2:
            self.report({"ERROR"}, "This pose has a single solution: nothing to pick from.")
            return {"CANCELLED"}
        session = sol.bound_session()
        if session is None:
            self.report({"ERROR"}, f"Armature '{sol.armature_name}' is gone: pose it from the drawing again.")
            return {"CANCELLED"}
        sol.index = (sol.index + self.step) % sol.count
        session.apply(sol.current, frame=sol.frame)
        overlay.refresh(context)
        self.report({"INFO"}, f"Solution {sol.index + 1} of {sol.count} at frame {sol.frame} "
                              f"on '{sol.armature_name}'")
        return {"FINISHED"}


def new_grease_pencil_data(name, blend_data=None):
    """Empty Grease Pencil data in ``blend_data`` (None: ``bpy.data``): v3
    (``grease_pencils`` in 5.x, ``grease_pencils_v3`` in 4.3-4.5) or legacy (4.2). Not
    ``grease_pencils_v3 or grease_pencils``: an empty collection is falsy, and 4.3-4.5's
    ``grease_pencils`` makes legacy data that no object takes there ("ID type
    'GREASEPENCIL' is not valid for an object")."""
    blend_data = bpy.data if blend_data is None else blend_data
    coll = getattr(blend_data, "grease_pencils_v3", None)
    return (blend_data.grease_pencils if coll is None else coll).new(name)


def stroke_material(name="Gesture Stroke"):
    mat = bpy.data.materials.get(name)
    if mat is None or not getattr(mat, "is_grease_pencil", False):
        mat = bpy.data.materials.new(name)
        bpy.data.materials.create_gpencil_data(mat)
        mat.grease_pencil.color = (0.05, 0.05, 0.08, 1.0)
    return mat


def world_bounds(obj):
    """World-space (min, max) of an armature's skinned meshes (or its bones)."""
    from ..blender.character import skinned_meshes
    pts = []
    for ob in skinned_meshes(obj) if obj.type == "ARMATURE" else [obj]:
        pts += [ob.matrix_world @ Vector(c) for c in ob.bound_box]
    if not pts and obj.type == "ARMATURE":
        pts = [obj.matrix_world @ b.head_local for b in obj.data.bones] + \
              [obj.matrix_world @ b.tail_local for b in obj.data.bones]
    if not pts:
        pts = [obj.matrix_world.translation]
    a = np.array([p[:] for p in pts])
    return a.min(axis=0), a.max(axis=0)


def drawing_plane(context, armature):
    """World matrix of a drawing plane facing the camera (or the Front view) in front of
    ``armature``: local X right, Z up, −Y toward the viewer."""
    from ..blender.grease_pencil import view_from_world
    camera = context.scene.camera
    v = view_from_world(camera)  # rows: right, away, up
    if armature is not None:
        lo, hi = world_bounds(armature)
        centre = (lo + hi) / 2
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        depth = corners @ v[1]
        margin = 0.05 * float(np.linalg.norm(hi - lo) or 1.0)
        origin = centre + (depth.min() - centre @ v[1] - margin) * v[1]
    else:
        origin = np.array(context.scene.cursor.location[:])
    m = Matrix.Identity(4)
    for i in range(3):
        for j in range(3):
            m[i][j] = float(v[j][i])
        m[i][3] = float(origin[i])
    return m


class GESTURE3D_OT_draw_here(bpy.types.Operator):
    """Add a Grease Pencil drawing facing the camera (or the Front view) in front of the
    character, in Draw mode, and use it as the drawing"""
    bl_idname = "gesture3d.draw_here"
    bl_label = "Draw Here"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        scene = context.scene
        settings = scene.gesture3d
        arm = settings.armature
        if context.mode != "OBJECT" and context.active_object is not None:
            bpy.ops.object.mode_set(mode="OBJECT")
        data = new_grease_pencil_data("Gesture Drawing")
        obj = bpy.data.objects.new("Gesture Drawing", data)
        (context.collection or scene.collection).objects.link(obj)
        obj.matrix_world = drawing_plane(context, arm)
        data.materials.append(stroke_material())
        layer = data.layers.new("Gesture")
        layer.frames.new(scene.frame_current)
        for o in context.view_layer.objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        ts = scene.tool_settings
        for attr, value in (("gpencil_stroke_placement_view3d", "ORIGIN"),):
            if hasattr(ts, attr):
                setattr(ts, attr, value)
        sculpt = getattr(ts, "gpencil_sculpt", None)
        if sculpt is not None and hasattr(sculpt, "lock_axis"):
            sculpt.lock_axis = "VIEW" if scene.camera is not None else "AXIS_Y"
        self._face_view(context)
        settings.source = "GREASE_PENCIL"
        settings.grease_pencil = obj
        settings.layer = ""
        mode = "PAINT_GREASE_PENCIL" if obj.type == "GREASEPENCIL" else "PAINT_GPENCIL"
        try:
            bpy.ops.object.mode_set(mode=mode)
        except RuntimeError:  # no 3D view to paint in (background): stay in Object mode
            pass
        where = f"camera '{scene.camera.name}'" if scene.camera is not None else "the Front view"
        self.report({"INFO"}, f"Draw the pose on '{obj.name}' (facing {where}), then press Pose from Drawing")
        return {"FINISHED"}

    @staticmethod
    def _face_view(context):
        space = context.space_data
        if space is None or space.type != "VIEW_3D":
            return
        r3d = space.region_3d
        if context.scene.camera is not None:
            r3d.view_perspective = "CAMERA"
        else:
            r3d.view_perspective = "ORTHO"
            r3d.view_rotation = Matrix.Rotation(math.pi / 2, 4, "X").to_quaternion()


CLASSES = (GESTURE3D_OT_pose_from_drawing, GESTURE3D_OT_cycle_solution, GESTURE3D_OT_draw_here)
