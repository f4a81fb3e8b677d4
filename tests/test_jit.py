"""The numba helpers: the kernel imports and runs from a read-only install with no writable home
(numba's cache); an edit of any module compiles the package's cached functions again; a borrowed
view is the array it is taken of, compiled and with the JIT disabled."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from mecanum_gym.physics.jit import borrowed

PACKAGE = Path(__file__).resolve().parents[1] / "mecanum_gym"

SCRIPT = """
import warnings
warnings.simplefilter("always")
import numpy as np
import mecanum_gym.physics.kernel as kernel
print(kernel.__file__)
from mecanum_gym.physics.noise import counter_normal
print(counter_normal(np.uint64(1), np.int64(2), np.int64(3)))
"""


def package_folders(package: Path) -> list[Path]:
    """The package's folder and those of its subpackages."""
    return [package, *(path.parent for path in package.glob("*/__init__.py"))]


def read_only_install(root: Path) -> Path:
    """A copy of the package that nothing can be written into, not even by root: its folders and
    files lose their write permission, and each ``__pycache__`` is taken by a plain file."""
    site = root / "site"
    package = site / "mecanum_gym"
    shutil.copytree(PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    for folder in package_folders(package):
        (folder / "__pycache__").write_text("")
        for path in [*folder.iterdir(), folder]:
            path.chmod(0o555 if path.is_dir() else 0o444)
    return site


def make_writable(site: Path) -> None:
    """Undo :func:`read_only_install`'s permissions (so that pytest can remove the copy)."""
    for folder in package_folders(site / "mecanum_gym"):
        for path in [folder, *folder.iterdir()]:
            path.chmod(0o755)


def run(site: Path, home: Path, cache: Path | None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "XDG_"))}
    env.update(HOME=str(home), PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1")
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    return subprocess.run(
        [sys.executable, "-c", SCRIPT],
        env=env,
        cwd=site.parent,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


@pytest.mark.slow
def test_no_writable_cache_folder_compiles_without_cache_and_warns_once(tmp_path: Path) -> None:
    site = read_only_install(tmp_path)
    (tmp_path / "file").write_text("")
    home = tmp_path / "file" / "home"  # below a plain file: no ~/.cache can be made
    try:
        result = run(site, home, cache=None)
        assert result.returncode == 0, result.stderr
        assert result.stdout.splitlines()[0].startswith(str(site))
        assert result.stderr.count("NUMBA_CACHE_DIR") == 1, result.stderr
        assert "cannot cache function" in result.stderr
        # With NUMBA_CACHE_DIR writable, the cache goes there and nothing is said.
        cache = tmp_path / "numba-cache"
        cached = run(site, home, cache=cache)
        assert cached.returncode == 0, cached.stderr
        assert "NUMBA_CACHE_DIR" not in cached.stderr
        assert cached.stdout.splitlines()[1] == result.stdout.splitlines()[1]
        assert list(cache.rglob("*.nbi"))
    finally:
        make_writable(site)


INNER = """
from mecanum_gym.physics.jit import njit


@njit(inline="always")
def inner() -> float:
    return {value}
"""
OUTER = """
from mecanum_gym.physics.jit import njit
from mecanum_gym.physics.probe_inner import inner


@njit()
def outer() -> float:
    return inner()
"""


def test_an_edit_in_one_module_compiles_the_cached_functions_of_the_others_again(tmp_path: Path) -> None:
    """numba alone would keep ``outer``'s compiled code, which inlined the old ``inner``; ``inner``
    lives in a subpackage, ``outer`` at the top, so that the stamp must cover both."""
    package = tmp_path / "site" / "mecanum_gym"
    shutil.copytree(PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "probe_outer.py").write_text(OUTER)
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(package.parent)
    outputs, cached = [], []
    for value in (1.0, 2.0, 2.0):
        (package / "physics" / "probe_inner.py").write_text(INNER.format(value=value))
        result = subprocess.run(
            [sys.executable, "-c", "from mecanum_gym.probe_outer import outer; print(outer())"],
            env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False,
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        outputs.append(float(result.stdout))
        files = (package / "__pycache__").glob("probe_outer.outer-*")
        cached.append({path.name: path.stat().st_mtime_ns for path in files})
    assert outputs == [1.0, 2.0, 2.0]
    assert cached[0] and cached[1] != cached[0]  # cached, then compiled again after the edit
    assert cached[2] == cached[1]  # and taken from the cache when nothing changed


@numba.njit
def _number_rows_through_borrowed_views(a: np.ndarray) -> float:
    """Write ``i + j`` into ``a[i, j]`` through row views of a borrowed view; the sum read back."""
    view = borrowed(a)
    total = 0.0
    for i in range(view.shape[0]):
        row = view[i]
        for j in range(row.shape[0]):
            row[j] = i + j
        total += row.sum()
    return total


def test_borrowed_view_reads_and_writes_the_array_it_is_taken_of() -> None:
    a = np.zeros((5, 3))
    total = _number_rows_through_borrowed_views(a)
    expected = np.add.outer(np.arange(5.0), np.arange(3.0))
    np.testing.assert_array_equal(a, expected)
    assert total == expected.sum()
    # a strided (non-contiguous) array keeps its strides
    b = np.zeros((5, 6))[:, ::2]
    _number_rows_through_borrowed_views(b)
    np.testing.assert_array_equal(b, expected)


NO_JIT_SCRIPT = """
import json
import numpy as np
import gymnasium as gym
import mecanum_gym
env = gym.make("MecanumTrack-v0", scenario="paper_s2r")
env.reset(seed=3)
for _ in range(3):
    obs, *_ = env.step(np.full(4, 0.5, dtype=np.float32))
print(json.dumps(obs.tolist()))
"""


@pytest.mark.slow
def test_kernel_without_jit_steps_as_the_compiled_one() -> None:
    """With ``NUMBA_DISABLE_JIT=1`` (``borrowed`` is then the array itself) the same steps."""
    results = []
    for disable in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": disable}
        done = subprocess.run(
            [sys.executable, "-c", NO_JIT_SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert done.returncode == 0, done.stderr
        results.append(np.array(json.loads(done.stdout.strip().splitlines()[-1])))
    np.testing.assert_allclose(results[1], results[0], rtol=1e-6, atol=1e-9)
