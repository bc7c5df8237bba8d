"""Putting an armature's pose and keys back as they were when a write fails halfway.

A pose is written bone by bone, and each bone's channels are keyed as it goes: an error
after the first ``keyframe_insert`` (an exception in Blender, an add-on's handler, a
read-back) would leave some bones keyed with the new pose and the rest with the old one,
and no undo step is pushed for a cancelled operator (none exists in ``blender -b``).
:func:`animation_kept_on_failure` takes a snapshot of what a write can change and puts it
back when the block raises:

- the pose bones' location, rotations (all three modes) and scale, and their number
  custom properties (Rigify's ``IK_FK`` switches);
- every keyframe (value, handles, types, interpolation, easing, selection) of the armature's
  F-curves on the bones written;
- the F-curves, channel groups, layers, strips, slots and the action a write created, which
  are removed, and the armature's animation data and action slot.
"""
from __future__ import annotations

import contextlib
import warnings

import bpy
import numpy as np

from .frames import view_layer_of
from .pose_writer import bone_path_prefixes, channel_owners

#: pose-bone channels a writer sets, with their number of components
POSE_CHANNELS = (("location", 3), ("rotation_quaternion", 4), ("rotation_euler", 3),
                 ("rotation_axis_angle", 4), ("scale", 3))


def _keyframe_properties() -> list[tuple[str, int, type]]:
    """``(identifier, components, dtype)`` of every stored keyframe property (``co_ui`` is
    ``co`` as the editor shows it)."""
    out = []
    for prop in bpy.types.Keyframe.bl_rna.properties:
        if prop.identifier in ("rna_type", "co_ui") or prop.is_readonly:
            continue
        dtype = {"FLOAT": np.float64, "BOOLEAN": bool, "ENUM": np.int32, "INT": np.int32}[prop.type]
        out.append((prop.identifier, max(1, getattr(prop, "array_length", 0)), dtype))
    # types and interpolation first, then the points, the handles last (they stay as set)
    out.sort(key=lambda p: (p[2] is np.float64, p[0].startswith("handle_")))
    return out


def _keyframes(fcurve, props) -> dict:
    """``{identifier: (n · components,) array}`` of ``fcurve``'s keyframes."""
    points = fcurve.keyframe_points
    out = {}
    for name, comps, dtype in props:
        values = np.zeros(len(points) * comps, dtype=dtype)
        points.foreach_get(name, values)
        out[name] = values
    return out


