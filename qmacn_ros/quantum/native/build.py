"""Compile the native kernel (qnn_kernel.c) at first use and load it with ctypes.

The shared library is built by the C compiler ``$CC`` (default ``gcc``) with FLAGS (-O3 -march=native) into
a cache folder (``$QMACN_KERNEL_CACHE``, else ``$XDG_CACHE_HOME/qmacn_ros``, else
``~/.cache/qmacn_ros``), under a name that hashes the sources, the flags and this machine's CPU, so a
cache shared by different hosts never hands one host another's binary. The build writes a temporary
file and renames it, so processes that build at the same time do not see a half-written library.
Without a compiler (or when the build fails) :func:`load` returns None and :func:`unavailable_reason`
says why; callers then use the torch engine.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

SOURCE_DIR = Path(__file__).resolve().parent
SOURCES = ("qnn_kernel.c", "qnn_kernel_impl.h")
#: -ffp-contract=fast: fused multiply-adds (about 12 % faster than ISO C's default of none); results are
#: reproducible for one binary, i.e. on one CPU type (the cache name hashes the CPU's flags)
FLAGS = ("-O3", "-march=native", "-ffp-contract=fast", "-fPIC", "-shared", "-std=c99")
_reason: str | None = None


def cache_dir() -> Path:
    """Where built kernels are kept (see the module docstring)."""
    explicit = os.environ.get("QMACN_KERNEL_CACHE")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "qmacn_ros"


def _cpu_identity() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):  # x86, ARM
                return line
    except OSError:
        pass
    return platform.processor()


def _library_name(compiler: list[str]) -> str:
    digest = hashlib.sha256()
    for name in SOURCES:
        digest.update((SOURCE_DIR / name).read_bytes())
    digest.update(" ".join((*compiler, *FLAGS, platform.machine(), _cpu_identity())).encode())
    return f"qnn_kernel-{digest.hexdigest()[:16]}.so"


def _build(compiler: list[str], target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=target.stem, suffix=".so.tmp", dir=target.parent)
    os.close(fd)
    try:
        subprocess.run([*compiler, *FLAGS, "-o", tmp, str(SOURCE_DIR / "qnn_kernel.c"), "-lm"],
                       check=True, capture_output=True, text=True, timeout=120)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@lru_cache(maxsize=1)
def load() -> ctypes.CDLL | None:
    """The kernel library, built if needed; None if it cannot be built (see :func:`unavailable_reason`)."""
    global _reason
    _reason = None
    compiler = shlex.split(os.environ.get("CC") or "gcc")  # e.g. "ccache gcc"
    if shutil.which(compiler[0]) is None:
        _reason = f"no C compiler {compiler[0]!r} on PATH"
        return None
    try:
        target = cache_dir() / _library_name(compiler)
        if not target.exists():
            _build(compiler, target)
        lib = ctypes.CDLL(str(target))
    except subprocess.CalledProcessError as err:
        _reason = f"building {target.name} failed: {err.stderr.strip()[-500:]}"
        return None
    except (OSError, subprocess.TimeoutExpired) as err:
        _reason = f"building or loading the kernel in {cache_dir()} failed: {err}"
        return None
    pointer, integer = ctypes.c_void_p, ctypes.c_int
    for precision in ("f32", "f64"):
        forward = getattr(lib, f"qnn_forward_{precision}")
        forward.argtypes = [integer] * 4 + [pointer] + [integer] * 4 + [pointer] * 6
        backward = getattr(lib, f"qnn_backward_{precision}")
        backward.argtypes = [integer] * 4 + [pointer] + [integer] * 4 + [pointer] * 10
        forward.restype = backward.restype = integer
    return lib


def unavailable_reason() -> str | None:
    """Why :func:`load` returned None (None when it did not)."""
    load()
    return _reason


__all__ = ["cache_dir", "load", "unavailable_reason"]
