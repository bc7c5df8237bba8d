"""Packaging (issue 2, item 8): the built linux-x64 extension zip installs into Blender (bpy)
with ``extensions.package_install_files``, enables, and its "Pose from Drawing" operator keys
the Knight's armature from an SVG.

The Blender part runs in a subprocess of this Python with an isolated
``BLENDER_USER_RESOURCES`` (set before bpy is imported there), so neither the user's
Blender nor this pytest process's bpy is touched.  In that subprocess an import hook
resolves scipy, osqp, jinja2, markupsafe, svgpathtools and svgwrite only from the folder
Blender unpacks the extension's wheels into (``extensions/.local/lib/pythonX.Y/site-packages``)
— as in a real Blender, which has none of them, although this venv has them all — while
numpy comes from Blender's own (here: the venv's) copy.

The zip is built fresh (linux-x64 only, into pytest's tmp dir) with
``scripts/build_extension.py``'s :func:`build`, so the test checks the current source and
never races ``make extension``; wheels come from ``build/wheels-cache/`` (downloaded once).
Set ``GESTURE3D_EXTENSION_ZIP=/path/to/gesture3d-…-linux_x64.zip`` to test a given zip.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "scripts"))
import build_extension as bx  # noqa: E402

KNIGHT = REPO / "assets" / "kaykit" / "Knight.glb"
MODULE = "bl_ext.user_default.gesture3d"
BUNDLED_MODULES = ("scipy", "osqp", "jinja2", "markupsafe", "svgpathtools", "svgwrite")

# A standing figure about 500 units tall, y down: head, spine, arms, legs.
FIGURE_SVG = """<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 300 560" width="300" height="560">
  <g fill="none" stroke="black" stroke-width="4">
    <path d="M 120 55 A 30 30 0 1 1 180 55 A 30 30 0 1 1 120 55 Z"/>
    <line x1="150" y1="85" x2="150" y2="290"/>
    <path d="M 70 250 L 95 175 L 150 115 L 205 175 L 230 250"/>
    <path d="M 112 540 L 122 420 L 150 290 L 178 420 L 188 540"/>
  </g>
