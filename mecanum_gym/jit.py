"""The numba decorator of the kernel: ``numba.njit`` with an on-disk cache where one can be written.

numba keeps compiled functions beside their source (``__pycache__``) or in the user's cache folder
(``~/.cache/numba``), or in ``NUMBA_CACHE_DIR`` when that is set. With none of them writable (a
read-only install run by a user without a writable home, as in many containers and services),
``numba.njit(cache=True)`` refuses to decorate. :func:`njit` then compiles without a cache (so each
process compiles the kernel again) and warns once, naming ``NUMBA_CACHE_DIR`` as the remedy.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numba

__all__ = ["njit"]

F = TypeVar("F", bound=Callable[..., Any])

_warned = False


def njit(**options: Any) -> Callable[[F], F]:
    """``numba.njit(cache=True, **options)``, or without the cache when no cache folder is writable.

    :param options: other options of ``numba.njit`` (``nogil``, ``parallel``, ``fastmath``...).
    """

    def decorate(function: F) -> F:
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
