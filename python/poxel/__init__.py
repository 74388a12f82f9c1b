"""Poxel from Python: render scenes to numpy arrays, compile shaders and run them on arrays,
benchmark time against error.

Every function goes through the library code of the ``poxel`` command line, so a render gives
the pixels ``poxel render`` gives, bit for bit, and bad input gives the command's errors as
exceptions (:class:`CompileError`, :class:`SceneError`, :class:`BenchError`; options out of
range are :class:`ValueError`). Renders, compiles and benchmarks release the GIL.

>>> import poxel
>>> result = poxel.render("examples/scenes/cornell_box.toml", size=(64, 48), spp=4)
>>> result.image.shape, result.image.dtype
((48, 64, 3), dtype('float32'))
"""

from __future__ import annotations

import os
import warnings as _warnings
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _poxel
from ._poxel import BenchError, CompileError, Error, SceneError

__version__: str = _poxel.__version__
__all__ = [
    "BenchError",
    "CompileError",
    "Error",
    "PoxelWarning",
    "Program",
    "RenderResult",
    "SceneError",
    "bench",
    "compile",
    "render",
    "run_info",
]

#: A scene: a path to a TOML file (``str`` without a line break, or ``os.PathLike``), the TOML
#: text itself (a ``str`` with a line break), or its tables as a dict.
Scene = Union[str, "os.PathLike[str]", Mapping[str, Any]]

#: An optimization level: 0 to 3, or ``"O2"``, ``"-O2"``.
LevelLike = Union[int, str]


