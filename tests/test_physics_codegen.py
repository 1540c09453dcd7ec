"""``python -m app.physics.codegen --check`` runs here, so CI runs it, with or without ruff."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

from app.physics import _generated_2dof, codegen


def test_the_check_compares_code_not_layout() -> None:
    text = "def f(k, x):\n    return (x + 1,)\n\n\ndef g(k):\n    return (2.0,)\n"
    assert codegen.differences(text, "def f(k,x): return (x+1,)\ndef g(k):\n  return (2.0,)") == []
    assert codegen.differences(text, text.replace("x + 1", "x - 1")) == ["f"]
    assert codegen.differences(text, text + "\nY = 3\n") == ["<module>"]


def test_generated_modules_are_up_to_date_without_ruff(monkeypatch, capsys) -> None:
    """The check never formats, and ruff is made unimportable to be sure."""

    def no_format(text: str, name: str) -> str:
        raise AssertionError("the check must not format code")

    monkeypatch.setattr(codegen, "_format", no_format)
    monkeypatch.setitem(sys.modules, "ruff", None)
    assert codegen.main(["--check"]) == 0, capsys.readouterr().err
    err = capsys.readouterr().err
    for name in codegen.TARGETS:
        assert f"{name} is up to date" in err


def test_a_stale_kernel_is_named(monkeypatch, tmp_path, capsys) -> None:
    """Tamper with the checked-in rk4_free, terms_array and energy_array: the check names them."""
    original = (codegen.HERE / "_generated_2dof.py").read_text()
    tampered = original
    for fn in ("rk4_free", "terms_array", "energy_array"):
        start = tampered.index(f"def {fn}(")
        ret = tampered.index("    return", start)
        tampered = tampered[:ret] + "    _ = 1\n" + tampered[ret:]
    folder = tmp_path / "physics"
    folder.mkdir()
    for name in codegen.TARGETS:
        (folder / name).write_text((codegen.HERE / name).read_text())
    (folder / "_generated_2dof.py").write_text(tampered)
    monkeypatch.setattr(codegen, "HERE", folder)
    monkeypatch.setattr(codegen, "TARGETS", {"_generated_2dof.py": codegen.build_2dof})
    assert codegen.main(["--check"]) == 1
    err = capsys.readouterr().err
    assert "_generated_2dof.py (energy_array, rk4_free, terms_array)" in err


def _columns(values) -> np.ndarray:
    """A kernel's outputs (arrays, or constants where a term is a constant) as one array."""
    return np.array([np.broadcast_to(np.asarray(v, dtype=float), (50,)) for v in values])


def _fresh_2dof() -> types.SimpleNamespace:
    namespace: dict = {}
    exec(compile(codegen.build_2dof(), "<fresh>", "exec"), namespace)
    return types.SimpleNamespace(**namespace)


@pytest.fixture(scope="module")
def fresh() -> types.SimpleNamespace:
    return _fresh_2dof()


def test_array_kernels_and_rk4_equal_a_fresh_build_numerically(fresh) -> None:
    rng = np.random.default_rng(17)
    for _ in range(5):
        params = tuple(rng.uniform(0.1, 2.0, 9))
        k_old, k_new = _generated_2dof.prepare(*params), fresh.prepare(*params)
        cols = [rng.normal(size=50) * 3 for _ in range(6)]
        for name, n_args in (
            ("terms_array", 6),
            ("energy_array", 4),
            ("accel_array", 6),
            ("gravity_array", 2),
        ):
            old = getattr(_generated_2dof, name)(k_old[name], *cols[:n_args])
            new = getattr(fresh, name)(k_new[name], *cols[:n_args])
            np.testing.assert_allclose(_columns(old), _columns(new), rtol=1e-12, atol=1e-12)
        start = tuple(rng.normal(size=4))
        old_rows = _generated_2dof.rk4_free(k_old["rk4_free"], 0.01, 50, *start)
        new_rows = fresh.rk4_free(k_new["rk4_free"], 0.01, 50, *start)
        np.testing.assert_allclose(old_rows, new_rows, rtol=1e-11, atol=1e-11)
