"""Score several policies with mecanum-eval and read its summary.json.

python examples/compare_policies.py --seeds 10000-10019 --out results/compare
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

POLICIES = ["pid", "smc", "nnasmc", "smc:tuned", "best", "agents/pretrained/residual_ppo_s2r.zip"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="randomized_s2r", help="preset or YAML scenario file")
    parser.add_argument("--seeds", default="10000-10019", help="e.g. 10000-10099")
    parser.add_argument("--out", type=Path, default=Path("results/compare"))
    args = parser.parse_args()

    subprocess.run(
        [
            "mecanum-eval",
            "--policy",
            *POLICIES,
            "--scenario",
            args.scenario,
            "--seeds",
            args.seeds,
            "--out",
            str(args.out),
        ],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    summary = json.loads((args.out / "summary.json").read_text())
    rows = []
    for policy, scenarios in summary["results"].items():
        metrics = scenarios[args.scenario]
        rows.append((metrics["settled_rmse"]["mean"], policy, metrics))
    print(f"{args.scenario}, {len(summary['settings']['seeds'])} seeds, best first:")
    for rmse, policy, metrics in sorted(rows, key=lambda row: row[0]):
        energy, chattering = metrics["control_energy"]["mean"], metrics["chattering"]["mean"]
        print(
            f"  {policy:40} settled {rmse * 1e3:7.3f} mm, energy {energy:9.4g},"
            f" chattering {chattering:.3g} N m"
        )


if __name__ == "__main__":
    main()
