"""The command line (CONVENTIONS §2–3): results, exit codes, bad input, nothing written."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import FIGURE_SVG, KNIGHT, ROOT

SCRIPT = os.path.join(ROOT, "scripts", "gesture3d.py")


def run_cli(*args):
    p = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope="module")
def bad_characters(tmp_path_factory):
    """.blend files that are wrong in one way each, built with bpy in a subprocess."""
    out = tmp_path_factory.mktemp("chars")
    code = f"""
import bpy, sys
def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)
def save(name):
    bpy.ops.wm.save_as_mainfile(filepath=r"{out}/" + name)
fresh(); bpy.ops.mesh.primitive_cube_add(); save("no_armature.blend")
fresh(); bpy.ops.object.armature_add(); bpy.ops.mesh.primitive_cube_add(location=(3, 0, 0)); save("no_skinned_mesh.blend")
fresh(); bpy.ops.object.armature_add(); arm = bpy.context.object
bpy.ops.mesh.primitive_cube_add(); cube = bpy.context.object
mod = cube.modifiers.new("Armature", "ARMATURE"); mod.object = arm; save("no_weights.blend")
fresh(); bpy.ops.import_scene.gltf(filepath=r"{KNIGHT}"); bpy.ops.import_scene.gltf(filepath=r"{KNIGHT}"); save("two_armatures.blend")
"""
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=300)
    return out


def test_pose_writes_result_following_conventions(tmp_path):
    out_json, out_blend, out_png = tmp_path / "r.json", tmp_path / "r.blend", tmp_path / "r.png"
    code, stdout, stderr = run_cli("pose", "--character", KNIGHT, "--drawing", FIGURE_SVG, "--frame", "7",
                                   "--json", str(out_json), "--output", str(out_blend), "--preview", str(out_png))
    assert code == 0, stderr
    data = json.loads(out_json.read_text())
    assert data["version"] == 1 and data["armature"] == "Rig_Medium"
    assert data["scale"] > 0
    assert set(data["timings_s"]) >= {"total", "match_2d", "depth_3d"}
    assert isinstance(data["energy"], dict)
    # Every bone of the armature, each with four 2- or 3-vectors.
    assert len(data["joints"]) == 23 and "handslot.l" in data["joints"] and "root" in data["joints"]
    for j in data["joints"].values():
        assert len(j["head_2d"]) == 2 and len(j["tail_2d"]) == 2 and len(j["head_3d"]) == 3 and len(j["tail_3d"]) == 3
        assert np.all(np.isfinite(j["head_3d"] + j["tail_3d"] + j["head_2d"] + j["tail_2d"]))
    assert "hips" in data["posing_bones"] and "handslot.l" not in data["posing_bones"]
    # 2D is in the drawing's units: the joints lie over the drawing's box (viewBox 400 x 600).
    heads = np.array([j["head_2d"] for j in data["joints"].values()])
    assert heads[:, 0].min() > -50 and heads[:, 0].max() < 450 and heads[:, 1].min() > -50 and heads[:, 1].max() < 650
    # 2D and 3D agree through the drawing frame: u = (X - tx)/s, v = -(Z - tz)/s.
    h3 = np.array([j["head_3d"] for j in data["joints"].values()])
    s = data["scale"]
    assert np.allclose(np.diff(heads[:, 0]) * s, np.diff(h3[:, 0]), atol=1e-6)
    assert np.allclose(-np.diff(heads[:, 1]) * s, np.diff(h3[:, 2]), atol=1e-6)
    assert out_blend.stat().st_size > 10000 and out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for f in (out_json, out_blend, out_png):  # readable like any new file, not private temporaries
        assert f.stat().st_mode & 0o044 == 0o044
    assert "bind baseline" in stdout or "gesture3d" in data["energy"].get("method", "")
    assert f"scale {data['scale']:.4g} found (auto)" in stdout, stdout   # to reuse as --scale


def test_batch_keys_each_drawing_at_its_frame(tmp_path):
    import shutil
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    shutil.copy(FIGURE_SVG, a)
    shutil.copy(FIGURE_SVG, b)
    code, _, stderr = run_cli("batch", "--character", KNIGHT, "--drawings", str(a), str(b), "--start-frame", "10",
                              "--frame-step", "5", "--json-dir", str(tmp_path / "js"), "--output", str(tmp_path / "s.blend"))
    assert code == 0, stderr
    assert sorted(os.listdir(tmp_path / "js")) == ["a.json", "b.json"]
    check = f"""
