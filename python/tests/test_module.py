"""The module as a whole: its version, its stub file, its docstrings, and docs/python.md's session."""
import ast
import os
import pathlib
import subprocess
import sys

import gyrocal
from conftest import SOURCE, run

STUB = SOURCE / "python" / "gyrocal" / "__init__.pyi"


def test_version_is_the_programs():
    assert run("--version").stdout.split()[-1] == gyrocal.__version__


def test_the_stub_names_every_public_function_and_class():
    tree = ast.parse(STUB.read_text())
    stub = {node.name for node in tree.body if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
    assert set(gyrocal.__all__) == stub
    for cls in (gyrocal.Log, gyrocal.Means, gyrocal.Model, gyrocal.Allan):
        node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls.__name__)
        stub_members = {m.name for m in node.body if isinstance(m, ast.FunctionDef)}
        public = {m for m in dir(cls) if not m.startswith("_")}
        assert public <= stub_members, (cls.__name__, public - stub_members)


def test_every_function_has_a_docstring_with_units():
    for name in ("read_log", "segment", "fit", "fit_procedure", "allan", "allan_log", "simulate"):
        doc = getattr(gyrocal, name).__doc__
        assert doc and len(doc) > 200, name
    assert "deg/s" in gyrocal.Model.compensate.__doc__ and "copy" in gyrocal.Model.compensate.__doc__
    assert "in place" in gyrocal.allan.__doc__


def test_the_documented_session_runs(tmp_path):
    """python/examples/session.py is docs/python.md's session: it runs on the real recordings."""
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(SOURCE / "python" / "examples" / "session.py"), str(tmp_path)],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "allan.png").stat().st_size > 10000
    assert "imu_compensate" in (tmp_path / "imu.h").read_text()
    turn = next(line for line in r.stdout.splitlines() if line.startswith("turn about x"))
    calibrated = float(turn.split("calibrated")[1].split()[0])
    assert abs(calibrated - 90) < 2, turn
    docs = (SOURCE / "docs" / "python.md").read_text()
    for line in r.stdout.splitlines()[1:]:
        assert line.strip() in docs, f"docs/python.md does not show the session's line: {line}"
