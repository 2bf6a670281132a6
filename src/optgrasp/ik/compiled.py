"""Compile CasADi functions to C with gcc and cache the shared objects on disk.

The cache directory is ``$OPTGRASP_CACHE`` (default ``~/.cache/optgrasp``). An
entry is named ``<function>_<key>-<sha>.so``: ``key`` hashes the function's
serialized expression graph (what the C code is generated from), the tag, the
CasADi version and the compiler flags, so a warm cache is found without
generating any C; ``sha`` is the SHA-256 of the shared object's own bytes,
checked before it is loaded, so a truncated or corrupt entry is rebuilt (with a
warning) instead of being mapped into the process. Builds happen in a private
temporary folder inside the cache and end with one atomic rename, so processes
and threads building the same function never see each other's partial files.
A cache that cannot be written falls back to a temporary folder for this
process (with a warning); when no folder at all can be written the uncompiled
CasADi function is returned (with a warning).
"""

from __future__ import annotations

import atexit
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path

import casadi as ca

from optgrasp.errors import OptgraspError

log = logging.getLogger(__name__)

def _cpu_flags(cpuinfo: str = "/proc/cpuinfo") -> tuple[str, ...]:
    """``-mfma -mavx2`` on an x86-64 processor that has both (fused multiply-adds: about a
    fifth fewer instructions in the IK searches), else nothing. They are part of the cache
    key, so an object built with them is never loaded by a machine that computed a key
    without them."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return ()
    try:
        with open(cpuinfo) as f:
            flags = next((line.split(":", 1)[1].split() for line in f
                          if line.startswith("flags")), [])
    except OSError:
        return ()
    return ("-mfma", "-mavx2") if {"fma", "avx2"} <= set(flags) else ()


#: -fno-math-errno lets sqrt be one instruction, -fno-semantic-interposition lets gcc inline
#: the small helpers (casadi_sq, casadi_fabs, ...) of a shared object
_CFLAGS = ("-O2", "-fno-math-errno", "-fno-semantic-interposition", *_cpu_flags(), "-shared",
           "-fPIC")
_locks: dict[str, threading.Lock] = {}
_locks_guard = threading.Lock()
_fallback: Path | None = None


class CompileError(OptgraspError):
    """gcc could not build a generated solver."""


class CacheWarning(UserWarning):
    """The compiled-code cache was corrupt or unwritable; the message says what was done."""


def cache_dir() -> Path:
    """The compiled-solver cache folder (created on demand)."""
    root = os.environ.get("OPTGRASP_CACHE") or Path.home() / ".cache" / "optgrasp"
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def function_key(fn: ca.Function, tag: str = "") -> str:
    """16 hex digits identifying ``fn`` (its serialized graph), ``tag``, CasADi and the flags."""
    h = hashlib.sha256()
    for part in (fn.serialize(), tag, ca.__version__, " ".join(_CFLAGS)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _lock(key: str) -> threading.Lock:
    with _locks_guard:
        return _locks.setdefault(key, threading.Lock())


def _warn(msg: str) -> None:
    log.warning(msg)
    warnings.warn(msg, CacheWarning, stacklevel=3)


def _fallback_dir() -> Path:
    """A temporary cache for this process, removed at exit."""
    global _fallback
    with _locks_guard:
        if _fallback is None:
            _fallback = Path(tempfile.mkdtemp(prefix="optgrasp-cache-"))
            atexit.register(shutil.rmtree, _fallback, True)
        return _fallback


def _find(folder: Path, stem: str) -> Path | None:
    """The first entry ``stem-<sha>.so`` whose bytes match its sha; bad ones are removed."""
    for path in sorted(folder.glob(f"{stem}-*.so")):
        want = path.name[len(stem) + 1:-3]
        try:
            ok = _sha(path) == want
        except OSError:
            continue
        if ok:
            return path
        _warn(f"compiled-code cache entry {path} is corrupt (its content does not match the "
              "hash in its name): rebuilding it")
        try:
            path.unlink()
        except OSError:
            pass
    return None


def _build(fn: ca.Function, folder: Path, stem: str) -> Path:
    """Generate C, compile it in a private folder inside ``folder``, rename it into place."""
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=folder))
    try:
        gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
        gen.add(fn)
        src = Path(gen.generate(str(tmp) + os.sep))
        out = tmp / "lib.so"
        cmd = [shutil.which("gcc") or "gcc", *_CFLAGS, str(src), "-o", str(out), "-lm"]
        try:
            subprocess.run(cmd, check=True, capture_output=True, text=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            detail = getattr(exc, "stderr", "") or str(exc)
            raise CompileError(f"gcc failed on {fn.name()}: {detail[:500]}") from exc
        target = folder / f"{stem}-{_sha(out)}.so"
        os.replace(out, target)
        return target
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _entry(fn: ca.Function, folder: Path, stem: str) -> Path:
    with _lock(f"{folder}/{stem}"):
        return _find(folder, stem) or _build(fn, folder, stem)


def _load(fn: ca.Function, path: Path) -> ca.Function | None:
    try:
        return ca.external(fn.name(), str(path))
    except RuntimeError as exc:
        _warn(f"compiled-code cache entry {path} cannot be loaded ({exc}): rebuilding it")
        try:
            path.unlink()
        except OSError:
            pass
        return None


def compiled(fn: ca.Function, tag: str = "") -> ca.Function:
    """``fn`` as generated C compiled by gcc, loaded from the cache when present (see the
    module docstring for the checks and fallbacks); thread-safe."""
    stem = f"{fn.name()}_{function_key(fn, tag)}"
    try:
        folder = cache_dir()
        path = _entry(fn, folder, stem)
    except OSError as exc:
        try:
            folder = _fallback_dir()
            _warn(f"compiled-code cache {os.environ.get('OPTGRASP_CACHE') or '~/.cache/optgrasp'}"
                  f" is not usable ({exc}): using {folder} for this process")
            path = _entry(fn, folder, stem)
        except OSError as exc2:
            _warn(f"no folder to compile {fn.name()} in ({exc2}): using the uncompiled function")
            return fn
    loaded = _load(fn, path)
    if loaded is None:  # a valid-looking entry that does not load: one rebuild
        loaded = _load(fn, _entry(fn, folder, stem))
    if loaded is None:
        raise CompileError(f"the compiled {fn.name()} built in {folder} does not load")
    return loaded
