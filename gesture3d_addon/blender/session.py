"""One character in the scene, posed from drawings: the entry point the command line, the
operators and the benchmark share."""
from __future__ import annotations

import bpy
import numpy as np

from ..core.drawing import Drawing
from ..core.kinematics import deltas_for_skeleton
from ..core import pipeline
from ..core.pipeline import DEFAULT_METHOD, solve_pose
from ..core.result_json import result_dict
from ..core.skeleton import build_joint_graph
from ..core.svg_reader import read_svg
from .character import find_armature, import_character, skeleton_from_armature, skinned_meshes
from .frames import evaluate_animation, go_to_frame, scene_at_frame
from .animation_guard import animation_kept_on_failure
from .pose_writer import POSE_GAP_TOLERANCE, keyed_bones, pose_gap, read_posed_bones, require_local, write_pose
from .rig_limits import read_rig_limits
from .rigify import is_rigify_rig, keyed_controls, skeleton_from_rigify, write_pose_rigify


class CharacterSession:
    """An armature with its core Skeleton and posing skeleton, built once and reused
    for every drawing (a storyboard keys many frames from one session)."""

    def __init__(self, armature, bones=None, view_from_world=None, scene=None):
        require_local(armature)
        self.armature = armature
        self._bones, self._view = bones, view_from_world
        # by name: an undo or redo replaces the Scene (a kept session is used after one)
        self._scene_name = None if scene is None else scene.name
        self._build()
        self.last_result = None
        self.last_pose_gap = None          # (fraction of a bone length, bone name) of the last apply

    def _build(self):
        """The skeleton, posing skeleton and limits of the rig where it stands now."""
        armature = self.armature
        self.skeleton = skeleton_from_armature(armature, bones=self._bones, view_from_world=self._view)
        self.all_bones = self.skeleton     # every bone of the armature: the result file's joints
        self.rigify = is_rigify_rig(armature)
        if self.rigify:  # pose the ORG bones, write to the FK controls (blender/rigify.py)
            self.skeleton = skeleton_from_rigify(armature, self.skeleton, bones=self._bones)
        self.graph = build_joint_graph(self.skeleton)
        self.limits = read_rig_limits(armature, self.skeleton)
        self._placement = _placement(armature)

    def _follow(self, frame):
        """Rebuild the skeleton when the rig stands elsewhere at ``frame`` (None: the current
        frame) than where it was built — object animation on the armature, its parent or its
        meshes: the drawing is seen in the world at that frame. The current frame is kept."""
        with scene_at_frame(self.scene, frame):
            placement = _placement(self.armature)
            if placement.shape != self._placement.shape or not np.array_equal(placement, self._placement):
                self._build()

    @classmethod
    def load(cls, character_path: str, armature: str | None = None, bones=None) -> "CharacterSession":
        """Import ``character_path`` into a fresh scene and pick the armature."""
        objects = import_character(character_path)
        return cls(find_armature(objects, armature), bones=bones)

    def solve(self, drawing: Drawing, scale="auto", method: str = DEFAULT_METHOD, anchor: str = "ground",
              n_alternatives: int = 0, frame: int | None = None, previous=None, scale_probe=None):
        """Solve a pose without touching the scene (the rig's rotation limits honoured), for
        the rig where it stands at ``frame`` (None: the current frame); pass the frame it will
        be applied at. Returns a core PoseResult; ``n_alternatives`` ranked alternatives are
        lifted too. ``previous``: ``(PoseResult, Skeleton it was solved over)`` of the last
        drawing posed before this one (a storyboard's), whose pose the fit also starts from.
        ``scale_probe``: the drawing's :meth:`probe_scale` at ``frame``, made already, which
        ``scale='auto'`` uses instead of probing again."""
        self._follow(frame)
        start_pose = None if previous is None else self.pose_seen_here(*previous)
        return solve_pose(self.skeleton, drawing, scale=scale, method=method, graph=self.graph, anchor=anchor,
                          limits=self.limits, n_alternatives=n_alternatives, start_pose=start_pose,
                          scale_probe=scale_probe)

    def probe_scale(self, drawing: Drawing, frame: int | None = None):
        """``(box estimate, probed scale, seconds)``: ``core.pipeline.sequence_probe`` of
        ``drawing`` for the rig where it stands at ``frame`` (None: the current frame), for
        ``core.pipeline.shared_scales``; None for a rig without mesh triangles (nothing to
        fit, so nothing to probe)."""
        self._follow(frame)
        if not len(self.skeleton.triangles):
            return None
        return pipeline.sequence_probe(self.skeleton, drawing, self.graph)

    def pose_seen_here(self, result, skeleton) -> np.ndarray | None:
        """``(B, 3, 3)``: the bone deltas of ``result``, solved over ``skeleton`` (this rig
        seen through another camera view, or where object animation had it), as this
        session's skeleton has them: the same keyed local rotations
        (``kinematics.deltas_for_skeleton``). None when ``skeleton`` has other bones (another
        rig's)."""
        if list(skeleton.bone_names) != list(self.skeleton.bone_names):
            return None
        return deltas_for_skeleton(result.deltas, skeleton, self.skeleton)

    def apply(self, result, frame: int | None = 1, keyframe: bool = True) -> dict:
        """Write ``result`` onto the armature (keyed at ``frame``) and return the
        CONVENTIONS §3 dictionary of the pose as Blender evaluates it."""
        scene = self.scene
        go_to_frame(scene, frame)   # the rig where the pose is keyed (the writer keys there)
        self._follow(None)
        if self.rigify:
            writer, keyed = write_pose_rigify, keyed_controls(self.armature, self.skeleton)
        else:
            writer, keyed = write_pose, keyed_bones(self.skeleton)
        # a write that fails halfway leaves the pose and the keys as they were, not half keyed
        with animation_kept_on_failure(self.armature, keyed, scene):
            writer(self.armature, self.skeleton, result, frame=frame, keyframe=keyframe, scene=scene)
            if keyframe and frame is not None:
                # the pose the keys give (an F-curve modifier, an NLA strip or a driver on a
                # keyed channel moves it off the values set), not the values set
                evaluate_animation(scene, self.armature)
            heads, tails = read_posed_bones(self.armature, self.skeleton, scene)
            data = result_dict(self.skeleton, self.graph, result, heads, tails)
            if self.all_bones is not self.skeleton:   # a Rigify rig: list every bone, not only the ORG ones
                all_heads, all_tails = read_posed_bones(self.armature, self.all_bones, scene)
                data["joints"] = result_dict(self.all_bones, self.graph, result, all_heads, all_tails)["joints"]
        self.last_result = result
        # a Rigify rig is posed through its controls: its bones follow them, not our FK
        self.last_pose_gap = None if self.rigify else pose_gap(self.skeleton, result, heads, tails)
        return data

    def constraint_warning(self) -> str | None:
        """A message when the last written pose is not the solved one (a constraint on the
        rig moves the written bones), else None."""
        if self.last_pose_gap is None or self.last_pose_gap[0] <= POSE_GAP_TOLERANCE:
            return None
        gap, bone = self.last_pose_gap
        return (f"The keyed pose differs from the solved one by {100 * gap:.0f}% of a bone length at "
                f"'{bone}': a constraint on the rig (IK, Copy Rotation, Child Of ...) moves it, or a "
                f"driver, an NLA strip or an F-curve modifier on its channels does. Mute it or switch "
                f"the limb to FK, then pose again.")

    def pose(self, drawing: Drawing, scale="auto", frame: int | None = 1, method: str = DEFAULT_METHOD,
             anchor: str = "ground") -> dict:
        """Solve and write: the pose of ``drawing`` keyed at ``frame``; returns the §3 dict.
        The scene goes to ``frame`` once, and back where it was when the solve fails."""
        with scene_at_frame(self.scene, frame, keep=True):
            return self.apply(self.solve(drawing, scale, method, anchor, frame=frame), frame)

    def pose_svg(self, svg_path: str, scale="auto", frame: int | None = 1, method: str = DEFAULT_METHOD) -> dict:
        """:meth:`pose` for an SVG file."""
        return self.pose(read_svg(svg_path), scale=scale, frame=frame, method=method)

    @property
    def scene(self):
        """The scene the rig is posed in: the one given (while the file has it), else the
        context's."""
        scene = None if self._scene_name is None else bpy.data.scenes.get(self._scene_name)
        return scene if scene is not None else bpy.context.scene


def _placement(armature) -> np.ndarray:
    """``(1 + M, 4, 4)``: the world matrices a skeleton is read through (the armature's and
    its skinned meshes')."""
    return np.array([np.array(o.matrix_world) for o in [armature, *skinned_meshes(armature)]])
