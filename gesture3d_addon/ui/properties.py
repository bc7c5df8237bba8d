"""Scene settings (``scene.gesture3d``, saved in the ``.blend``) and add-on preferences
(defaults for new scenes)."""
import bpy
from bpy.app.handlers import persistent
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty,
                       StringProperty)

from . import state

GP_TYPES = {"GREASEPENCIL", "GPENCIL"}
# Blender 4.5+ warns about "//" paths unless a path property opts in (unknown before 4.5).
_PATH_OPTIONS = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()


def _is_armature(self, obj):
    return obj.type == "ARMATURE"


def _is_grease_pencil(self, obj):
    return obj.type in GP_TYPES


_METHOD_LABELS = {"bind": ("Bind Baseline", "The baseline: the bind pose scaled and placed on the drawing")}
_METHOD_ITEMS = []  # keep a reference: Blender does not copy dynamic enum items


def _method_items(self, context):
    from ..core.pipeline import DEFAULT_METHOD, METHODS
    ordered = [DEFAULT_METHOD] + [m for m in METHODS if m != DEFAULT_METHOD]
    _METHOD_ITEMS[:] = [(m, *_METHOD_LABELS.get(m, (m.replace("_", " ").title(), f"Solve with the '{m}' method")))
                        for m in ordered]
    return _METHOD_ITEMS


def _update_overlay(self, context):
    from . import overlay
    overlay.sync(context)


class Gesture3DSettings(bpy.types.PropertyGroup):
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature,
                              description="The rigged character to pose")
    source: EnumProperty(name="Drawing", items=[
        ("GREASE_PENCIL", "Grease Pencil", "A Grease Pencil object drawn in the scene"),
        ("SVG", "SVG File", "An SVG drawing from any 2D tool")], default="GREASE_PENCIL")
    grease_pencil: PointerProperty(name="Grease Pencil", type=bpy.types.Object, poll=_is_grease_pencil,
                                   description="The Grease Pencil object holding the drawing")
    layer: StringProperty(name="Layer", default="", description="Layer to read (empty: the active layer)")
    svg_path: StringProperty(name="SVG File", subtype="FILE_PATH", default="", options=_PATH_OPTIONS,
                             description="The SVG drawing to pose from")
    auto_scale: BoolProperty(name="Auto Scale", default=True,
                             description="Estimate the drawing scale (SVG only; Grease Pencil strokes are in scene units). "
                                         "With the default method it is tried by quick fits of the mesh, about twice "
                                         "the solve time; the scale found is put in Scale, to keep by unticking this")
    scale: FloatProperty(name="Scale", default=0.01, min=1e-6, soft_max=10.0, precision=5,
                         description="World units per SVG unit")
    method: EnumProperty(name="Method", items=_method_items,
                         description="How the pose is solved (the first is the pipeline's default)")
    alternatives: IntProperty(name="Alternatives", default=2, min=0, soft_max=8,
                              description="Further ranked solutions to solve for Previous/Next "
                                          "(each adds a 3D solve)")
    frame: IntProperty(name="Frame", default=1, description="Frame that receives the pose keyframe")
    use_current_frame: BoolProperty(name="Current Frame", default=True,
                                    description="Key the pose at the scene's current frame")
    # Overlay
    show_overlay: BoolProperty(name="Show Fit Overlay", default=False, update=_update_overlay,
                               description="Draw the 2D fit over the viewport: the posing skeleton's "
                                           "joints and the stroke each bone matched")
    # Storyboard
    svg_folder: StringProperty(name="SVG Folder", subtype="DIR_PATH", default="", options=_PATH_OPTIONS,
                               description="Folder of SVG drawings, posed in name order")
    start_frame: IntProperty(name="Start", default=1, description="Frame of the first SVG drawing")
    frame_step: IntProperty(name="Step", default=1, min=1, description="Frames between SVG drawings")
    sequence: BoolProperty(
        name="One Sequence", default=True,
        description="The drawings are one storyboard, in order: each fit also starts from the pose of "
                    "the last drawing posed before it, and with Auto Scale the SVG drawings share one "
                    "scale found from them all (a drawing at another size finds its own)")
    # Set once from the add-on preferences for a new scene.
    initialized: BoolProperty(default=False, options={"HIDDEN"})


class Gesture3DPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__.rpartition(".")[0]

    default_auto_scale: BoolProperty(name="Auto scale by default", default=True)
    default_scale: FloatProperty(name="Default scale", default=0.01, min=1e-6, precision=5,
                                 description="World units per SVG unit when auto scale is off")
    default_show_overlay: BoolProperty(name="Show the fit overlay by default", default=True)
    default_frame_step: IntProperty(name="Default storyboard step", default=1, min=1)
    default_alternatives: IntProperty(name="Default alternatives", default=2, min=0, soft_max=8,
                                      description="Further ranked solutions solved for Previous/Next")

    def draw(self, context):
        col = self.layout.column()
        for name in ("default_auto_scale", "default_scale", "default_show_overlay", "default_frame_step",
                     "default_alternatives"):
            col.prop(self, name)


def preferences(context=None):
    """The add-on preferences, or None when the add-on runs unregistered (tests, scripts)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(Gesture3DPreferences.bl_idname)
    return addon.preferences if addon is not None else None


def apply_defaults(scene, prefs=None) -> None:
    """Copy the preferences' defaults into a scene's settings the first time only."""
    s = getattr(scene, "gesture3d", None)
    if s is None or s.initialized:
        return
    prefs = prefs or preferences()
    if prefs is not None:
        s.auto_scale = prefs.default_auto_scale
        s.scale = prefs.default_scale
        s.frame_step = prefs.default_frame_step
        s.alternatives = getattr(prefs, "default_alternatives", s.alternatives)
        s["show_overlay"] = prefs.default_show_overlay  # no update callback while loading
    s.initialized = True


@persistent
def _on_load_post(*_args):
    state.clear()
    for scene in bpy.data.scenes:
        apply_defaults(scene)
    from . import overlay
    overlay.sync(bpy.context)


def _init_open_scenes():
    try:
        for scene in bpy.data.scenes:
            apply_defaults(scene)
    except AttributeError:  # restricted context during add-on enable
        return 0.1
    return None


CLASSES = (Gesture3DSettings, Gesture3DPreferences)


def register():
    bpy.types.Scene.gesture3d = PointerProperty(type=Gesture3DSettings)
    if _on_load_post not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(_on_load_post)
    if not bpy.app.background:
        bpy.app.timers.register(_init_open_scenes, first_interval=0.1)


def unregister():
    if _on_load_post in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_on_load_post)
    state.clear()
    del bpy.types.Scene.gesture3d