class PoxelWarning(UserWarning):
    """A problem poxel worked around (the warnings ``poxel render`` prints on stderr)."""


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render` made."""

    #: The image, linear RGB, float32 of shape (height, width, 3), rows from the top.
    image: np.ndarray
    #: Arbitrary output variables by name (none until the renderer makes them).
    aovs: Dict[str, np.ndarray]
    #: ``poxel render --stats``'s record: seconds per stage, rays, samples per material,
    #: the memory and time bounds, and ``run``, what the render ran on (version, commit,
    #: CPU, the VM's instruction-set path, threads, OS).
    stats: Dict[str, Any]
    #: The warnings of the render (also issued as :class:`PoxelWarning`).
    warnings: Tuple[str, ...]


def _scene(scene: Scene) -> Tuple[str, Optional[str]]:
    """The scene's name (its path, or how its text is shown in errors) and its text if it
    was not given as a file."""
    if isinstance(scene, Mapping):
        return "<dict>", _poxel.scene_toml(dict(scene))
    if isinstance(scene, os.PathLike):
        return os.fspath(scene), None
    if isinstance(scene, str):
        if "\n" in scene:
            return "<string>", scene
        return scene, None
    raise TypeError(
        f"scene: a path, TOML text or a dict expected, not {type(scene).__name__}"
    )


def _level(level: LevelLike) -> str:
    if isinstance(level, bool) or not isinstance(level, (int, str)):
        raise TypeError(f"level: 0 to 3 expected, not {level!r}")
    return str(level)


def _memory(limit: Union[None, int, str]) -> Optional[str]:
    if limit is None:
        return None
    if isinstance(limit, bool) or not isinstance(limit, (int, str)):
        raise TypeError(f"memory_limit: bytes or a size such as '8G' expected, not {limit!r}")
    return str(limit)


def _size(size: Optional[Tuple[int, int]]) -> Optional[Tuple[int, int]]:
    if size is None:
        return None
    width, height = size
    return (int(width), int(height))


def _warn(messages: Sequence[str]) -> None:
    for message in messages:
        _warnings.warn(message, PoxelWarning, stacklevel=3)


def render(
    scene: Scene,
    *,
    size: Optional[Tuple[int, int]] = None,
    spp: Optional[int] = None,
    level: LevelLike = 2,
    sampler: Optional[str] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    specialize: Optional[str] = None,
    time_limit: Optional[float] = None,
    aovs: Sequence[str] = (),
    error_budget: Optional[float] = None,
    light_sampling: Optional[str] = None,
    memory_limit: Union[None, int, str] = None,
    force: bool = False,
) -> RenderResult:
    """Renders ``scene`` as ``poxel render`` does, into memory.

    ``size`` (width, height), ``spp``, ``sampler`` (``"independent"``, ``"stratified"``,
    ``"sobol"``), ``seed``, ``light_sampling`` (``"area"``, ``"solid-angle"``) override the
    scene's; ``level`` is the optimization level (``-O``), ``threads``, ``specialize``
    (``"none"``, ``"all"``, ``"hot"``), ``error_budget`` (level 3 only), ``memory_limit``
    (bytes or ``"8G"``) and ``force`` are ``poxel render``'s options of those names.
    ``time_limit`` (seconds) renders whole passes until the time is spent, up to ``spp``, the
    image with the bytes of a render of the samples reached (``stats["progressive"]``).
    ``aovs`` names the first-hit values to return beside the image (``"albedo"``,
    ``"normal"``, ``"depth"``, ``"position"``, ``"material_id"``: ``poxel render --aov``), each
    a float32 array H×W (depth, material_id) or H×W×3 in ``.aovs``.
    A relative path in a scene given as text or a dict is relative to
    the current directory.

    The GIL is released while the scene renders; a Ctrl-C meanwhile stops the render and
    raises :class:`KeyboardInterrupt`.
    """
    name, text = _scene(scene)
    image, stats, warnings, aovs = _poxel.render(
        {
            "scene": name,
            "text": text,
            "size": _size(size),
            "spp": spp,
            "level": _level(level),
            "sampler": sampler,
            "seed": seed,
            "threads": threads,
            "specialize": specialize,
            "error_budget": error_budget,
            "light_sampling": light_sampling,
            "memory_limit": _memory(memory_limit),
            "force": bool(force),
            "time_limit": time_limit,
            "aovs": list(aovs),
        }
    )
    _warn(warnings)
    return RenderResult(image=image, aovs=dict(aovs), stats=stats, warnings=tuple(warnings))


class Program:
    """A compiled, verified material (from :func:`compile`)."""

    def __init__(self, native: _poxel.Program) -> None:
        self._native = native

    @property
    def material(self) -> str:
        """The material (or shader) compiled."""
        return self._native.material

    @property
    def level(self) -> int:
        """The optimization level it was compiled at."""
        return self._native.level

    @property
    def stats(self) -> Dict[str, Any]:
        """``poxel compile --emit stats``'s record: instructions, registers, constants,
        fields read and written, host calls, services, passes."""
        return self._native.stats

    @property
    def warnings(self) -> str:
        """The compiler's warnings, rendered (empty if there are none)."""
        return self._native.warnings

    @property
    def services(self) -> List[str]:
        """The host services the program calls (:meth:`shade` runs programs that call none)."""
        return self._native.services

    @property
    def fields(self) -> Dict[str, Dict[str, Any]]:
        """The poxel fields: name -> ``{"type", "components", "read", "written"}``."""
        return self._native.fields

    @property
    def params(self) -> Dict[str, Dict[str, Any]]:
        """The run-time parameters: name -> ``{"type", "components", "value"}``. Programs
        compiled at level 2 or 3 are specialized on their values and have none."""
        return self._native.params

    def ir(self) -> str:
        """The optimized IR (``poxel compile --emit ir``)."""
        return self._native.ir()

    def bytecode(self) -> str:
        """The verified bytecode, in the VM's text format (``poxel compile --emit bytecode``)."""
        return self._native.bytecode()

    def shade(
        self,
        fields: Mapping[str, Any],
        params: Optional[Mapping[str, Any]] = None,
    ) -> Dict[str, np.ndarray]:
        """Runs the program on N samples and returns every field it writes.

        ``fields`` maps field names to arrays: shape (N,) or (N, 1) for a one-component
        field (float, int, bool), (N, k) for a k-component one (vec2, vec3, color); a
        scalar, or a vector of k values, is the same for every sample. Every field the
        program reads must be given. ``params`` maps run-time parameters to values. Returns
        arrays of shape (N,) or (N, k), float32 (bool for a bool field). Only programs that
        call no host service (lights, shadow rays, textures, ...) run here.
        """
        layout = self._native.fields
        arrays: Dict[str, np.ndarray] = {}
        counts: Dict[str, int] = {}
        for name, value in fields.items():
            if name not in layout:
                raise ValueError(
                    f"`{self.material}` has no field `{name}` (its fields: {', '.join(layout)})"
                )
            k = layout[name]["components"]
            a = np.asarray(value, dtype=np.float32)
            if k == 1 and a.ndim == 2 and a.shape[1] == 1:
                a = a[:, 0]
            uniform = a.ndim == 0 if k == 1 else a.shape == (k,)
            if not uniform:
                if (k == 1 and a.ndim != 1) or (k > 1 and (a.ndim != 2 or a.shape[1] != k)):
                    expected = "(N,)" if k == 1 else f"(N, {k})"
                    raise ValueError(
                        f"field `{name}` is a {layout[name]['type']}: shape {expected} "
                        f"expected, not {a.shape}"
                    )
                counts[name] = a.shape[0]
            arrays[name] = a
        lengths = set(counts.values())
        if len(lengths) > 1:
            raise ValueError(f"the fields have different numbers of samples: {counts}")
        n = lengths.pop() if lengths else 1
        inputs = {
            name: np.ascontiguousarray(
                np.broadcast_to(a.reshape(-1, layout[name]["components"]) if a.ndim else a,
                                (n, layout[name]["components"])),
                dtype=np.float32,
            )
            for name, a in arrays.items()
        }
        values = {
            name: [float(x) for x in np.asarray(v, dtype=np.float32).reshape(-1)]
            for name, v in (params or {}).items()
        }
        return self._native.shade(inputs, values, n)

    def __repr__(self) -> str:
        return repr(self._native)


def compile(
    source: Union[str, "os.PathLike[str]"],
    material: Optional[str] = None,
    level: LevelLike = 2,
    passes: Optional[Sequence[str]] = None,
    error_budget: Optional[float] = None,
) -> Program:
    """Compiles one material of ``.pxl`` source as ``poxel compile`` does.

    ``source`` is the source text (a ``str``, shown as ``<string>`` in diagnostics) or a
    file (an ``os.PathLike`` such as ``pathlib.Path``). ``material`` names the material (or
    shader whose parameters all have defaults) to compile; it may be left out when the
    source defines one. ``passes`` runs exactly these optimizer passes instead of the
    level's pipeline; ``error_budget`` is the level-3 error budget (relative, 0 to 1).
    Errors in the source raise :class:`CompileError` with ``file``, ``line``, ``column``.
    """
    if isinstance(source, os.PathLike):
        text, path = None, os.fspath(source)
    elif isinstance(source, str):
        text, path = source, "<string>"
    else:
        raise TypeError(f"source: .pxl text or a path expected, not {type(source).__name__}")
    native = _poxel.compile(
        {
            "text": text,
            "path": path,
            "material": material,
            "level": _level(level),
            "passes": None if passes is None else list(passes),
            "error_budget": error_budget,
        }
    )
    program = Program(native)
    if program.warnings:
        _warn([program.warnings])
    return program


def bench(
    scene: Scene,
    *,
    levels: Sequence[LevelLike] = (0, 1, 2, 3),
    spp: Sequence[int] = (1, 4, 16),
    strategies: Sequence[str] = ("default",),
    reference: Union[None, str, "os.PathLike[str]"] = None,
    reference_spp: Optional[int] = None,
    size: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    repeat: int = 1,
    memory_limit: Union[None, int, str] = None,
    out: Union[None, str, "os.PathLike[str]"] = None,
) -> List[Dict[str, Any]]:
    """Measures time against error as ``poxel bench`` does and returns the rows of its
    ``runs.json``, one dict per strategy x level x spp (level, strategy, spp, seconds,
    shade_seconds, compile_seconds, instructions, error_budget, rmse, rel_mse, max_abs,
    psnr, pareto).

    The errors are against ``reference``, an OpenEXR image of linear RGB of the frame's size
    (e.g. another renderer's converged render), or else a render at level 0 with
    ``reference_spp`` samples per pixel (256) and another seed. ``out``, if given, is a
    directory for ``runs.csv``, ``runs.json`` and ``time_error.svg``. Progress goes to
    stderr, as the command's.
    """
    if reference is not None and reference_spp is not None:
        raise ValueError("reference_spp: a reference image is given; it renders no reference")
    name, text = _scene(scene)
    return _poxel.bench(
        {
            "scene": name,
            "text": text,
            "levels": [_level(level) for level in levels],
            "spp": [int(n) for n in spp],
            "size": _size(size),
            "strategies": list(strategies),
            "reference_spp": 256 if reference_spp is None else int(reference_spp),
            "reference": None if reference is None else os.fspath(reference),
            "threads": threads,
            "repeat": int(repeat),
            "memory_limit": _memory(memory_limit),
            "out": None if out is None else os.fspath(out),
        }
    )


def run_info(threads: Optional[int] = None) -> Dict[str, Any]:
    """What a render runs on, as its statistics record it: version, commit, CPU, the VM's
    instruction-set path, threads (``threads``, or the default), OS, architecture."""
    return _poxel.run_info(threads)
