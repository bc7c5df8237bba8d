"""The command line (CONVENTIONS §2).

``python scripts/gesture3d.py pose|batch ...`` — also runs inside Blender:
``blender -b --factory-startup --python-exit-code 1 --python scripts/gesture3d.py -- pose ...``.

Exit status: 0 posed; 2 bad input (one line on stderr: what is wrong and what to do);
1 internal error. Nothing is written on a non-zero exit: the output paths are checked and
every drawing is read and solved before any output file is written, and the files are
written under temporary names and moved into place together at the end.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import traceback

from .core.errors import Gesture3DInputError
from .core.files import StagedFiles

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2
FRAME_RANGE = (-1048574, 1048574)   # the frames Blender can go to (MINAFRAME, MAXFRAME)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        # no abbreviations: batch would read pose's --json as --json-dir, --frame as --frame-step
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, exit 2 (argparse prints usage otherwise)
        raise Gesture3DInputError(f"{message} (run with --help for the options)")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--character", required=True, help=".blend, .glb/.gltf or .fbx with a skinned armature")
    p.add_argument("--armature", default=None, help="armature object name when the file has several")
    p.add_argument("--bones", default=None, help="posing skeleton: comma-separated bone names")
    p.add_argument("--scale", default="auto", help="world units per SVG unit, or 'auto' (default)")
    p.add_argument("--output", default=None, help="save the posed scene as this .blend")
    p.add_argument("--method", default=None, help="solver: 'gesture3d_fit' (default: the paper's matcher and 3D "
                   "solve, then the mesh-contour fit), 'gesture3d' (the paper's pipeline alone) "
                   "or 'bind' (baseline)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="gesture3d.py", description="Pose a rigged character from gesture drawings (Gesture3D).")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    pose = sub.add_parser("pose", help="pose the character from one drawing")
    _common(pose)
    pose.add_argument("--drawing", required=True, help="the drawing, an .svg file")
    pose.add_argument("--frame", type=int, default=1, help="frame that receives the keyframe (default 1)")
    pose.add_argument("--json", default=None, help="write the result file (CONVENTIONS §3) here")
    pose.add_argument("--preview", default=None, help="write a PNG of the posed character over the drawing")
    batch = sub.add_parser("batch", help="key a storyboard: drawing i at start + i*step")
    _common(batch)
    batch.add_argument("--drawings", nargs="+", required=True, help="the drawings, .svg files, in order")
    batch.add_argument("--start-frame", type=int, default=1)
    batch.add_argument("--frame-step", type=int, default=1)
    batch.add_argument("--json-dir", default=None, help="write DIR/<drawing stem>.json per drawing")
    batch.add_argument("--independent", action="store_true",
                       help="pose each drawing on its own, as 'pose' would (default: the drawings are one "
                            "storyboard: each fit also starts from the pose before it, and at --scale auto "
                            "they share one scale found from them all)")
    return parser


def _check_output_path(path: str | None, ext: str, flag: str) -> None:
    """Bad input if ``path`` cannot be written: checked before anything is solved, so a
    bad output path never leaves the other outputs written."""
    if path is None:
        return
    if not path.lower().endswith(ext):
        raise Gesture3DInputError(f"{flag} '{path}' must end in {ext}: give a {ext} file name.")
    if os.path.isdir(path):
        raise Gesture3DInputError(f"{flag} '{path}' is a folder, not a file: remove it or choose another output path.")
    _check_folder(os.path.dirname(os.path.abspath(path)), path, flag)


def _check_folder(folder: str, path: str, flag: str) -> None:
    """``folder`` exists or can be made, and files can be created in it."""
    existing = folder
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise Gesture3DInputError(f"{flag} '{path}': '{existing}' is not a folder: choose another output path.")
    try:
        fd, probe = tempfile.mkstemp(prefix=".gesture3d-", dir=existing)
    except OSError as exc:
        raise Gesture3DInputError(
            f"{flag} '{path}': cannot write in '{existing}' ({exc.strerror}): choose another output path.") from None
    os.close(fd)
    os.unlink(probe)


def _json_dir_paths(json_dir: str, paths) -> list:
    """``DIR/<drawing stem>.json`` per drawing, each checked like an output path."""
    if os.path.exists(json_dir) and not os.path.isdir(json_dir):
        raise Gesture3DInputError(f"--json-dir '{json_dir}' is a file, not a folder: give a folder name.")
    stems = [os.path.splitext(os.path.basename(p))[0] for p in paths]
    if len(set(stems)) != len(stems):
        raise Gesture3DInputError("Two drawings share a file name, so their JSON files would collide in --json-dir: rename one.")
    outs = [os.path.join(json_dir, stem + ".json") for stem in stems]
    for out in outs:
        _check_output_path(out, ".json", "--json-dir")
    return outs


def _check_frames(args, paths, frames) -> None:
    """Every drawing keyed at its own frame, inside Blender's frame range."""
    lo, hi = FRAME_RANGE
    if args.command == "batch" and args.frame_step == 0 and len(paths) > 1:
        raise Gesture3DInputError(f"--frame-step 0 keys every drawing at frame {args.start_frame}, each over the "
                                  "one before: give a step other than 0.")
    for p, f in zip(paths, frames):
        if lo <= f <= hi:
            continue
        if args.command == "pose":
            raise Gesture3DInputError(f"--frame {f} is outside Blender's frame range ({lo} to {hi}): choose a frame in it.")
        raise Gesture3DInputError(f"--start-frame and --frame-step put {os.path.basename(p)} at frame {f}, outside "
                                  f"Blender's frame range ({lo} to {hi}): choose a smaller start or step.")


