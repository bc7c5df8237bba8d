"""Storyboard: "Pose all frames" poses the armature once per drawing and keys each pose.

* Grease Pencil: every keyframe of the chosen layer is a drawing, keyed on its own frame.
* SVG: every ``*.svg`` of a folder, sorted by name, keyed at ``start + i·step``.

The work is a :class:`StoryboardJob` (one drawing per :meth:`~StoryboardJob.step`, the
character's session built once). The operator runs it modally from the UI — one progress
bar, a timer step per drawing, Esc stops and keeps the keys already made (one undo step) —
or all at once through ``execute`` (scripts, background mode).
"""
from __future__ import annotations

import glob
import os
import time
import traceback

import bpy
import numpy as np

from ..core.errors import Gesture3DInputError
from . import state
from .operators import method, require_armature, require_grease_pencil, settings_drawing, solve


def _view_key(view) -> bytes:
    """The exact bytes of a view rotation (None: the Front view), a dictionary key."""
    return np.eye(3).tobytes() if view is None else np.asarray(view, float).tobytes()


class StoryboardJob:
    """The drawings of a storyboard and the poses made so far.

    items : list of ``(label, frame)``; ``done`` : frames keyed; ``failed`` : ``(frame,
    message)`` of drawings that could not be posed (reported, the others still posed);
    ``previous`` : ``(PoseResult, Skeleton it was solved over)`` of the drawing posed last,
    whose pose the next drawing's fit also starts from (``settings.sequence``);
    ``stopped`` : ``(frame, message)`` when the run could not go on (the armature deleted,
    renamed or put in Edit Mode meanwhile, the Grease Pencil object deleted, an internal
    error), else None: the keys already made are kept.
    """

    def __init__(self, context, settings):
        from ..blender.grease_pencil import grease_pencil_keyframes, view_from_world
        from ..blender.session import CharacterSession
        self.scene = context.scene      # not the context: a modal run outlives invoke's
        self.settings = settings
        arm = require_armature(settings)
        self.armature_name = arm.name
        if settings.source == "SVG":
            folder = bpy.path.abspath(settings.svg_folder) if settings.svg_folder else ""
            if not folder or not os.path.isdir(folder):
                raise Gesture3DInputError(
                    f"SVG folder '{settings.svg_folder}' does not exist: choose the folder holding the storyboard's SVG drawings.")
            files = sorted(glob.glob(os.path.join(folder, "*.svg")) + glob.glob(os.path.join(folder, "*.SVG")),
                           key=lambda p: os.path.basename(p))
            files = list(dict.fromkeys(files))
            if not files:
                raise Gesture3DInputError(f"SVG folder '{folder}' holds no .svg drawing: export the storyboard's drawings there.")
            self.items = [(p, settings.start_frame + i * settings.frame_step) for i, p in enumerate(files)]
            self.view = None
        else:
            gp = require_grease_pencil(settings)
            frames = grease_pencil_keyframes(gp, settings.layer or None)
            if not frames:
                raise Gesture3DInputError(f"The Grease Pencil layer of '{gp.name}' has no keyframes: draw the storyboard's poses on it first.")
            self.items = [(f"{gp.name}@{f}", f) for f in frames]
            self.view = view_from_world(self.scene.camera)
        self.session = CharacterSession(arm, view_from_world=self.view, scene=self.scene)
        # one session per view: a camera that moves (or markers that switch it) between the
        # drawings sees the rig otherwise, and each frame's kept solutions keep their own
        self._sessions = {_view_key(self.view): self.session}
        self.index = 0
        self.done: list[int] = []
        self.failed: list[tuple[int, str]] = []
        self.warned: list[tuple[int, str]] = []    # posed, but a rig constraint moved the keyed pose
        self.undrawn: list[tuple[int, list]] = []  # posed, limbs with no strokes left at the bind bend
        self.stopped: tuple[int, str] | None = None
        self.previous = None    # (result, skeleton) of the last drawing posed: the next one's start
        # SVG drawings at Auto Scale, one sequence: each probed first (one timer step each),
        # then all posed at the median (pipeline.sequence_scales)
        self.to_probe = list(range(len(self.items))) if self._shares_scale() else []
        self.n_probes = len(self.to_probe)
        self.probes: list = [None] * len(self.items)
        self.scales: list | None = None          # per drawing: the shared scale, or None (its own)
        self.shared_scale: float | None = None
        self.probing: int | None = None          # the drawing being probed
        self.own_scale: list[int] = []           # frames posed at their own scale: another size
        self.started = time.perf_counter()

    def _shares_scale(self) -> bool:
        from ..core.pipeline import DEFAULT_METHOD
        s = self.settings
        return (s.source == "SVG" and s.auto_scale and s.sequence and len(self.items) > 1
                and method(s) == DEFAULT_METHOD and bool(len(self.session.skeleton.triangles)))

    @property
    def total(self) -> int:
        return len(self.items)

    @property
    def steps(self) -> int:
        """Timer steps of the whole run: a probe per drawing when they share a scale, then a
        pose per drawing."""
        return self.n_probes + self.total

    @property
    def steps_done(self) -> int:
        return self.n_probes - len(self.to_probe) + self.index

    def _objects_still_there(self):
        """The armature, or None when the run stops: the run gives the event loop a turn
        between steps, and the rig (or the drawings' object) may be gone meanwhile."""
        try:
            arm = require_armature(self.settings)
            if arm.name != self.armature_name:
                raise Gesture3DInputError(
                    f"The Gesture3D panel's armature changed from '{self.armature_name}' to '{arm.name}' "
                    "during the run: run Pose All Frames again.")
            if self.settings.source != "SVG":
                require_grease_pencil(self.settings)    # the drawings' object, gone meanwhile?
        except Gesture3DInputError as exc:
            self.stop(str(exc))
            return None
        return arm

    def _probe_next(self) -> None:
        """Probe the next drawing's scale; after the last, the shared scale. A drawing that
        cannot be read is left to fail (and be reported) when it is posed."""
        from ..core.pipeline import shared_scales
        from ..core.svg_reader import read_svg
        i = self.to_probe.pop(0)
        self.probing = i
        path, frame = self.items[i]
        try:
            drawing = read_svg(path)
            # the rig where it stands at the drawing's frame
            self.probes[i] = self.session.probe_scale(drawing, frame)
        except Gesture3DInputError:
            self.probes[i] = None
        self.probing = None
        if not self.to_probe:
            self.shared_scale, self.scales = shared_scales(self.probes)

    @property
    def finished(self) -> bool:
        return self.index >= self.total or self.stopped is not None

    def stop(self, why: str) -> None:
        """End the run at the drawing last taken (probed or posed), for ``why`` (the keys
        made are kept)."""
        i = self.probing if self.probing is not None else max(self.index - 1, 0)
        self.stopped = (self.items[i][1], why)

    def _session_for(self, view, arm):
        """The character's session seen through ``view`` ((3, 3), None: the Front view),
        bound to ``arm``."""
        from ..blender.session import CharacterSession
        key = _view_key(view)
        session = self._sessions.get(key)
        if session is None:
            session = self._sessions[key] = CharacterSession(arm, view_from_world=view, scene=self.scene)
        session.armature = arm
        return session

    def step(self) -> bool:
        """Probe the next drawing's scale (SVG at Auto Scale, one sequence) or pose the next
        drawing; True while steps remain."""
        from ..blender.session import scene_at_frame
        from ..core.pipeline import note_sequence_scale
        if self.finished:
            return False
        if self.to_probe:
            self.probing = self.to_probe[0]
            if self._objects_still_there() is None:
                return False
            self._probe_next()
            return True
        label, frame = self.items[self.index]
        # the shared scale while the settings it was found for hold (a modal run's panel can change)
        shared = (None if self.scales is None or not self._shares_scale() else self.scales[self.index])
        own = self.scales is not None and shared is None and self.probes[self.index] is not None
        self.index += 1
        arm = self._objects_still_there()
        if arm is None:
            return False
        try:
            # the scene goes to the drawing's frame once: the Grease Pencil drawing is read as
            # the scene stands there (camera, depth), the rig seen and the pose keyed there
            with scene_at_frame(self.scene, frame, keep=True):
                drawing, scale, anchor, view = settings_drawing(
                    self.scene, self.settings, frame, svg_path=label if self.settings.source == "SVG" else None)
                session = self._session_for(view, arm)
                previous = self.previous if self.settings.sequence else None
                # a drawing at another size finds its own scale from its probe, not a second one
                result = solve(session, self.settings, drawing, scale if shared is None else shared,
                               anchor, frame, previous, scale_probe=self.probes[self.index - 1] if own else None)
                if shared is not None:
                    note_sequence_scale(result, self.probes[self.index - 1])
                session.apply(result, frame=frame)
        except Gesture3DInputError as exc:
            self.failed.append((frame, str(exc)))
        else:
            self.done.append(frame)
            if own:
                self.own_scale.append(frame)
            if shared is not None:
                self.settings.scale = shared    # shown under Auto Scale: untick it to keep this one
            self.previous = (result, session.skeleton)
            if result.undrawn_bones:
                self.undrawn.append((frame, list(result.undrawn_bones)))
            warning = session.constraint_warning()
            if warning:
                self.warned.append((frame, warning))
            state.remember(self.armature_name, frame, result, session, drawing, view)
        return not self.finished

    def handle_event(self, event_type: str, value: str = "PRESS", step=None) -> str:
        """What the modal operator does with an event: ``'CANCEL'`` (Esc), ``'STEP'`` (a timer
        tick: one drawing was posed), ``'DONE'`` (the last one was, or the run stopped),
        ``'PASS'`` (anything else). ``step``: what poses a drawing (default :meth:`step`)."""
        if event_type == "ESC" and value == "PRESS":
            return "CANCEL"
        if event_type == "TIMER":
            return "STEP" if (step or self.step)() else "DONE"
        return "PASS"

    def header(self) -> str:
        """The viewport header while the run goes on."""
        if self.to_probe:
            return (f"Gesture3D: finding the storyboard's scale, {self.n_probes - len(self.to_probe)} of "
                    f"{self.total} drawings — Esc to stop")
        return f"Gesture3D: posed {self.index} of {self.total} drawings — Esc to stop"

    def summary(self, cancelled=False) -> tuple[str, str]:
        """``(level, message)`` for the operator's report."""
        secs = time.perf_counter() - self.started
        frames = ", ".join(str(f) for f in self.done[:12]) + (" ..." if len(self.done) > 12 else "")
        msg = (f"Posed '{self.armature_name}' on {len(self.done)} of {self.total} frames"
               f"{' (' + frames + ')' if self.done else ''} in {secs:.1f} s")
        if self.shared_scale is not None and len(self.done) > len(self.own_scale):
            own = len(self.own_scale)
            msg += (f"; scale {self.shared_scale:.4g} found by Auto Scale for the drawings, now in Scale"
                    + (f" ({own} drawn at another size found their own)" if own else ""))
        elif cancelled and self.to_probe:
            msg += " while finding the storyboard's scale"
        if cancelled:
            msg = "Cancelled: " + msg + "; the keys already made are kept"
        if self.stopped:
            frame, why = self.stopped
            msg = f"Stopped at frame {frame}: {why} — " + msg + "; the keys already made are kept"
        if self.failed:
            frame, why = self.failed[0]
            msg += f"; {len(self.failed)} drawing(s) could not be posed (frame {frame}: {why})"
        if self.warned:
            frame, why = self.warned[0]
            msg += f"; on {len(self.warned)} frame(s) (frame {frame}) {why[0].lower()}{why[1:]}"
        if self.undrawn:
            frame, names = self.undrawn[0]
            msg += (f"; on {len(self.undrawn)} frame(s) (frame {frame}: {', '.join(names)}) limbs with "
                    f"no strokes of their own were left at their bind bend")
        if self.stopped or (self.failed and not self.done and not cancelled):
            # the run broke off, or nothing was posed: an error, not a partial success
            return "ERROR", msg
        return ("WARNING" if cancelled or self.failed or self.warned else "INFO"), msg


