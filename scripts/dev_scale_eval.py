"""Dev: how close ``--scale auto`` comes to each clean case's own scale (core/fitting/scale.py).

For every clean case of a set: the box estimate (``pipeline.estimate_scale``), the probe's
scale (``probe_scale``), and the refined one (``refine_scale`` about the pose the full fit
reaches at the probed scale, as ``pipeline._solve_at_found_scale`` does), each printed as a
ratio to the case's scale, then the median, p90 and the counts within 2% and 1% of
``|log ratio|``. One process per part (``--part K --parts N``; run N of them side by side
on N cores, each fit on one core), a case ~20-30 s.

    .venv/bin/python scripts/dev_scale_eval.py [--set benchmark|holdout|fresh] [--filter knight]
        [--part 0 --parts 2]

Measured 2026-12-21, session 26 (the benchmark's 31 clean cases, two parts side by side;
the refined row with root_kept_translation, CesiumMan's six re-run with it):

    box      median 3.0%  p90 48.0%  max 58.2%  within 2% 10  within 1% 4
    probe    median 2.2%  p90 11.0%  max 19.7%  within 2% 14  within 1% 6
    refined  median 0.7%  p90 5.9%   max 19.1%  within 2% 22  within 1% 17
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys

os.environ.setdefault("GESTURE3D_FIT_WORKERS", "1")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

SETS = {"benchmark": "benchmarks/cases", "holdout": "benchmarks/holdout/cases", "fresh": "benchmarks/fresh/cases"}


def summary(name: str, ratios) -> str:
    """One line: the median, p90 and max of ``|log ratio|`` in percent, and the counts within
    2% and 1%. ratios : (N,) float, found scale over true scale."""
    e = np.abs(np.log(np.asarray(ratios, float))) * 100
    return (f"{name:8s} median {np.median(e):.1f}%  p90 {np.percentile(e, 90):.1f}%  max {e.max():.1f}%  "
            f"within 2% {(e < 2).sum()}  within 1% {(e < 1).sum()}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=sorted(SETS), default="benchmark")
    ap.add_argument("--filter", default="", help="only cases whose name contains this")
    ap.add_argument("--part", type=int, default=0)
    ap.add_argument("--parts", type=int, default=1)
    args = ap.parse_args(argv)

    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core.fitting.scale import probe_scale, refine_scale
    from gesture3d_addon.core.pipeline import estimate_scale, solve_pose
    from gesture3d_addon.core.svg_reader import read_svg

    folder = os.path.join(ROOT, SETS[args.set])
    cases = [p for p in sorted(glob.glob(os.path.join(folder, "*_clean.json"))) if args.filter in os.path.basename(p)]
    sessions, rows = {}, []
    for path in cases[args.part::args.parts]:
        case = json.load(open(path))
        character = os.path.normpath(os.path.join(folder, case["character"]))
        if character not in sessions:
            sessions[character] = CharacterSession.load(character, armature=case.get("armature"))
        s = sessions[character]
        drawing = read_svg(path[:-5] + ".svg")
        box = estimate_scale(drawing, s.graph, s.skeleton)
        probed, _ = probe_scale(s.skeleton, s.graph, drawing, box, workers=1)
        fitted = solve_pose(s.skeleton, drawing, scale=probed, method="gesture3d_fit", graph=s.graph,
                            anchor="drawing", limits=s.limits)
        refined, _ = refine_scale(s.skeleton, s.graph, drawing, probed, fitted.deltas, fitted.root_translation,
                                  workers=1)
        truth = float(case["scale"])
        rows.append((box / truth, probed / truth, refined / truth))
        print(f"{os.path.basename(path)[:-5]:40s} box {rows[-1][0]:.3f}  probe {rows[-1][1]:.3f}  "
              f"refined {rows[-1][2]:.3f}", flush=True)
    if rows:
        for k, name in enumerate(("box", "probe", "refined")):
            print(summary(name, [r[k] for r in rows]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
