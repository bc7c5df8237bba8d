"""The N-panel: View3D > Sidebar > Gesture3D, with sub-panels for the solutions, the overlay
and the storyboard."""
import bpy

from . import state


class _SidebarPanel:
    """Where every Gesture3D panel lives: View3D > Sidebar > Gesture3D."""
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Gesture3D"


class GESTURE3D_PT_main(_SidebarPanel, bpy.types.Panel):
    bl_label = "Gesture3D"
    bl_idname = "GESTURE3D_PT_main"

    def draw(self, context):
        layout = self.layout
        s = context.scene.gesture3d
        layout.prop(s, "armature")
        layout.prop(s, "source", expand=True)
        if s.source == "SVG":
            layout.prop(s, "svg_path")
            row = layout.row(align=True)
            row.prop(s, "auto_scale")
            sub = row.row()
            sub.enabled = not s.auto_scale
            sub.prop(s, "scale")
        else:
            layout.prop(s, "grease_pencil")
            gp = s.grease_pencil
            if gp is not None and hasattr(gp.data, "layers"):
                layout.prop_search(s, "layer", gp.data, "layers", text="Layer")
            layout.operator("gesture3d.draw_here", icon="OUTLINER_OB_GREASEPENCIL")
        row = layout.row(align=True)
        row.prop(s, "method", text="")
        row.prop(s, "alternatives")
        row = layout.row(align=True)
        row.prop(s, "use_current_frame")
        sub = row.row()
        sub.enabled = not s.use_current_frame
        sub.prop(s, "frame")
        col = layout.column()
        col.scale_y = 1.4
        col.operator("gesture3d.pose_from_drawing", icon="ARMATURE_DATA")


class GESTURE3D_PT_solutions(_SidebarPanel, bpy.types.Panel):
    bl_label = "Solutions"
    bl_idname = "GESTURE3D_PT_solutions"
    bl_parent_id = "GESTURE3D_PT_main"

    def draw(self, context):
        layout = self.layout
        s = context.scene.gesture3d
        sol = state.lookup(context)
        if sol is None:
            # solutions are kept for the newest pose of each frame: an undone re-pose has none
            layout.label(text="No pose made in this session yet" if not state.SOLUTIONS
                         else "No solutions kept for the pose on the rig", icon="INFO")
        else:
            r = sol.current
            method = "bind baseline" if r.is_baseline else r.method
            layout.label(text=f"Frame {sol.frame}: solution {sol.index + 1} of {sol.count} ({method})")
        row = layout.row(align=True)
        row.operator("gesture3d.cycle_solution", text="Previous", icon="TRIA_LEFT").step = -1
        row.operator("gesture3d.cycle_solution", text="Next", icon="TRIA_RIGHT").step = 1
        layout.prop(s, "show_overlay", icon="OVERLAY")


class GESTURE3D_PT_storyboard(_SidebarPanel, bpy.types.Panel):
    bl_label = "Storyboard"
    bl_idname = "GESTURE3D_PT_storyboard"
    bl_parent_id = "GESTURE3D_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        s = context.scene.gesture3d
        if s.source == "SVG":
            layout.prop(s, "svg_folder")
            row = layout.row(align=True)
            row.prop(s, "start_frame")
            row.prop(s, "frame_step")
        else:
            layout.label(text="Every keyframe of the layer, on its frame")
        layout.prop(s, "sequence")
        layout.operator("gesture3d.pose_all_frames", icon="RENDER_ANIMATION")


CLASSES = (GESTURE3D_PT_main, GESTURE3D_PT_solutions, GESTURE3D_PT_storyboard)
