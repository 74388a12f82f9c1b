"""poxel.compile: the command line's compile (its stats, IR and bytecode), Program.shade on
numpy arrays against the same arithmetic in numpy, errors with their place."""

import json

import numpy as np
import pytest

import poxel
from conftest import bits

SHADE = """
shader tint(k: float = 2.0, offset: color = color(0.25)) {
    C = kd * k + offset;
    opacity = clamp(dot(N, N) - 1.0, 0.0, 1.0);
    backface = dot(N, N) > 2.0;
}
material m = tint(3.0);
"""


def test_shade_runs_the_program_on_arrays_as_numpy_computes_it():
    rng = np.random.default_rng(5)
    n = 200  # more than one packet, and not a multiple of its width
    kd = rng.random((n, 3), dtype=np.float32)
    normal = rng.normal(size=(n, 3)).astype(np.float32)
    for level in range(3):
        program = poxel.compile(SHADE, level=level)
        out = program.shade({"kd": kd, "N": normal})
        assert sorted(out) == ["C", "backface", "opacity"]
        assert out["C"].shape == (n, 3) and out["C"].dtype == np.float32
        assert out["opacity"].shape == (n,)
        assert out["backface"].dtype == np.bool_
        expected = kd * np.float32(3.0) + np.float32(0.25)
        np.testing.assert_array_equal(out["C"], expected)
        dot = np.sum(normal * normal, axis=1, dtype=np.float32)
        np.testing.assert_allclose(out["opacity"], np.clip(dot - 1, 0, 1), rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(out["backface"], dot > 2)


def test_levels_0_to_2_shade_the_same_bits():
    rng = np.random.default_rng(1)
    fields = {"kd": rng.random((70, 3)), "N": rng.normal(size=(70, 3))}
    results = [poxel.compile(SHADE, level=level).shade(fields) for level in range(3)]
    for other in results[1:]:
        for name in ("C", "opacity"):
            assert np.array_equal(bits(other[name]), bits(results[0][name]))


def test_run_time_parameters_are_set_by_shade():
    program = poxel.compile(SHADE, level=0)
    assert program.params["k"] == {"type": "float", "components": 1, "value": [3.0]}
    assert program.params["offset"]["type"] == "color"
    kd = np.ones((4, 3), dtype=np.float32)
    out = program.shade({"kd": kd, "N": [0.0, 0.0, 1.0]}, {"k": 0.5, "offset": [1, 2, 3]})
    np.testing.assert_array_equal(out["C"], np.tile([1.5, 2.5, 3.5], (4, 1)))
    # Specialized at level 2: the values are in the code.
    specialized = poxel.compile(SHADE, level=2)
    assert specialized.params == {}
    with pytest.raises(ValueError, match="compile at level 0 or 1"):
        specialized.shade({"kd": kd, "N": [0, 0, 1]}, {"k": 0.5})
    with pytest.raises(ValueError, match="parameter `offset`"):
        program.shade({"kd": kd, "N": [0, 0, 1]}, {"offset": [1, 2]})


def test_fields_broadcast_and_are_checked():
    program = poxel.compile(SHADE, level=2)
    out = program.shade({"kd": [0.5, 0.5, 0.5], "N": np.zeros((3, 3))})
    assert out["C"].shape == (3, 3)
    with pytest.raises(ValueError, match="reads field N"):
        program.shade({"kd": np.ones((3, 3))})
    with pytest.raises(ValueError, match="no field `kD`"):
        program.shade({"kD": np.ones((3, 3)), "N": np.ones((3, 3))})
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        program.shade({"kd": np.ones((3, 2)), "N": np.ones((3, 3))})
    with pytest.raises(ValueError, match="different numbers of samples"):
        program.shade({"kd": np.ones((3, 3)), "N": np.ones((4, 3))})


def test_a_program_that_calls_host_services_does_not_shade():
    program = poxel.compile("material m = shadowed(lambert());")
    assert "lights" in " ".join(program.services) or program.services
    with pytest.raises(ValueError, match="calls host services"):
        program.shade({"N": [0, 0, 1]})


def test_stats_ir_and_bytecode_are_the_command_lines(tmp_path, cli):
    source = tmp_path / "m.pxl"
    source.write_text(SHADE)
    program = poxel.compile(source, level=2)
    expected = json.loads(cli("compile", source, "-O2", "--emit", "stats").stdout)
    stats = program.stats
    for key in ["material", "level", "instructions", "registers", "fields_read", "params"]:
        assert stats[key] == expected[key], key
    # The same passes with the same effect (their seconds differ).
    for ours, theirs in zip(stats["passes"], expected["passes"], strict=True):
        del ours["seconds"], theirs["seconds"]
        assert ours == theirs
    assert program.ir() == cli("compile", source, "-O2", "--emit", "ir").stdout
    bytecode = cli("compile", source, "-O2", "--emit", "bytecode").stdout
    assert bytecode == f"; material m\n{program.bytecode()}"
    assert program.fields["C"] == {"type": "color", "components": 3, "read": False,
                                   "written": True}
    assert program.material == "m" and program.level == 2
    assert "instructions" in repr(program)


def test_passes_run_exactly_as_given():
    program = poxel.compile(SHADE, passes=["fold_constants", "simplify"])
    assert [p["name"] for p in program.stats["passes"]] == ["fold_constants", "simplify"]
    with pytest.raises(ValueError, match="unknown pass `nope`"):
        poxel.compile(SHADE, passes=["nope"])


def test_the_error_budget_applies_at_level_3():
    source = (
        "shader s() { C = color(exp(t), sin(roughness), 1.0); }\nmaterial m = s();"
    )
    exact = poxel.compile(source, level=3, error_budget=0.0)
    approximate = poxel.compile(source, level=3, error_budget=1e-5)
    assert "fast_exp" not in exact.bytecode() and "fast_sin" not in exact.bytecode()
    assert "fast_exp" in approximate.bytecode() and "fast_sin" in approximate.bytecode()
    assert exact.bytecode() == poxel.compile(source, level=2).bytecode()
    u = np.linspace(-2, 2, 100, dtype=np.float32)
    a = approximate.shade({"t": u, "roughness": u})["C"]
    b = exact.shade({"t": u, "roughness": u})["C"]
    np.testing.assert_allclose(a[:, 0], b[:, 0], rtol=1e-5)
    np.testing.assert_allclose(a[:, 1], b[:, 1], atol=1e-5)
    with pytest.raises(ValueError, match="error_budget: applies only to level 3"):
        poxel.compile(source, level=2, error_budget=1e-3)
    with pytest.raises(ValueError, match="error budget"):
        poxel.compile(source, level=3, error_budget=float("nan"))


def test_a_compile_error_carries_file_line_and_column(tmp_path):
    with pytest.raises(poxel.CompileError) as e:
        poxel.compile("material ok = lambert();\nmaterial m =\n    lamber();")
    error = e.value
    assert (error.file, error.line, error.column) == ("<string>", 3, 5)
    assert str(error).startswith("<string>:3:5: unknown function or shader `lamber`")
    assert "did you mean `lambert`?" in error.diagnostic
    assert isinstance(error, poxel.Error)
    path = tmp_path / "bad.pxl"
    path.write_text("shader s() {\n  C = kd *;\n}\n")
    with pytest.raises(poxel.CompileError) as e:
        poxel.compile(path)
    assert e.value.file == str(path) and e.value.line == 2
    with pytest.raises(poxel.CompileError) as e:
        poxel.compile(tmp_path / "missing.pxl")
    assert "missing.pxl" in str(e.value)
    with pytest.raises(poxel.CompileError) as e:
        poxel.compile("material m = lambert();", material="x")
    assert e.value.line is None and "no material or shader named `x`" in str(e.value)


def test_a_source_of_several_materials_needs_one_named():
    source = "material a = lambert();\nmaterial b = shadowed(lambert());"
    with pytest.raises(ValueError, match=r"defines 2 \(a, b\)"):
        poxel.compile(source)
    assert poxel.compile(source, material="b").material == "b"
    with pytest.raises(poxel.CompileError, match="defines no material"):
        poxel.compile("shader needs(k: float) { C = color(k); }")


def test_a_shadowing_shader_warns():
    with pytest.warns(poxel.PoxelWarning, match="shadows"):
        program = poxel.compile("shader lambert() { C = kd; }\nmaterial m = lambert();")
    assert "shadows" in program.warnings
