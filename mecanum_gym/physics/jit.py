"""The numba decorator of the kernel: ``numba.njit`` with an on-disk cache where one can be written.

numba keeps compiled functions beside their source (``__pycache__``) or in the user's cache folder
(``~/.cache/numba``), or in ``NUMBA_CACHE_DIR`` when that is set. With none of them writable (a
read-only install run by a user without a writable home, as in many containers and services),
``numba.njit(cache=True)`` refuses to decorate. :func:`njit` then compiles without a cache (so each
process compiles the kernel again) and warns once, naming ``NUMBA_CACHE_DIR`` as the remedy.

numba keeps a function's compiled code while the function's own file is unchanged, but the code
also holds what it inlined or called from the package's other files: after an edit or a ``git
pull`` that changes only those, it would run the old physics. So the package's functions are
cached under the stamp of the whole package (:func:`package_stamp`, a digest of every module of
``mecanum_gym`` and of its subpackages): any change of any module compiles them again.

:data:`jitted` and :data:`inlined` are the two decorators of the physics: compiled on its own, or
inlined into the caller.

:func:`compiled` looks up, once, the machine code a dispatcher runs for given argument types: a
caller that passes arguments of those same types at every call (the simulator passes its own
arrays) skips numba's type dispatch, which for a tuple of arrays costs more than a one-robot step.

:data:`borrowed` gives compiled code a view of an array without numba's reference counting. numba
counts the references to an array's memory atomically: every view made of it (a row ``a[i]``, a
slice) and every array a function takes costs an atomic increment and a decrement, which in the
kernel's row loop cost more than the physics.
"""

from __future__ import annotations

import functools
import hashlib
import platform
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import llvmlite.binding
import numba
import numpy as np
from numba.core import caching, types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = ["borrowed", "compiled", "host_cpu", "inlined", "jitted", "njit", "package_stamp"]

F = TypeVar("F", bound=Callable[..., Any])

_warned = False
#: The folder of ``mecanum_gym``, whose every module stamps the cached functions.
_PACKAGE = Path(__file__).resolve().parents[1]


@functools.cache
def _digest(files: tuple[tuple[str, int, int], ...]) -> bytes:
    """SHA-256 of the names and contents of ``files`` (path in the package, mtime, size: the memo's key)."""
    digest = hashlib.sha256()
    for name, _, _ in files:
        digest.update(name.encode() + b"\0" + (_PACKAGE / name).read_bytes())
    return digest.digest()


#: The prefixes of the CPU features :func:`host_cpu` names: the vector extensions.
_VECTOR_FEATURES = ("avx", "fma", "sse4", "neon", "sve", "asimd")


@functools.cache
def host_cpu() -> str:
    """The CPU that runs and compiles the kernel: its model, numba's target and the vector extensions.

    For example ``"AMD EPYC (znver3: avx avx2 fma sse4.1 sse4.2 sse4a)"``. The target and features
    are those numba compiles for (``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES`` when set, else the
    host's); the model is ``/proc/cpuinfo``'s on Linux, ``platform.processor()`` elsewhere.
    """
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            names = [line.split(":", 1)[1].strip() for line in f if line.startswith(("model name", "Model"))]
        model = names[0] if names else model
    except OSError:
        pass
    target = numba.config.CPU_NAME or llvmlite.binding.get_host_cpu_name()
    if numba.config.CPU_FEATURES:
        features = [f[1:] for f in numba.config.CPU_FEATURES.split(",") if f.startswith("+")]
    else:
        features = [name for name, on in llvmlite.binding.get_host_cpu_features().items() if on]
    vector = sorted(name for name in features if name.startswith(_VECTOR_FEATURES))
    return f"{model} ({target}: {' '.join(vector) or 'no vector extensions'})"


def package_stamp() -> bytes:
    """A digest of every module of ``mecanum_gym`` and its subpackages: the source stamp of the cache.

    The modules are named by their path in the package, so that moving one changes the stamp too.
    """
    files = sorted(_PACKAGE.rglob("*.py"))
    return _digest(
        tuple(
            (path.relative_to(_PACKAGE).as_posix(), path.stat().st_mtime_ns, path.stat().st_size)
            for path in files
        )
    )