import bpy
bpy.ops.wm.open_mainfile(filepath=r"{tmp_path / 's.blend'}")
arm = bpy.data.objects["Rig_Medium"]
act = arm.animation_data.action
try:
    curves = list(act.fcurves)
except AttributeError:
    curves = []
if not curves:
    slot = arm.animation_data.action_slot
    curves = list(act.layers[0].strips[0].channelbag(slot).fcurves)
frames = sorted({{round(k.co[0]) for c in curves for k in c.keyframe_points}})
print("FRAMES", frames)
"""
    p = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, timeout=300)
    assert "FRAMES [10, 15]" in p.stdout, p.stdout + p.stderr


BAD_SVG_TEXT = {
    "malformed.svg": "<svg xmlns='http://www.w3.org/2000/svg'><path d='M0 0 L 10 10'></svg",
    "empty.svg": "<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 10 10'><text>hi</text></svg>",
}


@pytest.mark.parametrize("case, needle", [
    ("missing_drawing", "does not exist"),
    ("malformed.svg", "XML"),
    ("empty.svg", "no visible strokes"),
    ("not_utf8.svg", "svg"),
    ("missing_character", "does not exist"),
    ("character_folder", "is a folder"),
    ("no_armature.blend", "no armature"),
    ("no_skinned_mesh.blend", "deforms no mesh"),
    ("no_weights.blend", "no skin weights"),
    ("two_armatures.blend", "several armatures"),
    ("unknown_bone", "Unknown bone name"),
    ("bad_scale", "Scale"),
    ("wrong_scale", "times smaller than the drawing"),  # 0.5: the figure drawn ~100 m tall
    ("bad_option", "unrecognized"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(case, needle, tmp_path, bad_characters):
    drawing, character, extra = FIGURE_SVG, KNIGHT, []
    if case in BAD_SVG_TEXT:
        drawing = tmp_path / case
        drawing.write_text(BAD_SVG_TEXT[case])
    elif case == "not_utf8.svg":
        drawing = tmp_path / case
        drawing.write_bytes(b"\xff\xfe\x00<svg>\x80\x81")
    elif case == "missing_drawing":
        drawing = tmp_path / "nope.svg"
    elif case == "missing_character":
        character = tmp_path / "nope.glb"
    elif case == "character_folder":
        character = tmp_path / "knight.glb"
        character.mkdir()
    elif case.endswith(".blend"):
        character = bad_characters / case
    elif case == "unknown_bone":
        extra = ["--bones", "hips,spine,nosuchbone"]
    elif case == "bad_scale":
        extra = ["--scale", "-3"]
    elif case == "wrong_scale":
        extra = ["--scale", "0.5"]
    elif case == "bad_option":
        extra = ["--colour", "red"]
    outs = [tmp_path / "o.json", tmp_path / "o.blend", tmp_path / "o.png"]
    code, _, stderr = run_cli("pose", "--character", str(character), "--drawing", str(drawing), *extra,
                              "--json", str(outs[0]), "--output", str(outs[1]), "--preview", str(outs[2]))
    assert code == 2, stderr
    lines = [l for l in stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("gesture3d: error: "), stderr
    assert needle.lower() in lines[0].lower()
    assert not any(o.exists() for o in outs)
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".gesture3d-")]


def test_batch_with_one_bad_drawing_writes_nothing(tmp_path):
    bad = tmp_path / "bad.svg"
    bad.write_text(BAD_SVG_TEXT["empty.svg"])
    code, _, stderr = run_cli("batch", "--character", KNIGHT, "--drawings", FIGURE_SVG, str(bad),
                              "--json-dir", str(tmp_path / "js"), "--output", str(tmp_path / "s.blend"))
    assert code == 2 and "bad.svg" in stderr
    assert not (tmp_path / "js").exists() and not (tmp_path / "s.blend").exists()


def _one_error_line(stderr):
    lines = [l for l in stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("gesture3d: error: "), stderr
    return lines[0]


def _snapshot(folder):
    """{relative path: bytes or 'dir'} of everything under ``folder``."""
    out = {}
    for base, dirs, files in os.walk(folder):
        for d in dirs:
            out[os.path.relpath(os.path.join(base, d), folder)] = "dir"
        for f in files:
            p = os.path.join(base, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = fh.read()
    return out


@pytest.mark.parametrize("case, needle", [
    ("json_under_a_file", "not a folder"),
    ("output_is_a_folder", "is a folder"),
    ("preview_is_a_folder", "is a folder"),
    ("output_in_unwritable_folder", "cannot write"),
])
def test_unwritable_output_exits_2_and_leaves_the_other_outputs_alone(case, needle, tmp_path):
    """A bad output path is bad input found before anything is written: the outputs that
    can be written are not written either, and existing files keep their contents."""
    outs = {"--json": tmp_path / "o.json", "--output": tmp_path / "o.blend", "--preview": tmp_path / "o.png"}
    for o in outs.values():
        o.write_bytes(b"old")
    (tmp_path / "afile").write_text("x")
    if case == "json_under_a_file":
        outs["--json"] = tmp_path / "afile" / "sub" / "o.json"
    elif case == "output_is_a_folder":
        outs["--output"] = tmp_path / "folder.blend"
        outs["--output"].mkdir()
    elif case == "preview_is_a_folder":
        outs["--preview"] = tmp_path / "folder.png"
        outs["--preview"].mkdir()
    else:
        if not os.path.isdir("/proc/self"):
            pytest.skip("needs Linux /proc (a folder nobody can write in)")
        outs["--output"] = "/proc/gesture3d-test.blend"
    before = _snapshot(tmp_path)
    args = [a for flag, path in outs.items() for a in (flag, str(path))]
    code, _, stderr = run_cli("pose", "--character", KNIGHT, "--drawing", FIGURE_SVG, "--method", "bind", *args)
    assert code == 2, stderr
    assert needle in _one_error_line(stderr)
    assert _snapshot(tmp_path) == before


def test_batch_json_dir_problem_at_drawing_3_of_5_writes_nothing(tmp_path):
    """The third of five JSON files cannot be written (a folder has its name): the first
    two are not written either, and the exit is a bad-input one."""
    import shutil
    names = [f"d{i}.svg" for i in range(1, 6)]
    for n in names:
        shutil.copy(FIGURE_SVG, tmp_path / n)
    (tmp_path / "js" / "d3.json").mkdir(parents=True)
    (tmp_path / "s.blend").write_bytes(b"old")
    before = _snapshot(tmp_path)
    code, _, stderr = run_cli("batch", "--character", KNIGHT, "--drawings", *[str(tmp_path / n) for n in names],
                              "--method", "bind", "--json-dir", str(tmp_path / "js"), "--output", str(tmp_path / "s.blend"))
    assert code == 2, stderr
    assert "d3.json" in _one_error_line(stderr)
    assert _snapshot(tmp_path) == before


def test_batch_json_dir_that_is_a_file_exits_2(tmp_path):
    (tmp_path / "js").write_text("x")
    code, _, stderr = run_cli("batch", "--character", KNIGHT, "--drawings", FIGURE_SVG,
                              "--method", "bind", "--json-dir", str(tmp_path / "js"))
    assert code == 2, stderr
    assert "--json-dir" in _one_error_line(stderr)
    assert (tmp_path / "js").read_text() == "x"


def test_a_failed_save_publishes_none_of_the_outputs(tmp_path):
    """Outputs are published together: when the .blend cannot be saved (an internal
    failure here), the JSON and the preview already made are not left behind."""
    outs = [tmp_path / "o.json", tmp_path / "o.png", tmp_path / "o.blend"]
    for o in outs:
        o.write_bytes(b"old")
    code = f"""
