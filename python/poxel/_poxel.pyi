"""The native module of the package ``poxel`` (use the functions of ``poxel`` itself)."""

from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

__version__: str
COMMIT: str

class Error(Exception):
    """The base of poxel's errors."""

class CompileError(Error):
    """Shader source that does not compile."""

    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    diagnostic: str

class SceneError(Error):
    """A scene that cannot be loaded, compiled or rendered."""

    path: Optional[str]
    line: Optional[int]
    column: Optional[int]
    field: Optional[str]
    material: Optional[str]

class BenchError(Error):
    """A benchmark that cannot be run."""

class Program:
    """A compiled, verified material."""

    @property
    def material(self) -> str: ...
    @property
    def level(self) -> int: ...
    @property
    def stats(self) -> Dict[str, Any]: ...
    @property
    def warnings(self) -> str: ...
    @property
    def services(self) -> List[str]: ...
    @property
    def fields(self) -> Dict[str, Dict[str, Any]]: ...
    @property
    def params(self) -> Dict[str, Dict[str, Any]]: ...
    def ir(self) -> str: ...
    def bytecode(self) -> str: ...
    def shade(
        self,
        inputs: Mapping[str, np.ndarray],
        params: Mapping[str, List[float]],
        n: int,
    ) -> Dict[str, np.ndarray]: ...

def render(
    request: Mapping[str, Any],
) -> Tuple[np.ndarray, Dict[str, Any], List[str], List[Tuple[str, np.ndarray]]]: ...
def scene_toml(scene: Mapping[str, Any]) -> str: ...
def compile(request: Mapping[str, Any]) -> Program: ...
def bench(request: Mapping[str, Any]) -> List[Dict[str, Any]]: ...
def run_info(threads: Optional[int]) -> Dict[str, Any]: ...
