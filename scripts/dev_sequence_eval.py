"""Storyboards: each drawing posed on its own against posed with the previous drawing's pose
as one more start of the fit (``solve_pose(start_pose=)``), and at ``--scale auto`` against
one scale for the sequence (``pipeline.sequence_scales``); both are the storyboard's and
``batch``'s default. Modes: ``independent``, ``previous`` (at the cases' scale, or each
drawing's own ``auto`` with ``--scale-auto``), ``shared`` (the sequence's one scale, with
the previous pose as a start).

The sequences are clip frames four to six apart of five characters' clips, drawn like the
benchmark's clean cases (``make_benchmark.generate``) into ``out/sequences/cases``; each
is posed in frame order, one character session per sequence, at the drawings' own scale,
with the default method.

    python scripts/dev_sequence_eval.py                      # generate, pose both ways, compare
    python scripts/dev_sequence_eval.py --sequences knight_throw,mage_interact --modes previous
    python scripts/dev_sequence_eval.py --no-generate --scale-auto      # at the scale auto finds

Session 27 (December 2026), 40 drawings of the five sequences below, with the solver of
the benchmark (40c6f27), in two processes side by side on 2 cores (so each drawing's two
times are alike, not a single solve's): successes 31 -> 34 (knight_throw 6 -> 6, mage_interact 7 -> 8,
barbarian_use_item 7 -> 8, knight_pickup 6 -> 6, cesiumman_anim_0 5 -> 6: 4 gained,
knight_pickup f006 lost), PCK@0.05 95.6 -> 97.4%, mean bone angle 13.4 -> 10.8 degrees;
16 drawings end at a lower fit energy, 11 at a higher one (an added start changes the
search's path), the first drawing of each sequence is the very same; the solve time about
the same (median per-drawing ratio 0.94). First measured with a scratch version of the
same start on knight_throw and mage_interact (13 -> 14 of 16), then checked on the other
three, chosen after that (18 -> 20 of 24), then re-run with the committed code (these
numbers: ``--sequences knight_throw,mage_interact`` and the other three, side by side).

At ``--scale auto`` (``--no-generate --scale-auto``, and ``--modes shared``), the same 40:
each drawing's own ``auto`` passes 25 (PCK@0.05 92.9%, mean angle 17.5 degrees), with the
previous pose 30 (97.0%, 13.0), one scale for the sequence with the previous pose 35
(98.1%, 11.0; the shared scales 0.99-1.008 of the truth; knight_throw 8, mage_interact 5,
barbarian_use_item 8, knight_pickup 8, cesiumman_anim_0 6). Those runs shared the 2 cores
four ways; knight_throw's 8 alone on the machine (another job's reviews running): each
drawing's own ``auto`` 95 s in all (median 10.5 s a drawing), one scale 83 s (the 8
probes 25 s, the 8 solves 57 s).

Session 31 (2026-12-25), after the fit's steps were made to keep rotations (52075a8),
three runs side by side on the 2 cores (times not compared): ``--modes previous`` with the
current solver (a3986fc) 33 of 40 (PCK@0.05 97.0%, mean angle 11.8; knight_throw 6,
mage_interact 7, barbarian_use_item 8, knight_pickup 6, cesiumman_anim_0 6), with the
solver just before it (ecd5921, a worktree run on the same cases with ``--no-generate
--cases-dir``) 35 (98.0%, 10.1; knight_throw 8): 17 drawings to the digit; lost
knight_throw f022 (10.8 -> 40.9 deg) and f026 (10.1 -> 20.1), knight_pickup f018 (5.1 ->
25.5), gained knight_pickup f006 (27.4 -> 14.3). ``--no-generate --scale-auto --modes
shared`` with the current solver: 35 of 40 (98.5%, 11.2; knight_throw 7, mage_interact 5,
barbarian_use_item 8, knight_pickup 8, cesiumman_anim_0 7).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

#: (character, clip, frames, yaw, pitch): one storyboard each, its drawings in frame order
SEQUENCES = {
    "knight_throw": ("knight", "Throw", range(2, 31, 4), 25.0, 0.0),
    "mage_interact": ("mage", "Interact", range(2, 31, 4), -30.0, 3.0),
    "barbarian_use_item": ("barbarian", "Use_Item", range(2, 31, 4), 35.0, -4.0),
    "knight_pickup": ("knight", "PickUp", range(2, 31, 4), -35.0, 2.0),
    "cesiumman_anim_0": ("cesiumman", "Anim_0", range(4, 47, 6), -20.0, 0.0),
}
MODES = ("independent", "previous", "shared")
CASES = ROOT / "out" / "sequences" / "cases"


def generate(names, cases_dir: Path) -> None:
    """Draw the sequences' frames (clean and the generator's perturbed variants)."""
    import make_benchmark as mb
    poses = [(c, clip, f, yaw, pitch) for n in names
             for c, clip, frames, yaw, pitch in [SEQUENCES[n]] for f in frames]
    mb.generate(cases_dir, poses=poses, log=lambda *_: None)


def pose_sequence(name: str, mode: str, cases_dir: Path, scale_auto: bool = False) -> list[dict]:
    """Pose one sequence's clean drawings in order (at their own scale, or ``scale_auto``:
    at the scale ``auto`` finds); one row of §5 metrics per drawing."""
    from benchlib import metrics as M
    from benchlib.svgio import drawing_diagonal, read_svg_polylines
    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core.svg_reader import read_svg
    files = sorted(cases_dir.glob(f"{name}_f*_clean.json"))
    if not files:
        raise SystemExit(f"no cases of {name} in {cases_dir}: run without --no-generate first")
    session, rows, previous, shared = None, [], None, None
    for path in files:
        truth = json.loads(path.read_text())
        if session is None:
            session = CharacterSession.load(str((path.parent / truth["character"]).resolve()))
            parents = {b.name: (b.parent.name if b.parent else None) for b in session.armature.data.bones}
        if mode == "shared" and shared is None:
            from gesture3d_addon.core.pipeline import sequence_scales
            shared = sequence_scales(session.skeleton, [read_svg(str(f.with_suffix(".svg"))) for f in files],
                                     session.graph)[1]
        svg = path.with_suffix(".svg")
        t0 = time.perf_counter()
        scale = shared[len(rows)] if mode == "shared" else ("auto" if scale_auto else truth["scale"])
        result = session.solve(read_svg(str(svg)), scale=scale, frame=1,
                               previous=previous if mode in ("previous", "shared") else None)
        data = session.apply(result, frame=1)
        wall = time.perf_counter() - t0
        previous = (result, session.skeleton)
        m = M.case_metrics(data["joints"], truth, parents, drawing_diagonal(read_svg_polylines(str(svg))))
        rows.append({"name": path.stem, "pck05": m["pck05"], "angle_mean": m["angle_mean"],
                     "scale_factor": result.scale / truth["scale"],
                     "success": m["success"], "fit_energy": result.energy.get("fit"), "wall_s": wall})
        print(f"  {mode:11s} {path.stem:34s} PCK@0.05 {m['pck05']:.2f}  angle {m['angle_mean']:5.1f}  "
              f"success {int(m['success'])}  fit energy {result.energy.get('fit', float('nan')):.4f}  {wall:.1f} s",
              flush=True)
    return rows


def summary(rows_by_mode: dict) -> str:
    lines = []
    for mode, rows in rows_by_mode.items():
        lines.append(f"{mode:11s} {len(rows)} drawings: successes {sum(r['success'] for r in rows)}, "
                     f"PCK@0.05 {100 * np.mean([r['pck05'] for r in rows]):.1f}%, "
                     f"mean bone angle {np.mean([r['angle_mean'] for r in rows]):.1f} deg, "
                     f"solve median {np.median([r['wall_s'] for r in rows]):.1f} s")
    if all(m in rows_by_mode for m in MODES):
        a, b = rows_by_mode["independent"], rows_by_mode["previous"]
        gained = [y["name"] for x, y in zip(a, b) if y["success"] and not x["success"]]
        lost = [y["name"] for x, y in zip(a, b) if x["success"] and not y["success"]]
        lower = sum(y["fit_energy"] < x["fit_energy"] - 1e-12 for x, y in zip(a, b))
        higher = sum(y["fit_energy"] > x["fit_energy"] + 1e-12 for x, y in zip(a, b))
        ratio = np.median([y["wall_s"] / x["wall_s"] for x, y in zip(a, b)])
        lines.append(f"previous against independent: gained {gained}, lost {lost}; fit energy lower on "
                     f"{lower}, higher on {higher}; solve time ratio median {ratio:.2f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sequences", default=",".join(SEQUENCES), help="comma-separated names of SEQUENCES")
    ap.add_argument("--modes", default=",".join(MODES), help="independent, previous or both")
    ap.add_argument("--cases-dir", default=str(CASES))
    ap.add_argument("--no-generate", action="store_true", help="the cases are drawn already")
    ap.add_argument("--scale-auto", action="store_true", help="pose at --scale auto, not the cases' own scale")
    ap.add_argument("--results", default=str(ROOT / "out" / "sequences" / "results.json"))
    args = ap.parse_args(argv)
    names = [n for n in args.sequences.split(",") if n]
    modes = [m for m in args.modes.split(",") if m]
    unknown = [n for n in names if n not in SEQUENCES] + [m for m in modes if m not in MODES]
    if unknown:
        ap.error(f"unknown sequence or mode: {', '.join(unknown)}")
    cases_dir = Path(args.cases_dir)
    if not args.no_generate:
        generate(names, cases_dir)
    rows_by_mode = {m: [] for m in modes}
    for name in names:
        for mode in modes:
            rows_by_mode[mode] += pose_sequence(name, mode, cases_dir, args.scale_auto)
    Path(args.results).parent.mkdir(parents=True, exist_ok=True)
    Path(args.results).write_text(json.dumps(rows_by_mode, indent=1))
    print(summary(rows_by_mode))
    return 0


if __name__ == "__main__":
    sys.exit(main())