def is_undo_key(event) -> bool:
    """True for the undo / redo keystrokes (Ctrl or Cmd + Z, with Shift or Alt too)."""
    return (event.type == "Z" and event.value == "PRESS"
            and bool(getattr(event, "ctrl", False) or getattr(event, "oskey", False)))


def guarded_step(job: StoryboardJob) -> bool:
    """``job.step()``, an internal error ending the run (reported by the summary, the keys
    made kept) instead of leaving the operator's timer, progress bar and header behind."""
    try:
        return job.step()
    except Exception as exc:    # noqa: BLE001 -- reported; the traceback goes to the console
        traceback.print_exc()
        job.stop(f"internal error ({type(exc).__name__}: {exc}); the console has the details")
        return False


class GESTURE3D_OT_pose_all_frames(bpy.types.Operator):
    """Pose the armature for every drawing of the storyboard (each Grease Pencil keyframe, or
    each SVG of the folder) and key each pose; Esc stops and keeps the keys made"""
    bl_idname = "gesture3d.pose_all_frames"
    bl_label = "Pose All Frames"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return getattr(context.scene, "gesture3d", None) is not None

    def _start(self, context):
        try:
            self._job = StoryboardJob(context, context.scene.gesture3d)
        except Gesture3DInputError as exc:
            self.report({"ERROR"}, str(exc))
            return False
        context.window_manager.progress_begin(0, self._job.steps)
        return True

    def _finish(self, context, cancelled=False):
        from . import overlay
        wm = context.window_manager
        wm.progress_end()
        if getattr(self, "_timer", None) is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        if context.area is not None:
            context.area.header_text_set(None)
        overlay.refresh(context)
        level, msg = self._job.summary(cancelled)
        self.report({level}, msg)
        # FINISHED even when cancelled: the keys made so far are one undo step.
        return {"FINISHED"} if self._job.done else {"CANCELLED"}

    def execute(self, context):
        if not self._start(context):
            return {"CANCELLED"}
        job = self._job
        while guarded_step(job):
            context.window_manager.progress_update(job.steps_done)
        return self._finish(context)

    def invoke(self, context, event):
        if context.window is None or bpy.app.background:  # no event loop to drive a modal
            return self.execute(context)
        if not self._start(context):
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        if is_undo_key(event):
            # an undo or redo while the run keys poses would load another scene under it
            # (the run holds its armature and settings): held back until the run ends
            return {"RUNNING_MODAL"}
        action = job.handle_event(event.type, event.value, step=lambda: guarded_step(job))
        if action == "CANCEL":
            return self._finish(context, cancelled=True)
        if action == "PASS":
            return {"PASS_THROUGH"}
        context.window_manager.progress_update(job.steps_done)
        if context.area is not None:
            context.area.header_text_set(job.header())
        if action == "DONE":
            return self._finish(context)
        return {"RUNNING_MODAL"}


CLASSES = (GESTURE3D_OT_pose_all_frames,)
