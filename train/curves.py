r"""Learning curves from the periodic evaluations of ``mecanum-train`` runs, as a PNG.

::

    python -m train.curves runs/residual_sac_s0 runs/residual_sac_s1 runs/sac_s0 ... \
        --out results/learning_curves.png

Runs whose directory names differ only by the ``_s<seed>`` suffix form one group, drawn as the
mean over its seeds with the band from the lowest to the highest seed. Each panel is one metric
of ``evaluations.csv`` (held-out evaluation seeds, see :mod:`train.train`), on a log scale.
"""

from __future__ import annotations

import argparse
import csv
import re
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from train.cli import summary

__all__ = ["group_runs", "main", "plot_learning_curves", "read_evaluations"]

PANELS = (
    ("position_rmse", "position RMSE (m)"),
    ("settled_rmse", "RMSE after 5 s (m)"),
    ("control_energy", "control energy (N$^2$ m$^2$ s)"),
    ("chattering", "chattering (N m)"),
)


def read_evaluations(run: str | Path) -> dict[str, NDArray[np.float64]]:
    """The columns of ``RUN/evaluations.csv`` as float arrays.

    :raises FileNotFoundError: the run has no evaluation log.
    """
    path = Path(run) / "evaluations.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no evaluation log {path}")
    with path.open() as file:
        rows = list(csv.DictReader(file))
    if not rows:
        raise ValueError(f"{path} holds no evaluation")
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


def group_runs(runs: Sequence[str | Path]) -> dict[str, list[Path]]:
    """Runs grouped by directory name without its ``_s<seed>`` suffix, in the order given.

    The ``run`` folder of a ``mecanum-sweep`` trial is named by its trial's folder,
    ``<config>_s<seed>_<trial id>``, without the trial id.
    """
    groups: dict[str, list[Path]] = defaultdict(list)
    for run in runs:
        path = Path(run)
        name = path.name
        if name == "run":
            name = re.sub(r"_[0-9a-f]+_\d+$", "", path.parent.name)
        groups[re.sub(r"_s\d+$", "", name)].append(path)
    return dict(groups)


def plot_learning_curves(runs: Sequence[str | Path], out: str | Path) -> Path:
    """Write the learning curves of ``runs`` to the PNG ``out``; returns its path.

    Seeds of a group are compared at the evaluation steps they all have.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.6), constrained_layout=True)
    for label, paths in group_runs(runs).items():
        logs = [read_evaluations(p) for p in paths]
        steps = sorted(set.intersection(*(set(log["timesteps"].tolist()) for log in logs)))
        for ax, (key, title) in zip(axes, PANELS, strict=True):
            values = np.array([[log[key][list(log["timesteps"]).index(s)] for s in steps] for log in logs])
            line = ax.plot(steps, values.mean(axis=0), label=f"{label} ({len(paths)} seeds)")[0]
            ax.fill_between(steps, values.min(axis=0), values.max(axis=0), alpha=0.2, color=line.get_color())
            ax.set_title(title)
            ax.set_yscale("log")
            ax.set_xlabel("env steps")
    axes[0].legend(fontsize=8)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m train.curves", description=summary(__doc__))
    parser.add_argument("runs", nargs="+", help="run directories of mecanum-train")
    parser.add_argument("--out", default="results/learning_curves.png", help="PNG file to write")
    args = parser.parse_args(argv)
    print(f"wrote {plot_learning_curves(args.runs, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