def _same_keyframes(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def _set_keyframes(fcurve, keys: dict, props) -> None:
    points = fcurve.keyframe_points
    points.clear()
    n = len(keys[props[0][0]]) // props[0][1] if props else 0
    if n:
        points.add(n)
        for name, _, _ in props:
            points.foreach_set(name, keys[name])


class AnimationSnapshot:
    """What a pose write can change on ``armature`` (see the module doc), for the bones
    ``bone_names`` (the F-curves on other bones are neither read nor touched), posed in
    ``scene`` (None: the context's), which is evaluated again after a restore."""

    def __init__(self, armature, bone_names, scene=None):
        self.armature = armature
        self.scene_name = None if scene is None else scene.name
        self.prefixes = bone_path_prefixes(bone_names)
        self.props = _keyframe_properties()
        pose_bones = armature.pose.bones
        self.channels = {}
        for name, comps in POSE_CHANNELS:
            values = np.zeros(len(pose_bones) * comps, dtype=np.float64)
            pose_bones.foreach_get(name, values)
            self.channels[name] = values
        self.custom = {pb.name: {k: pb[k] for k in pb.keys() if isinstance(pb[k], (int, float))}
                       for pb in pose_bones if len(pb.keys())}
        self.actions = set(bpy.data.actions)
        ad = armature.animation_data
        self.had_animation_data = ad is not None
        self.action = None if ad is None else ad.action
        self.slot = getattr(ad, "action_slot", None) if ad is not None else None
        action = self.action
        self.layers = set(getattr(action, "layers", ())) if action is not None else set()
        self.slots = set(getattr(action, "slots", ())) if action is not None else set()
        self.strips = {layer: set(layer.strips) for layer in self.layers}
        # strips with no channel bag for the rig's slot yet (an action shared with another
        # object, a slot made by a script): the first key makes one there
        self.bagless = [strip for layer in self.layers for strip in layer.strips
                        if self.slot is not None and strip.channelbag(self.slot) is None]
        self.owners = {}
        for owner in channel_owners(armature):
            curves = {(fc.data_path, fc.array_index): _keyframes(fc, self.props)
                      for fc in owner.fcurves if fc.data_path.startswith(self.prefixes)}
            self.owners[owner] = (curves, set(g.name for g in owner.groups))

    def restore(self) -> None:
        """Put everything back as the snapshot found it."""
        arm = self.armature
        self._restore_channels()
        ad = arm.animation_data
        if ad is not None and ad.action is not None and ad.action != self.action:
            created = ad.action
            ad.action = self.action
            if created not in self.actions and created.users == 0:
                bpy.data.actions.remove(created)
        action = self.action
        if action is not None and ad is not None:
            if hasattr(action, "layers"):
                for layer in [la for la in action.layers if la not in self.layers]:
                    action.layers.remove(layer)
                for layer in self.layers:
                    for strip in [s for s in layer.strips if s not in self.strips[layer]]:
                        layer.strips.remove(strip)
            if getattr(ad, "action_slot", None) != self.slot:
                ad.action_slot = self.slot
            for strip in self.bagless:
                bag = strip.channelbag(self.slot)
                if bag is not None:
                    strip.channelbags.remove(bag)
            if hasattr(action, "slots"):
                for slot in [s for s in action.slots if s not in self.slots]:
                    action.slots.remove(slot)
        for created in [a for a in bpy.data.actions if a not in self.actions and a.users == 0]:
            bpy.data.actions.remove(created)
        if not self.had_animation_data and arm.animation_data is not None:
            arm.animation_data_clear()
        scene = bpy.data.scenes.get(self.scene_name) if self.scene_name else None
        view_layer = view_layer_of(scene if scene is not None else bpy.context.scene, arm)
        # the keys changed back evaluate first (over the values on keyed channels), then the
        # values go back over them (an unkeyed edit on the frame stays), and are evaluated
        view_layer.update()
        pose_bones = arm.pose.bones
        for name, values in self.channels.items():
            pose_bones.foreach_set(name, values)
        for bone, props in self.custom.items():
            pb = pose_bones.get(bone)
            for key, value in props.items():
                if pb is not None:
                    pb[key] = value
        arm.update_tag()
        view_layer.update()

    def _restore_channels(self) -> None:
        for owner in channel_owners(self.armature):
            if owner not in self.owners:
                continue   # created by the write: removed with its strip or action
            curves, groups = self.owners[owner]
            for fc in list(owner.fcurves):
                if not fc.data_path.startswith(self.prefixes):
                    continue
                before = curves.get((fc.data_path, fc.array_index))
                if before is None:
                    owner.fcurves.remove(fc)
                elif not _same_keyframes(before, _keyframes(fc, self.props)):
                    _set_keyframes(fc, before, self.props)
            for group in [g for g in owner.groups if g.name not in groups]:
                owner.groups.remove(group)


@contextlib.contextmanager
def animation_kept_on_failure(armature, bone_names, scene=None):
    """Inside the block, write poses and keys on ``armature``'s bones ``bone_names`` (posed
    in ``scene``, None: the context's); when the block raises, the pose bones, those bones'
    keys and the armature's action are put back as they were (see the module doc), and the
    error goes on. A restore that fails in turn (the armature deleted meanwhile) is a
    warning: the block's own error is the one raised."""
    snapshot = AnimationSnapshot(armature, bone_names, scene)
    name = armature.name
    try:
        yield snapshot
    except BaseException:
        try:
            snapshot.restore()
        except Exception as exc:  # noqa: BLE001 - the block's error is the one to report
            warnings.warn(f"Gesture3D could not put the pose and keys of '{name}' back "
                          f"after an error: {type(exc).__name__}: {exc}", RuntimeWarning)
        raise