import os, sys
sys.path.insert(0, {ROOT!r})
import gesture3d_addon.blender.scene_io as scene_io
def boom(path):
    raise OSError(28, "No space left on device")
scene_io.save_blend_atomic = boom
from gesture3d_addon.cli import main
rc = main(["pose", "--character", {KNIGHT!r}, "--drawing", {FIGURE_SVG!r}, "--method", "bind",
           "--json", {str(outs[0])!r}, "--preview", {str(outs[1])!r}, "--output", {str(outs[2])!r}])
sys.stdout.flush(); sys.stderr.flush()
os._exit(rc)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 1, p.stderr
    assert sorted(os.listdir(tmp_path)) == ["o.blend", "o.json", "o.png"]
    assert all(o.read_bytes() == b"old" for o in outs)


@pytest.mark.parametrize("command, extra, needle", [
    ("pose", ["--frame", "2000000"], "frame range"),
    ("pose", ["--frame", "99999999999"], "frame range"),
    ("pose", ["--frame", "-1048575"], "frame range"),
    ("batch", ["--start-frame", "1048573"], "frame range"),
    ("batch", ["--frame-step", "0"], "--frame-step"),
])
def test_frame_outside_blenders_range_exits_2(command, extra, needle, tmp_path):
    out = tmp_path / "o.blend"
    drawing = ["--drawing", FIGURE_SVG] if command == "pose" else ["--drawings", FIGURE_SVG, FIGURE_SVG, FIGURE_SVG]
    code, _, stderr = run_cli(command, "--character", KNIGHT, *drawing, "--method", "bind", *extra, "--output", str(out))
    assert code == 2, stderr
    assert needle in _one_error_line(stderr)
    assert not out.exists()