</svg>
"""

# Runs inside the subprocess: sys.argv = [script, zip, svg, knight]; prints one JSON line.
BLENDER_SCRIPT = r'''
import importlib, json, os, sys, tomllib, traceback
from pathlib import Path

out = {"errors": []}
def fail(msg):
    out["errors"].append(msg)

def fcurves_of(obj):
    """F-curves of obj's action: Blender 5.0 layered actions (layers/strips/channelbag(slot))
    and the 4.x ``action.fcurves``."""
    ad = obj.animation_data
    act = ad.action
    curves = []
    if getattr(act, "layers", None):
        slot = getattr(ad, "action_slot", None)
        for layer in act.layers:
            for strip in layer.strips:
                bag = strip.channelbag(slot) if slot is not None else None
                if bag is not None:
                    curves.extend(bag.fcurves)
    if not curves and hasattr(act, "fcurves"):
        curves = list(act.fcurves)
    return curves

try:
    zip_path, svg_path, knight = sys.argv[1:4]
    res = os.environ["BLENDER_USER_RESOURCES"]
    BUNDLED = ("scipy", "osqp", "jinja2", "markupsafe", "svgpathtools", "svgwrite")
    already = [m for m in BUNDLED if m in sys.modules]
    import bpy
    out["bpy_version"] = bpy.app.version_string
    ext_root = Path(bpy.utils.user_resource("EXTENSIONS"))
    out["extensions_dir"] = str(ext_root)
    if not str(ext_root).startswith(res):
        fail(f"extensions dir {ext_root} is not inside BLENDER_USER_RESOURCES={res}")
    site = ext_root / ".local" / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / "site-packages"
    already += [m for m in BUNDLED if m in sys.modules]
    if already:
        fail(f"imported before the extension was installed: {already}")

    class OnlyBundled:
        """Resolve the bundled packages from the extension's wheel folder only, as in a
        Blender that has none of them (this venv has them all)."""
        def find_spec(self, name, path=None, target=None):
            if name not in BUNDLED:
                return None
            import importlib.machinery
            spec = importlib.machinery.PathFinder.find_spec(name, [str(site)])
            if spec is None:
                raise ModuleNotFoundError(f"No module named {name!r} in the extension's wheels ({site})", name=name)
            return spec
    sys.meta_path.insert(0, OnlyBundled())

    before = set(sys.modules)
    repo = next((r for r in bpy.context.preferences.extensions.repos if r.module == "user_default"), None)
    if repo is None:
        raise RuntimeError("no 'user_default' extension repository in a fresh Blender profile")
    out["install"] = sorted(bpy.ops.extensions.package_install_files(
        filepath=zip_path, repo="user_default", enable_on_install=True))
    module = "bl_ext.user_default.gesture3d"
    if module not in bpy.context.preferences.addons:
        out["addon_enable"] = sorted(bpy.ops.preferences.addon_enable(module=module))
    out["enabled"] = module in bpy.context.preferences.addons
    out["has_operator"] = "pose_from_drawing" in dir(bpy.ops.gesture3d)
    # every operator the panels show (ui/panels.py)
    out["missing_operators"] = [n for n in ("pose_from_drawing", "draw_here", "cycle_solution", "pose_all_frames")
                                if n not in dir(bpy.ops.gesture3d)]
    out["panels"] = [n for n in ("GESTURE3D_PT_main", "GESTURE3D_PT_solutions", "GESTURE3D_PT_storyboard")
                     if not hasattr(bpy.types, n)]

    installed = Path(repo.directory) / "gesture3d"
    out["installed_dir"] = str(installed)
    manifest = tomllib.loads((installed / "blender_manifest.toml").read_text())
    wheels = manifest.get("build", {}).get("generated", {}).get("wheels", manifest.get("wheels", []))
    out["manifest_wheels"] = [w.rsplit("/", 1)[-1] for w in wheels]
    out["missing_wheels"] = [w for w in wheels if not (installed / w).is_file()]
    out["platforms"] = manifest.get("build", {}).get("generated", {}).get("platforms")
    out["site_packages"] = sorted(p.name for p in site.iterdir()) if site.is_dir() else []

    origins = {}
    for name in BUNDLED + ("numpy",):
        origins[name] = getattr(importlib.import_module(name), "__file__", None)
    out["origins"] = origins
    out["site"] = str(site)

    # A scene with the Knight, and the drawing chosen in the panel's settings.
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    bpy.ops.import_scene.gltf(filepath=knight)
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    out["armatures"] = [a.name for a in arms]
    arm = arms[0]
    scene = bpy.context.scene
    scene.frame_set(1)
    settings = scene.gesture3d
    settings.armature = arm
    settings.source = "SVG"
    settings.svg_path = svg_path
    settings.auto_scale = True
    settings.use_current_frame = True
    out["operator"] = sorted(bpy.ops.gesture3d.pose_from_drawing())

    ad = arm.animation_data
    out["has_action"] = bool(ad and ad.action)
    if out["has_action"]:
        curves = fcurves_of(arm)
        out["n_fcurves"] = len(curves)
        out["keyed_frames"] = sorted({round(k.co[0]) for fc in curves for k in fc.keyframe_points})
        out["keyed_bones"] = sorted({fc.data_path.split('"')[1] for fc in curves if fc.data_path.startswith("pose.bones[")})

    # Anything else the extension pulled from this venv would be missing in a real Blender,
    # which ships only what the bpy module depends on (numpy, requests, cython, zstandard and
    # their dependencies) besides its own scripts.
    import re, sysconfig
    from importlib import metadata
    def norm(name):
        return re.sub(r"[-_.]+", "-", name).lower()
    shipped, todo = set(), ["bpy"]
    while todo:
        try:
            reqs = metadata.requires(todo.pop()) or []
        except metadata.PackageNotFoundError:
            continue
        for req in reqs:
            if "extra ==" in req.partition(";")[2]:
                continue
            name = norm(re.match(r"[A-Za-z0-9_.\-]+", req).group(0))
            if name not in shipped:
                shipped.add(name)
                todo.append(name)
    allowed = {mod for mod, dists in metadata.packages_distributions().items()
               if any(norm(d) in shipped for d in dists)}
    out["blender_ships"] = sorted(shipped)
    venv_site = Path(sysconfig.get_paths()["purelib"]).resolve()
    bpy_dir = Path(bpy.utils.resource_path("LOCAL")).resolve().parent   # Blender's own files
    foreign = set()
    for name in set(sys.modules) - before:
        f = getattr(sys.modules[name], "__file__", None)
        top = name.split(".")[0]
        if not f or top in allowed:
            continue
        f = Path(f).resolve()
        if f.is_relative_to(venv_site) and not f.is_relative_to(bpy_dir):
            foreign.add(top)
    out["unbundled_imports"] = sorted(foreign)

    out["addon_disable"] = sorted(bpy.ops.preferences.addon_disable(module=module))
    out["disabled"] = module not in bpy.context.preferences.addons
except Exception:
    fail(traceback.format_exc())
print("GESTURE3D_RESULT " + json.dumps(out), flush=True)
'''


@pytest.fixture(scope="module")
def linux_zip(tmp_path_factory) -> Path:
    given = os.environ.get("GESTURE3D_EXTENSION_ZIP")
    if given:
        path = Path(given)
        assert path.is_file(), f"GESTURE3D_EXTENSION_ZIP={given} does not exist"
        return path
    work = tmp_path_factory.mktemp("extension")
    try:
        result = bx.build(["linux-x64"], dist_dir=work / "dist", stage_dir=work / "stage")
    except bx.BuildError as exc:
        pytest.fail(f"could not build the linux-x64 extension zip: {exc}", pytrace=False)
    return result.zips["linux-x64"]


def test_zip_contents(linux_zip):
    with zipfile.ZipFile(linux_zip) as zf:
        names = set(zf.namelist())
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert "__init__.py" in names, "the add-on's __init__.py must be at the zip root"
    generated = manifest["build"]["generated"]
    assert generated["platforms"] == ["linux-x64"]
    wheels = [w.rsplit("/", 1)[-1] for w in generated["wheels"]]
    dists = {bx.wheel_tags(w)[0] for w in wheels}
    assert dists == {bx.normalize(p) for p in bx.BUNDLED}, wheels
    assert "numpy" not in dists
    assert not any(n.startswith("wheels/numpy") for n in names)
    for w in generated["wheels"]:
        assert w.removeprefix("./") in names, f"{w} listed but not in the zip"
        assert any(bx.wheel_fits(w.rsplit("/", 1)[-1], "linux-x64", py) for py in ("3.11", "3.13")), w
    # Everything the extension imports has a wheel for Blender 4.2-5.0's CPython 3.11.
    assert {bx.wheel_tags(w)[0] for w in wheels if bx.wheel_fits(w, "linux-x64", "3.11")} == dists
    # Only the add-on's own files and the wheels: no tests, scripts, caches.
    stray = [n for n in names if n.startswith(("tests/", "scripts/", ".")) or "__pycache__" in n or n.endswith(".pyc")]
    assert not stray, stray
    # The build's own checks, on this zip too (GESTURE3D_EXTENSION_ZIP): among them every
    # wheel's Requires-Python / Requires-Dist met inside the zip, numpy's by Blender 4.2's.
    bx.check_zip(linux_zip, "linux-x64", ["3.11", "3.13"], tomllib.loads(bx.MANIFEST.read_text()))
    scipy_311 = [w for w in wheels if bx.wheel_tags(w)[0] == "scipy" and bx.wheel_fits(w, "linux-x64", "3.11")]
    assert [bx.wheel_version(w) for w in scipy_311] == [bx.PYTHON_PINS["3.11"]["scipy"]], scipy_311


def test_requirement_problems():
    def meta(*requires, python=">=3.11"):
        return "Metadata-Version: 2.1\nName: x\n" + f"Requires-Python: {python}\n" + \
            "".join(f"Requires-Dist: {r}\n" for r in requires)
    ok = {"a-1.0-py3-none-any.whl": meta("b>=2", "numpy>=1.23", "c; sys_platform == 'win32'",
                                         "d; extra == 'test'"),
          "b-2.1-cp311-cp311-manylinux_2_17_x86_64.whl": meta(),
          "osqp-1.1.3-cp311-cp311-manylinux_2_28_x86_64.whl": meta("joblib", "setuptools")}
    assert bx.requirement_problems(ok, "linux-x64", ["3.11"]) == []
    # Windows evaluates the marker: c is missing there; b's only wheel is for Linux.
    assert len(bx.requirement_problems(ok, "windows-x64", ["3.11"])) == 2
    # On CPython 3.13 b's cp311 wheel does not count.
    assert any("b>=2" in p for p in bx.requirement_problems(ok, "linux-x64", ["3.13"]))
    bad = {"scipy-1.17.1-cp311-cp311-manylinux_2_28_x86_64.whl": meta("numpy<2.7,>=1.26.4"),
           "e-1.0-py3-none-any.whl": meta("b<2", python=">=3.12")}
    problems = bx.requirement_problems({**ok, **bad}, "linux-x64", ["3.11"])
    assert any("numpy" in p and "1.24.3" in p for p in problems), problems
    assert any("b<2" in p for p in problems) and any("needs Python >=3.12" in p for p in problems), problems


def test_install_enable_and_pose(linux_zip, tmp_path):
    svg = tmp_path / "figure.svg"
    svg.write_text(FIGURE_SVG)
    script = tmp_path / "blender_install.py"
    script.write_text(BLENDER_SCRIPT)
    res = tmp_path / "blender_user"
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("BLENDER_USER_", "BLENDER_SYSTEM_")) and k != "PYTHONPATH"}
    env["BLENDER_USER_RESOURCES"] = str(res)
    # (a hung subprocess fails at the timeout; how long it takes is not asserted: the
    # machine's load sets it, and speed is measured by the benchmarks)
    proc = subprocess.run([sys.executable, str(script), str(linux_zip), str(svg), str(KNIGHT)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    lines = [l for l in proc.stdout.splitlines() if l.startswith("GESTURE3D_RESULT ")]
    assert lines, (f"the Blender subprocess printed no result (exit {proc.returncode}):\n"
                   f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    out = json.loads(lines[-1].split(" ", 1)[1])
    log = f"\n--- stdout ---\n{proc.stdout[-3000:]}\n--- stderr ---\n{proc.stderr[-3000:]}"
    assert not out["errors"], "\n".join(out["errors"]) + log

    # Installed into the isolated profile, enabled, operator registered.
    assert out["install"] == ["FINISHED"], log
    assert Path(out["installed_dir"]).is_relative_to(res)
    assert out.get("addon_enable", ["FINISHED"]) == ["FINISHED"], log
    assert out["enabled"] and out["has_operator"], log
    assert not out["missing_operators"], f"operators not registered: {out['missing_operators']}"
    assert not out["panels"], f"panels not registered: {out['panels']}"

    # The installed manifest's wheels are in the installed extension; numpy is not bundled.
    assert out["platforms"] == ["linux-x64"]
    assert not out["missing_wheels"], out["missing_wheels"]
    assert {bx.wheel_tags(w)[0] for w in out["manifest_wheels"]} == {bx.normalize(p) for p in bx.BUNDLED}
    assert not any(w.lower().startswith("numpy") for w in out["manifest_wheels"])
    assert "numpy" not in out["site_packages"], out["site_packages"]
    # Blender unpacked the wheels, and the extension runs on them (numpy: Blender's own).
    for name in BUNDLED_MODULES:
        assert out["origins"][name] and out["origins"][name].startswith(out["site"]), \
            f"{name} imported from {out['origins'][name]}, not the extension's wheels in {out['site']}"
    assert not out["origins"]["numpy"].startswith(out["site"])
    assert not out["unbundled_imports"], (
        f"the extension imports {out['unbundled_imports']} from this venv; Blender has no such module: "
        "bundle its wheel (scripts/build_extension.py BUNDLED + requirements.txt pin) or drop the import")

    # The operator posed and keyed the Knight.
    assert out["operator"] == ["FINISHED"], log
    assert out["has_action"], "the armature has no action after Pose from Drawing" + log
    assert out["n_fcurves"] > 0 and out["keyed_frames"] == [1], out
    assert len(out["keyed_bones"]) >= 5, out["keyed_bones"]

    assert out["addon_disable"] == ["FINISHED"] and out["disabled"], log


def test_staged_manifest_sets_top_level_lists():
    text = bx.staged_manifest(bx.MANIFEST.read_text(), ["./wheels/a-1-py3-none-any.whl"], ["linux-x64"])
    data = tomllib.loads(text)
    assert data["wheels"] == ["./wheels/a-1-py3-none-any.whl"]
    assert data["platforms"] == ["linux-x64"]
    assert data["id"] == "gesture3d" and "permissions" in data
    # Adds the keys before the first table when the source lacks them.
    data = tomllib.loads(bx.staged_manifest('id = "x"\n\n[permissions]\nfiles = "y"\n', [], ["windows-x64"]))
    assert data["wheels"] == [] and data["platforms"] == ["windows-x64"] and data["permissions"]["files"] == "y"
