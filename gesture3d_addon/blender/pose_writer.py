"""Writing a solved pose onto the armature, and reading the posed bones back."""
from __future__ import annotations

import bpy
import numpy as np
from mathutils import Quaternion, Vector

from ..core.kinematics import forward_kinematics, local_pose
from .frames import go_to_frame, view_layer_of

#: A written pose further than this (fraction of a bone's length) from the solve is reported.
POSE_GAP_TOLERANCE = 1e-3


def bones_to_write(skeleton) -> list[int]:
    """Indices of the bones a pose is written to: the posing bones, the root bones (which
    carry the character's translation) and every bone between them (the Fox's
    ``b_Root_00``: the solve keeps it at its bind local rotation, which a clip may have
    changed). Other bones keep their values and keys."""
    write = np.array([bool(skeleton.posing[b]) or skeleton.parents[b] < 0
                      for b in range(skeleton.n_bones)])
    for b in np.flatnonzero(skeleton.posing):
        p = skeleton.parents[b]
        while p >= 0 and not write[p]:
            write[p] = True
            p = skeleton.parents[p]
    return [int(b) for b in np.flatnonzero(write)]


def set_rotation(pose_bone, quat) -> list[str]:
    """Set ``pose_bone``'s rotation from ``quat (w, x, y, z)`` in its own rotation mode.
    Returns the data paths that were set."""
    q = Quaternion([float(x) for x in quat])
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        pose_bone.rotation_quaternion = q
        return ["rotation_quaternion"]
    if mode == "AXIS_ANGLE":
        # in double precision: mathutils' to_axis_angle (a single-precision acos of w) gives
        # angle 0 for any rotation below about 5e-4 rad
        w, v = float(quat[0]), np.asarray(quat[1:], dtype=np.float64)
        if w < 0.0:
            w, v = -w, -v
        norm = float(np.linalg.norm(v))
        axis = v / norm if norm > 0.0 else np.array([0.0, 1.0, 0.0])
        angle = 2.0 * float(np.arctan2(norm, w))
        pose_bone.rotation_axis_angle = (angle, float(axis[0]), float(axis[1]), float(axis[2]))
        return ["rotation_axis_angle"]
    pose_bone.rotation_euler = q.to_euler(mode, pose_bone.rotation_euler)
    return ["rotation_euler"]


def write_pose(armature, skeleton, result, frame: int | None = None, keyframe: bool = True,
               scene=None) -> int:
    """Write ``result`` (a PoseResult) onto ``armature``'s pose bones and key it.

    frame : the frame that receives the keys (the scene moves to it first when it stands
        elsewhere, so the pose is written over that frame's evaluated animation); None keys
        nothing.
    scene : the scene the armature is posed in (None: the context's).
    Only :func:`bones_to_write` are touched; other bones' values and every other frame's
    keys stay as they were. A written bone's location (zero but for root bones) and scale
    (one) are set and keyed too when the frame's animation had moved or scaled it, so the
    keyed pose is the solved one. Works with Blender 4.2 actions and 5.0 layered actions
    (``keyframe_insert`` creates the action, layer, strip and slot when missing).
    Returns the number of bones written.
    """
    scene = bpy.context.scene if scene is None else scene
    go_to_frame(scene, frame)
    quats, locs = local_pose(skeleton, result.deltas, result.root_translation)
    pose_bones = armature.pose.bones
    written = 0
    for b in bones_to_write(skeleton):
        pb = pose_bones[skeleton.bone_names[b]]
        paths = set_rotation(pb, quats[b])
        # the solved pose keeps every bone at its rest offset and size: a clip's location
        # or scale on a posing bone (the Fox's hips bob) would move the pose off the solve
        if skeleton.parents[b] < 0 or any(abs(x) > 0.0 for x in pb.location):
            pb.location = Vector([float(x) for x in locs[b]])
            paths.append("location")
        if any(abs(x - 1.0) > 0.0 for x in pb.scale):
            pb.scale = Vector((1.0, 1.0, 1.0))
            paths.append("scale")
        if keyframe and frame is not None:
            for path in paths:
                pb.keyframe_insert(data_path=path, frame=int(frame), group=pb.name)
        written += 1
    view_layer_of(scene).update()
    return written


def read_posed_bones(armature, skeleton, scene=None):
    """Posed ``(heads, tails)``, each ``(B, 3)``, in the skeleton's view frame, as Blender
    evaluates them in ``scene`` (None: the context's; ``view_layer.update()`` first)."""
    view_layer_of(bpy.context.scene if scene is None else scene).update()
    m = skeleton.view_from_armature
    heads = np.array([armature.pose.bones[n].head[:] for n in skeleton.bone_names])
    tails = np.array([armature.pose.bones[n].tail[:] for n in skeleton.bone_names])
    return heads @ m[:3, :3].T + m[:3, 3], tails @ m[:3, :3].T + m[:3, 3]


def pose_gap(skeleton, result, heads, tails):
    """``(gap, bone name)``: the largest distance, over the written bones' heads and tails,
    between Blender's evaluated pose ``heads, tails (B, 3)`` (:func:`read_posed_bones`) and
    the solved pose's forward kinematics, as a fraction of that bone's length; and the
    bone where it is. A constraint on the rig (IK, Copy Rotation, Child Of ...) that moves
    written bones makes it large."""
    h_fk, t_fk = forward_kinematics(skeleton, result.deltas, result.root_translation)
    lengths = np.maximum(np.linalg.norm(skeleton.rest_tails - skeleton.rest_heads, axis=1), 1e-12)
    bones = np.asarray(bones_to_write(skeleton))
    gap = np.maximum(np.linalg.norm(heads - h_fk, axis=1), np.linalg.norm(tails - t_fk, axis=1))
    rel = gap[bones] / lengths[bones]
    i = int(np.argmax(rel))
    return float(rel[i]), skeleton.bone_names[bones[i]]