def test_pose_at_blenders_last_frame_keys_that_frame(tmp_path):
    code, stdout, stderr = run_cli("pose", "--character", KNIGHT, "--drawing", FIGURE_SVG, "--method", "bind",
                                   "--frame", "1048574", "--scale", "0.005")
    assert code == 0, stderr
    assert "at frame 1048574" in stdout and "scale 0.005," in stdout   # given: not "found"


@pytest.mark.parametrize("option", [["--json", "x.json"], ["--frame", "5"]])
def test_batch_does_not_take_an_abbreviation_of_its_options(option, tmp_path):
    """``batch --json X`` is not ``--json-dir X`` nor ``--frame 5`` ``--frame-step 5``:
    pose's options given to batch are refused, not silently reinterpreted."""
    code, _, stderr = run_cli("batch", "--character", KNIGHT, "--drawings", FIGURE_SVG, "--method", "bind",
                              *[str(tmp_path / o) if o.endswith(".json") else o for o in option])
    assert code == 2, stderr
    assert "unrecognized" in _one_error_line(stderr)
    assert not os.listdir(tmp_path)


def test_bones_that_are_not_connected_exit_2(tmp_path):
    code, _, stderr = run_cli("pose", "--character", KNIGHT, "--drawing", FIGURE_SVG, "--method", "gesture3d",
                              "--bones", "hand.l,foot.r", "--json", str(tmp_path / "o.json"))
    assert code == 2, stderr
    line = _one_error_line(stderr)
    assert "not connected" in line and "hips" in line
    assert not os.listdir(tmp_path)


def test_batch_on_a_rig_whose_object_moves_poses_each_frame_where_the_rig_is(tmp_path):
    """A rig carried by object animation (here an Empty parent keyed to move and turn 90°
    between frames 1 and 20, the armature current at frame 1): each drawing is solved and
    keyed for where the rig stands at its own frame — its result's *_3d are Blender's
    evaluated world bones there, and the pose is that of the same rig standing still at
    that placement (not the placement of the frame the file was saved at)."""
    import shutil
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    shutil.copy(FIGURE_SVG, a)
    shutil.copy(FIGURE_SVG, b)
    build = f"""
import math, bpy
def knight():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=r"{KNIGHT}")
    e = bpy.data.objects.new("Carrier", None)
    bpy.context.scene.collection.objects.link(e)
    bpy.data.objects["Rig_Medium"].parent = e
    return e
e = knight()
e.keyframe_insert("location", frame=1); e.keyframe_insert("rotation_euler", frame=1)
e.location = (2.0, 1.0, 0.0); e.rotation_euler = (0.0, 0.0, math.radians(90))
e.keyframe_insert("location", frame=20); e.keyframe_insert("rotation_euler", frame=20)
bpy.context.scene.frame_set(1)
bpy.ops.wm.save_as_mainfile(filepath=r"{tmp_path / 'moving.blend'}")
e = knight()
e.location = (2.0, 1.0, 0.0); e.rotation_euler = (0.0, 0.0, math.radians(90))
bpy.ops.wm.save_as_mainfile(filepath=r"{tmp_path / 'still.blend'}")
"""
    subprocess.run([sys.executable, "-c", build], check=True, capture_output=True, timeout=300)
    common = ("--method", "gesture3d", "--scale", "0.004")
    code, _, stderr = run_cli("batch", "--character", str(tmp_path / "moving.blend"), "--drawings", str(a), str(b),
                              "--start-frame", "1", "--frame-step", "19", "--json-dir", str(tmp_path / "js"),
                              "--output", str(tmp_path / "posed.blend"), *common)
    assert code == 0, stderr
    for name, character in (("still_1", KNIGHT), ("still_20", str(tmp_path / "still.blend"))):
        code, _, stderr = run_cli("pose", "--character", character, "--drawing", FIGURE_SVG,
                                  "--json", str(tmp_path / f"{name}.json"), *common)
        assert code == 0, stderr
    check = f"""
import json, bpy
bpy.ops.wm.open_mainfile(filepath=r"{tmp_path / 'posed.blend'}")
arm = bpy.data.objects["Rig_Medium"]
gap = 0.0
for frame, name in ((1, "a"), (20, "b")):
    bpy.context.scene.frame_set(frame)
    bpy.context.view_layer.update()
    data = json.load(open(r"{tmp_path / 'js'}/" + name + ".json"))
    for bone, j in data["joints"].items():
        pb = arm.pose.bones[bone]
        for key, p in (("head_3d", pb.head), ("tail_3d", pb.tail)):
            gap = max(gap, ((arm.matrix_world @ p) - type(p)(j[key])).length)
print("GAP", gap)
"""
    p = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, timeout=300)
    gaps = [float(line.split()[1]) for line in p.stdout.splitlines() if line.startswith("GAP")]
    assert gaps and gaps[0] < 1e-5, p.stdout + p.stderr
    for name, still in (("a", "still_1"), ("b", "still_20")):
        got = json.loads((tmp_path / "js" / f"{name}.json").read_text())["joints"]
        want = json.loads((tmp_path / f"{still}.json").read_text())["joints"]
        for bone in want:
            assert np.allclose(got[bone]["head_2d"], want[bone]["head_2d"], atol=1e-3), (name, bone)
            assert np.allclose(got[bone]["head_3d"], want[bone]["head_3d"], atol=1e-5), (name, bone)


