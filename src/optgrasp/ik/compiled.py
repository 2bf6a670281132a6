"""Compile CasADi functions to C with gcc and cache the shared objects on disk.

The cache directory is ``$OPTGRASP_CACHE`` (default ``~/.cache/optgrasp``);
the file name carries a hash of the generated source, so a changed model or
setting compiles anew while a new process with the same one loads the old
object in milliseconds.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from optgrasp.errors import OptgraspError


class CompileError(OptgraspError):
    """gcc could not build a generated solver."""


def cache_dir() -> Path:
    """The compiled-solver cache folder (created on demand)."""
    root = os.environ.get("OPTGRASP_CACHE") or Path.home() / ".cache" / "optgrasp"
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiled(fn: ca.Function, tag: str = "") -> ca.Function:
    """``fn`` as generated C compiled by gcc, loaded from the cache when present."""
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            src_name = fn.generate(f"{fn.name()}.c", {"with_header": False})
        finally:
            os.chdir(cwd)
        src = Path(tmp) / src_name
        digest = hashlib.sha256(src.read_bytes() + tag.encode()).hexdigest()[:16]
        target = cache_dir() / f"{fn.name()}_{digest}.so"
        if not target.exists():
            out = Path(tmp) / "lib.so"
            cmd = [shutil.which("gcc") or "gcc", "-O2", "-shared", "-fPIC", str(src), "-o",
                   str(out), "-lm"]
            try:
                subprocess.run(cmd, check=True, capture_output=True, text=True)
            except (OSError, subprocess.CalledProcessError) as exc:
                detail = getattr(exc, "stderr", "") or str(exc)
                raise CompileError(f"gcc failed on {fn.name()}: {detail[:500]}") from exc
            tmp_target = target.with_suffix(f".{os.getpid()}.tmp")
            shutil.copyfile(out, tmp_target)
            os.replace(tmp_target, target)        # atomic for concurrent processes
    return ca.external(fn.name(), str(target))
