"""Dev helpers for the fitting stage: cached characters (with triangles), cases, metrics."""
import glob
import json
import os
import pickle
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for p in (ROOT, os.path.join(ROOT, "scripts")):
    if p not in sys.path:
        sys.path.insert(0, p)

from gesture3d_addon.core.kinematics import forward_kinematics, project_to_drawing  # noqa: E402

CACHE_DIR = "/tmp/g3d_fitting_cache"


def load_character(path):
    """(skeleton, graph) for a character file, cached as a pickle (bpy import once)."""
    os.makedirs(CACHE_DIR, exist_ok=True)
    st = os.stat(path)
    cache = os.path.join(CACHE_DIR, f"{os.path.basename(path)}_{int(st.st_mtime)}.pkl")
    if os.path.exists(cache):
        with open(cache, "rb") as fh:
            return pickle.load(fh)
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    from gesture3d_addon.core.skeleton import build_joint_graph
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    arm = find_armature(import_character(path))
    sk = skeleton_from_armature(arm)
    g = build_joint_graph(sk)
    with open(cache, "wb") as fh:
        pickle.dump((sk, g), fh)
    return sk, g


def _set_dir(case_set):
    """The folder of a case set: ``benchmark`` (benchmarks/) or ``holdout`` (benchmarks/holdout/)."""
    if case_set not in ("benchmark", "holdout"):
        raise ValueError(f"unknown case set {case_set!r}: benchmark or holdout")
    return os.path.join(ROOT, "benchmarks") if case_set == "benchmark" else os.path.join(ROOT, "benchmarks/holdout")


def cases(pert=None, filt="", case_set="benchmark"):
    out = []
    for case in sorted(glob.glob(os.path.join(_set_dir(case_set), "cases/*.json"))):
        c = json.load(open(case))
        if pert == "clean" and c["perturbation"] != "clean":
            continue
        if pert == "perturbed" and c["perturbation"] == "clean":
            continue
        if pert not in (None, "clean", "perturbed") and c["perturbation"] != pert:
            continue
        if filt and filt not in case:
            continue
        out.append(case)
    return out


def manifest(case_set="benchmark"):
    return json.load(open(os.path.join(_set_dir(case_set), "manifest.json")))


def result_joints(sk, deltas, t, scale, offset=(0.0, 0.0)):
    """§3 joints dict for a pose at drawing offset (tx, tz)."""
    h, tl = forward_kinematics(sk, deltas, t)
    h2 = project_to_drawing(h, scale, offset)
    t2 = project_to_drawing(tl, scale, offset)
    return {n: {"head_3d": h[i], "tail_3d": tl[i], "head_2d": h2[i], "tail_2d": t2[i]}
            for i, n in enumerate(sk.bone_names)}