@pytest.mark.parametrize("independent", [False, True])
def test_batch_starts_each_fit_from_the_pose_before(tmp_path, monkeypatch, independent):
    """``batch`` solves drawing i with drawing i-1's result as a start (the storyboard's
    default); ``--independent`` solves each alone; ``pose`` has no drawing before."""
    import bpy
    from gesture3d_addon import cli
    from gesture3d_addon.blender.session import CharacterSession
    bpy.ops.wm.read_factory_settings(use_empty=True)
    real = CharacterSession.solve
    calls = []

    def solve(self, drawing, **kw):
        result = real(self, drawing, **kw)
        calls.append((kw.get("previous"), result, self.skeleton))
        return result

    monkeypatch.setattr(CharacterSession, "solve", solve)
    args = ["batch", "--character", KNIGHT, "--drawings", FIGURE_SVG, FIGURE_SVG, FIGURE_SVG,
            "--method", "bind", "--scale", "0.0051"] + (["--independent"] if independent else [])
    assert cli.run(args) == 0
    (p0, r0, s0), (p1, r1, s1), (p2, _, _) = calls
    assert p0 is None
    if independent:
        assert p1 is None and p2 is None
    else:
        assert p1[0] is r0 and p1[1] is s0 and p2[0] is r1 and p2[1] is s1
    calls.clear()
    assert cli.run(["pose", "--character", KNIGHT, "--drawing", FIGURE_SVG, "--method", "bind"]) == 0
    assert [c[0] for c in calls] == [None]
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.mark.parametrize("independent", [False, True])
def test_batch_at_auto_scale_finds_one_scale_for_the_drawings(tmp_path, monkeypatch, capsys, independent):
    """``batch`` at ``--scale auto`` with the default method: each drawing is probed, and
    all are solved at the median scale, but one probed more than 10% off (drawn at another
    size) finds its own from its probe, not probed again; the stdout lines say which.
    ``--independent``: no probes, each drawing at ``auto`` on its own. (The probe and the
    solve are stand-ins: the scales and probes passed are what is tested.)"""
    import bpy
    import shutil
    from conftest import stand_in_probes_and_solves
    from gesture3d_addon import cli
    bpy.ops.wm.read_factory_settings(use_empty=True)
    given = []
    scales = stand_in_probes_and_solves(monkeypatch, [0.0050, 0.0052, 0.0080], 0.005, 0.0051, given)
    drawings = [str(tmp_path / n) for n in ("a.svg", "b.svg", "c.svg")]
    for d in drawings:
        shutil.copy(FIGURE_SVG, d)
    args = ["batch", "--character", KNIGHT, "--drawings", *drawings,
            "--json-dir", str(tmp_path / "js")] + (["--independent"] if independent else [])
    assert cli.run(args) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("posed ")]
    assert len(lines) == 3
    if independent:
        assert scales == [None, None, None] and given == [None, None, None]
        assert all("found (auto)" in line for line in lines)
    else:
        assert scales == [0.0052, 0.0052, None]          # the median of 5.0, 5.2 and 8.0
        assert given == [None, None, (0.005, 0.0080, 0.25)]
        assert [("one for the batch" in line) for line in lines] == [True, True, False]
        with open(tmp_path / "js" / "a.json") as f:
            energy = json.load(f)["energy"]
        assert energy["scale_shared_factor"] == pytest.approx(0.0052 / 0.005)
    bpy.ops.wm.read_factory_settings(use_empty=True)
