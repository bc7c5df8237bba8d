"""make_benchmark.py is deterministic: regenerating a character's cases reproduces the
committed files (the Fox of the main set and RiggedFigure of the held-out set: the quickest
characters, one mesh, no clip file). On the machine that wrote them, byte for byte; on
another CPU the last written digit can differ (vector math rounds differently), and a
perturbation drawn from such a value can move a point of a stroke by a few tenths of a
percent of the drawing: the files must then have the same structure, every number within
0.5% of the figure's height, and 99% of the numbers identical."""
import glob
import json
import math
import os
import re
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))


@pytest.mark.parametrize("set_name, key", [("main", "fox"), ("holdout", "riggedfigure"),
                                               ("fresh", "cesiumman")])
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
            _assert_numbers_close(new, old, os.path.basename(f))
        else:
            with open(f) as a, open(committed) as b:
                _assert_svg_close(a.read(), b.read(), os.path.basename(f))


_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def _numbers_close(a: float, b: float, abs_tol: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-6, abs_tol=abs_tol)


def _assert_numbers_close(new, old, where, abs_tol=2e-3):
    """``new == old`` for nested JSON values, numbers to the last written digit."""
    if isinstance(old, dict):
        assert isinstance(new, dict) and new.keys() == old.keys(), where
        for k in old:
            _assert_numbers_close(new[k], old[k], f"{where}/{k}", abs_tol)
    elif isinstance(old, list):
        assert isinstance(new, list) and len(new) == len(old), where
        for i, (x, y) in enumerate(zip(new, old)):
            _assert_numbers_close(x, y, f"{where}[{i}]", abs_tol)
    elif isinstance(old, (int, float)) and not isinstance(old, bool):
        assert isinstance(new, (int, float)) and _numbers_close(new, old, abs_tol), (where, new, old)
    else:
        assert new == old, where


def _assert_svg_close(new: str, old: str, where: str):
    """The same SVG text around the numbers; every number within 0.5% of the viewBox
    height, 99% of them to the written digit."""
    assert _NUMBER.sub("#", new) == _NUMBER.sub("#", old), where
    a = [float(x) for x in _NUMBER.findall(new)]
    b = [float(x) for x in _NUMBER.findall(old)]
    height = float(re.search(r'viewBox="[^"]*"', old).group(0).split()[3].rstrip('"'))
    far = [(x, y) for x, y in zip(a, b) if not _numbers_close(x, y, 0.11)]
    assert all(abs(x - y) <= 0.005 * height for x, y in far), (where, far[:5])
    assert len(far) <= 0.01 * len(a), (where, len(far), len(a))


def test_a_clip_frame_that_scales_the_character_is_refused(tmp_path):
    """The KayKit Spawn clips grow the character from nothing: at Spawn_Ground frame 5 its
    bones are at half their length, which no pose of the rig has, so the generator stops
    with a message instead of writing a case nothing can solve."""
    import make_benchmark

    with pytest.raises(SystemExit, match="0.47 of their length.*full size"):
        make_benchmark.generate(tmp_path, only={"knight"}, log=lambda *a: None,
                                poses=[("knight", "Spawn_Ground", 5, 0.0, 0.0)])
    assert not list(tmp_path.glob("*.json"))
