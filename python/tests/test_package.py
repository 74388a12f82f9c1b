"""The package as installed: its type stubs and marker, and the stubs naming what the native
module has."""

import ast
from importlib import resources

import poxel
from poxel import _poxel


def test_the_stubs_and_the_marker_ship_with_the_package():
    files = {f.name for f in resources.files("poxel").iterdir()}
    assert {"__init__.py", "_poxel.pyi", "py.typed"} <= files


def test_the_stubs_name_every_public_item_of_the_native_module():
    stub = ast.parse(resources.files("poxel").joinpath("_poxel.pyi").read_text())
    named = set()
    for node in stub.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            named.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            named.add(node.target.id)
    public = {n for n in dir(_poxel) if not n.startswith("_")} | {"__version__"}
    assert named == public
    methods = {
        n.name
        for node in stub.body
        if isinstance(node, ast.ClassDef) and node.name == "Program"
        for n in node.body
        if isinstance(n, ast.FunctionDef)
    }
    assert methods == {n for n in dir(_poxel.Program) if not n.startswith("_")}


def test_the_version_is_the_command_lines():
    assert poxel.__version__ == _poxel.__version__ == poxel.run_info()["version"]
    assert _poxel.COMMIT == poxel.run_info()["commit"]
