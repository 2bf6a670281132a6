"""The compiled-code cache: no working-directory change, checked entries, fallbacks, threads."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from optgrasp.ik import compiled as mod
from optgrasp.ik.compiled import CacheWarning, compiled


def _fn(name: str = "og_cache_fn") -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function(name, [x], [ca.sin(x[0]) * x[1]])


def _value(f: ca.Function) -> float:
    return float(f([0.5, 2.0]))


def test_builds_without_changing_the_working_directory(tmp_path, monkeypatch):
    cache, work = tmp_path / "cache", tmp_path / "work"
    work.mkdir()
    monkeypatch.setenv("OPTGRASP_CACHE", str(cache))
    monkeypatch.chdir(work)

    def no_chdir(path):
        raise AssertionError(f"os.chdir({path!r}) called")

    monkeypatch.setattr(os, "chdir", no_chdir)
    assert _value(compiled(_fn())) == pytest.approx(np.sin(0.5) * 2.0)
    assert list(work.iterdir()) == []
    assert [p.suffix for p in cache.iterdir()] == [".so"]   # no build folder left behind


def test_a_warm_cache_generates_no_c_code(tmp_path, monkeypatch):
    monkeypatch.setenv("OPTGRASP_CACHE", str(tmp_path))
    compiled(_fn())

    def refuse(*args, **kwargs):
        raise AssertionError("C code generated although the cache is warm")

    monkeypatch.setattr(ca.Function, "generate", refuse)
    monkeypatch.setattr(ca, "CodeGenerator", refuse)
    assert _value(compiled(_fn())) == pytest.approx(np.sin(0.5) * 2.0)


def test_the_entry_name_carries_the_hash_of_its_bytes(tmp_path, monkeypatch):
    import hashlib

    monkeypatch.setenv("OPTGRASP_CACHE", str(tmp_path))
    compiled(_fn())
    (so,) = tmp_path.glob("og_cache_fn_*.so")
    assert so.stem.rsplit("-", 1)[1] == hashlib.sha256(so.read_bytes()).hexdigest()[:16]


_CHILD = """
import warnings, casadi as ca
from optgrasp.ik.compiled import compiled
x = ca.SX.sym("x", 2)
f = compiled(ca.Function("og_cache_fn", [x], [ca.sin(x[0]) * x[1]]))
print(float(f([0.5, 2.0])))
"""


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_a_damaged_entry_is_rebuilt_with_a_warning(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("OPTGRASP_CACHE", str(tmp_path))
    compiled(_fn())
    (so,) = tmp_path.glob("og_cache_fn_*.so")
    data = so.read_bytes()
    so.write_bytes(data[: len(data) // 3] if damage == "truncated" else b"\x7fELF" + b"x" * 999)
    # in a child process: loading a truncated shared object kills it with SIGBUS
    env = {**os.environ, "OPTGRASP_CACHE": str(tmp_path),
           "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, check=False,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert float(res.stdout.split()[-1]) == pytest.approx(np.sin(0.5) * 2.0)
    assert "corrupt" in res.stderr and "rebuilding" in res.stderr
    (fresh,) = tmp_path.glob("og_cache_fn_*.so")
    assert fresh.read_bytes() == data


def test_an_unusable_cache_falls_back_to_a_temporary_one(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("OPTGRASP_CACHE", str(blocker / "cache"))
    with pytest.warns(CacheWarning, match=r"a_file/cache is not usable .* using .* for this "):
        f = compiled(_fn("og_cache_fallback"))
    assert _value(f) == pytest.approx(np.sin(0.5) * 2.0)


def test_geometric_ik_works_with_an_unusable_cache(tmp_path, monkeypatch, justina):
    from optgrasp.ik.geometric import GeometricIK

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv("OPTGRASP_CACHE", str(blocker))
    with pytest.warns(CacheWarning, match="not usable"):
        ik = GeometricIK(justina)
    q = np.array([0.1, 0.2, 0.0, 1.2, 0.1, 0.4, 0.0])
    assert ik.solve(justina.fk(q)).success


def test_eight_threads_build_solvers_concurrently(tmp_path, monkeypatch, justina):
    from optgrasp.ik.nlp import NlpIK

    cache, work = tmp_path / "cache", tmp_path / "work"
    work.mkdir()
    monkeypatch.setenv("OPTGRASP_CACHE", str(cache))
    monkeypatch.chdir(work)
    solvers, errors = [None] * 8, []

    def build(i: int) -> None:
        try:
            solvers[i] = NlpIK(justina)
        except Exception as exc:  # noqa: BLE001 - collected and asserted below
            errors.append(repr(exc))

    threads = [threading.Thread(target=build, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert errors == []
    assert list(work.iterdir()) == []
    target = justina.fk(np.array([0.1, 0.2, 0.0, 1.2, 0.1, 0.4, 0.0]))
    assert all(s.solve(target).success for s in solvers)
    assert all(p.suffix == ".so" for p in Path(cache).iterdir())


@pytest.mark.parametrize("machine, flags, want", [
    ("x86_64", "fpu sse2 avx2 fma bmi2", ("-mfma", "-mavx2")),
    ("x86_64", "fpu sse2 avx", ()),
    ("aarch64", "fp asimd fma avx2", ()),
])
def test_fused_multiply_add_only_where_the_processor_has_it(tmp_path, monkeypatch, machine,
                                                           flags, want):
    info = tmp_path / "cpuinfo"
    info.write_text(f"processor\t: 0\nflags\t\t: {flags}\n")
    monkeypatch.setattr(mod.platform, "machine", lambda: machine)
    assert mod._cpu_flags(str(info)) == want
    assert mod._cpu_flags(str(tmp_path / "missing")) == ()
