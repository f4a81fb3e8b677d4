"""The kernel imports and runs from a read-only install with no writable home (numba's cache)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "mecanum_gym"

SCRIPT = """
import warnings
warnings.simplefilter("always")
import numpy as np
import mecanum_gym.kernel as kernel
print(kernel.__file__)
from mecanum_gym.signals import counter_normal
print(counter_normal(np.uint64(1), np.int64(2), np.int64(3)))
"""


def read_only_install(root: Path) -> Path:
    """A copy of the package that nothing can be written into, not even by root: its folder and
    files lose their write permission, and ``__pycache__`` is taken by a plain file."""
    site = root / "site"
    shutil.copytree(PACKAGE, site / "mecanum_gym", ignore=shutil.ignore_patterns("__pycache__"))
    (site / "mecanum_gym" / "__pycache__").write_text("")
    for path in [site / "mecanum_gym", *(site / "mecanum_gym").iterdir()]:
        path.chmod(0o555 if path.is_dir() else 0o444)
    return site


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
        for path in [site / "mecanum_gym", *(site / "mecanum_gym").iterdir()]:
            path.chmod(0o755)
