"""Dev: could a better choice among the fit's own poses pass more drawings (§5 success)?

Runs ``dev_fitting_eval.py``'s fit (same arguments; one process, so that the restart's
runs are seen too) and keeps every run's settled pose: each start's coarse run, the
continued runs and the basin hops of both lists of starts. Then, per drawing, the §5
metrics of every kept pose, and three success counts: the fit's returned pose, the
lowest-energy kept pose, and the *oracle*: a drawing where any kept pose, or the returned
one, passes. When the oracle is the fit's count, no rule that picks among the poses the
search reaches (by energy or otherwise) can pass more drawings: the passing pose must
first be reached.

    .venv/bin/python scripts/dev_fit_oracle.py --pert clean --starts pipeline+bind \\
        --yaws=-40,0,40 --restart skin --restart-yaws=-50,-10,30

Kept poses are those before the last steps (stub bones and undrawn limbs put back),
which the returned pose has had; ``--keep DIR`` also pickles them per drawing.
"""
import json
import os
import pickle
import sys

os.environ["GESTURE3D_FIT_WORKERS"] = "1"

from dev_fitting_common import load_character, result_joints  # noqa: E402

import dev_fitting_eval  # noqa: E402
from benchlib import metrics as bm  # noqa: E402
from gesture3d_addon.core.fitting import fit as fitmod  # noqa: E402
from gesture3d_addon.core.svg_reader import read_svg  # noqa: E402


def main():
    argv = sys.argv[1:]
    keep_dir = ""
    if "--keep" in argv:
        i = argv.index("--keep")
        keep_dir = argv[i + 1]
        del argv[i:i + 2]
    kept, per_case, case_files = [], {}, {}
    settle = fitmod._Run.settle

    def settle_and_keep(run):
        settle(run)
        if run.ev is not None:
            kept.append((run.d.copy(), run.t.copy(), run.eval_energy()))
    fitmod._Run.settle = settle_and_keep
    fit = dev_fitting_eval.fit_pose_to_drawing

    def fit_and_keep(sk, graph, drawing, scale, starts, **kw):
        kept.clear()
        result = fit(sk, graph, drawing, scale, starts, **kw)
        name = os.path.splitext(os.path.basename(drawing.source))[0]
        per_case[name] = (list(kept), (result.deltas, result.root_translation))
        case_files[name] = os.path.splitext(drawing.source)[0] + ".json"
        if keep_dir:
            os.makedirs(keep_dir, exist_ok=True)
            with open(os.path.join(keep_dir, name + ".pkl"), "wb") as fh:
                pickle.dump(per_case[name], fh)
        return result
    dev_fitting_eval.fit_pose_to_drawing = fit_and_keep
    sys.argv = [sys.argv[0]] + argv
    dev_fitting_eval.main()

    # every case of a run is of one set (benchmarks/ or, with --set holdout,
    # benchmarks/holdout/): its manifest stands beside its cases/ folder
    cases_dir = os.path.dirname(next(iter(case_files.values()), ""))
    man = json.load(open(os.path.join(os.path.dirname(cases_dir), "manifest.json")))
    n_fit = n_lowest = n_oracle = 0
    print("\nper drawing: the fit's pose, the lowest-energy kept pose, the energy ranks of the "
          "kept poses that pass")
    for name in sorted(per_case):
        poses, (d_fit, t_fit) = per_case[name]
        case = case_files[name]
        c = json.load(open(case))
        sk, _ = load_character(os.path.normpath(os.path.join(os.path.dirname(case), c["character"])))
        parents = man["characters"][name.split("_")[0]]["parents"]
        H = read_svg(case[:-5] + ".svg").diagonal()

        def metrics(d, t):
            return bm.case_metrics(result_joints(sk, d, t, c["scale"]), c, parents, H)
        m_fit = metrics(d_fit, t_fit)
        ranked = sorted(((e, metrics(d, t)) for d, t, e in poses), key=lambda x: x[0])
        ok = [i for i, (_, m) in enumerate(ranked) if m["success"]]
        n_fit += m_fit["success"]
        n_lowest += bool(ranked) and ranked[0][1]["success"]
        n_oracle += bool(ok) or m_fit["success"]
        lowest = "no pose kept"
        if ranked:
            e0, m0 = ranked[0]
            lowest = f"lowest E {e0:.3f} {m0['pck05']:.2f}/{m0['angle_mean']:5.1f}"
        print(f"{name:36s} fit {m_fit['pck05']:.2f}/{m_fit['angle_mean']:5.1f}  {len(ranked):2d} kept, "
              f"{lowest}  passing ranks {ok}")
    print(f"\n{len(per_case)} drawings pass: the fit {n_fit}, the lowest-energy kept pose "
          f"{n_lowest}, the oracle (any kept pose, or the fit's) {n_oracle}")


if __name__ == "__main__":
    main()