class _PackageStamped:
    """A numba cache locator, for the package's own files, whose source stamp is :func:`package_stamp`."""

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not Path(py_file).resolve().is_relative_to(_PACKAGE):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]

    def get_source_stamp(self) -> bytes:
        return package_stamp()


def _stamp_the_package() -> None:
    """Put :class:`_PackageStamped` versions of numba's file-backed locators first, in numba's order."""
    implementation = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # older numba: private
    locators = implementation._locator_classes
    file_backed = [c for c in locators if issubclass(c, caching._SourceFileBackedLocatorMixin)]
    for position, locator in enumerate(file_backed):
        locators.insert(position, type(f"Package{locator.__name__}", (_PackageStamped, locator), {}))


_stamp_the_package()


def njit(**options: Any) -> Callable[[F], F]:
    """``numba.njit(cache=True, **options)``, or without the cache when no cache folder is writable.

    :param options: other options of ``numba.njit`` (``nogil``, ``parallel``, ``fastmath``...).
    """

    def decorate(function: F) -> F:
        """``function`` compiled with these options (and cached, where a cache folder is writable)."""
        global _warned
        try:
            return numba.njit(cache=True, **options)(function)
        except RuntimeError as error:
            if "cannot cache" not in str(error):
                raise
            if not _warned:
                _warned = True
                warnings.warn(
                    "numba finds no writable cache folder (beside the package or in the home folder): "
                    "the kernel is compiled without a cache in every process; set NUMBA_CACHE_DIR to a "
                    f"writable folder to keep it ({error})",
                    stacklevel=2,
                )
            return numba.njit(cache=False, **options)(function)

    return decorate


#: The physics' compiled functions: IEEE arithmetic as written (no fast-math: the traces are bit for
#: bit), without the GIL.
jitted = njit(fastmath=False, nogil=True)
#: Small functions on the RK4 path, inlined into their callers (a call passes every array
#: argument as a reference-counted struct, which costs more than their arithmetic).
inlined = njit(fastmath=False, nogil=True, inline="always")


def compiled(function: Callable[..., Any], *args: Any) -> Callable[..., Any]:
    """The compiled code of the njit ``function`` for the types of ``args`` (compiling it if needed).

    Call it only with arguments of exactly those types (numba checks a dtype, not the number of
    dimensions or the memory layout of an array). With ``NUMBA_DISABLE_JIT=1``, ``function`` itself.

    :param function: a function decorated by :func:`njit`.
    :param args: arguments of the types it will be called with.
    """
    compile_for = getattr(function, "compile", None)
    if compile_for is None:  # the JIT is disabled: a plain Python function
        return function
    return compile_for(tuple(numba.typeof(arg) for arg in args))


def _borrow(typingctx: Any, array: Any) -> Any:
    """The typing and code of :data:`borrowed` for numba: the array's fields, with no meminfo."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        source = make_array(array)(context, builder, value=args[0])
        view = make_array(array)(context, builder)
        populate_array(
            view,
            data=source.data,
            shape=source.shape,
            strides=source.strides,
            itemsize=source.itemsize,
            meminfo=None,
        )
        return view._getvalue()

    return array(array), codegen


def _same_array(array: np.ndarray) -> np.ndarray:
    """:func:`borrowed` with the JIT disabled: the array itself."""
    return array


#: ``borrowed(array)``, in compiled code: a view of ``array`` (same type, data, shape and
#: strides) that carries no reference to its memory, so that neither it nor any view made of it
#: nor passing it to a function costs reference counting. It is valid only while ``array`` is
#: alive: take it of an argument of the function (its caller holds the argument for the call),
#: never of an array the function allocates or returns. With ``NUMBA_DISABLE_JIT=1``, ``array``.
borrowed: Callable[[np.ndarray], np.ndarray] = _same_array if numba.config.DISABLE_JIT else intrinsic(_borrow)
