"""make_benchmark.py is deterministic: regenerating a character's cases reproduces the
committed files byte for byte (the Fox of the main set and RiggedFigure of the held-out set:
the quickest characters, one mesh, no clip file)."""
import filecmp
import glob
import json
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))


@pytest.mark.parametrize("set_name, key", [("main", "fox"), ("holdout", "riggedfigure")])
def test_regenerating_cases_reproduces_committed_files(tmp_path, set_name, key):
    import make_benchmark

    poses, cases_dir = make_benchmark.SETS[set_name]
    manifest, characters = make_benchmark.generate(tmp_path, only={key}, log=lambda *a: None,
                                                   poses=poses)
    assert len(manifest) == sum(1 for p in poses if p[0] == key) * 3
    assert characters[key]["scale"] > 0
    for f in sorted(glob.glob(str(tmp_path / "*"))):
        committed = os.path.join(cases_dir, os.path.basename(f))
        assert os.path.exists(committed), os.path.basename(f)
        if f.endswith(".json"):          # the character path is relative to the case folder
            with open(f) as a, open(committed) as b:
                new, old = json.load(a), json.load(b)
            assert os.path.samefile(os.path.join(tmp_path, new.pop("character")),
                                    os.path.join(cases_dir, old.pop("character")))
            assert new == old, os.path.basename(f)
        else:
            assert filecmp.cmp(f, committed, shallow=False), os.path.basename(f)