def _bone_list(text):
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise Gesture3DInputError("--bones is empty: give comma-separated bone names, or leave it out.")
    return names


def run(argv) -> int:
    """Run the command line on ``argv`` (without the program name); returns the exit code."""
    from .core.pipeline import DEFAULT_METHOD, check_scale, note_sequence_scale, shared_scales
    from .core.result_json import write_json_atomic
    from .core.svg_reader import read_svg

    args = build_parser().parse_args(argv)
    if args.command is None:
        raise Gesture3DInputError("Give a command: 'pose' or 'batch' (run with --help for the options).")
    t_start = time.perf_counter()
    scale = check_scale(args.scale)
    method = args.method or DEFAULT_METHOD
    _check_output_path(args.output, ".blend", "--output")
    if args.command == "pose":
        _check_output_path(args.json, ".json", "--json")
        _check_output_path(args.preview, ".png", "--preview")
        paths, frames = [args.drawing], [args.frame]
    else:
        paths = list(args.drawings)
        frames = [args.start_frame + i * args.frame_step for i in range(len(paths))]
        json_paths = _json_dir_paths(args.json_dir, paths) if args.json_dir else []
    _check_frames(args, paths, frames)
    drawings = [read_svg(p) for p in paths]            # bad drawings fail before anything is loaded

    from .blender.session import CharacterSession     # imports bpy
    session = CharacterSession.load(args.character, armature=args.armature, bones=_bone_list(args.bones))
    sequence = args.command == "batch" and not args.independent
    scales, probes = [scale] * len(drawings), [None] * len(drawings)
    if sequence and scale is None and method == DEFAULT_METHOD and len(drawings) > 1:
        # drawings of one storyboard at one size: one scale found from them all, each probed
        # where the rig stands at its frame (one at another size finds its own from its probe)
        probes = [session.probe_scale(d, frame=f) for d, f in zip(drawings, frames)]
        _, scales = shared_scales(probes)
    results, previous = [], None
    for d, f, s, probe in zip(drawings, frames, scales, probes):
        results.append(session.solve(d, scale=s, method=method, frame=f, previous=previous,
                                     scale_probe=probe if s is None else None))
        if s is not None and scale is None:
            note_sequence_scale(results[-1], probe)
        if sequence:
            # a storyboard's drawings in order: this pose is one more start of the next fit
            previous = (results[-1], session.skeleton)
    # Every solve succeeded: now write into the scene, then the files.
    dicts, warnings = [], []
    for p, r, f in zip(paths, results, frames):
        dicts.append(session.apply(r, frame=f))
        warning = session.constraint_warning()
        if warning:
            warnings.append(f"warning: {os.path.basename(p)} at frame {f}: {warning}")
    for d in dicts:
        d["timings_s"]["command"] = time.perf_counter() - t_start
    staged = StagedFiles()                             # published together, or none of them
    try:
        if args.command == "pose":
            if args.preview:
                from .blender.preview import write_preview
                write_preview(session, drawings[0], results[0], staged.path(args.preview))
            if args.json:
                write_json_atomic(dicts[0], staged.path(args.json))
        else:
            for out, d in zip(json_paths, dicts):
                write_json_atomic(d, staged.path(out))
        if args.output:
            from .blender.scene_io import save_blend_atomic
            save_blend_atomic(staged.path(args.output))
        staged.publish()
    finally:
        staged.discard()
    for p, d, f, r in zip(paths, dicts, frames, results):
        label = " (bind baseline)" if d["energy"].get("method") == "bind" else ""
        # to give as --scale to the next drawings
        if scale is not None:
            found = ""
        elif "scale_shared_factor" in r.energy:
            found = " found (auto, one for the batch)"
        else:
            found = " found (auto)"
        print(f"posed {d['armature']} from {os.path.basename(p)} at frame {f}{label}: "
              f"{len(d['posing_bones'])} bones, scale {r.scale:.4g}{found}, solve {d['timings_s']['total']:.2f} s"
              f"{r.undrawn_note()}")
    for w in warnings:
        print(w, file=sys.stderr)
    return EXIT_OK


def main(argv=None) -> int:
    """Entry point: handles Blender's ``--`` argument separator and the exit codes."""
    if argv is None:
        argv = sys.argv[1:]
        if "--" in sys.argv:
            argv = sys.argv[sys.argv.index("--") + 1:]
    try:
        return run(list(argv))
    except Gesture3DInputError as exc:
        print(f"gesture3d: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except Exception:
        traceback.print_exc()
        print("gesture3d: internal error (a bug): please report it with the traceback above.", file=sys.stderr)
        return EXIT_INTERNAL
