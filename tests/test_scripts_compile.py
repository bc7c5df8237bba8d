"""Every script under ``scripts/`` (benchmark, case generator, dev measurements) parses:
a broken docstring or a stray edit in a script no test imports is caught here."""
import ast
import pathlib

import pytest

SCRIPTS = sorted((pathlib.Path(__file__).resolve().parents[1] / "scripts").rglob("*.py"))


def test_scripts_are_found():
    names = {p.name for p in SCRIPTS}
    assert {"benchmark.py", "dev_fitting_eval.py"} <= names


@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.name)
def test_script_parses(path):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    assert tree.body, f"{path.name} is empty"
