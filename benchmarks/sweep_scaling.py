"""Sweep throughput: runs per minute on 1 and 2 local worker processes, and
the per-run overhead of the Dask path against the local one.

The grid is scenario 1 under collision-only and adaptive with 2.5–3.5 m
radio ranges and uniform delays, ``--seeds`` seeds each (default 4: 24
runs). Each configuration starts from an empty results folder, so the figure
includes start-up (the worker pool, or the Dask LocalCluster) and the
coordinator's writing of every record, as a user sees it.

Overhead per run = (wall time of the path − the runs' own summed wall
time / workers) / runs, for the local pool and for Dask at 2 workers; their
difference is what Dask costs per run.

    python benchmarks/sweep_scaling.py [--seeds 4] [--no-dask]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SWEEP = """\
base: {base}
seeds: {seeds}
cases:
  - radio.delay: {{model: uniform, low: 0.001, high: 0.02}}
grid:
  robot_defaults.comm_range: [2.5, 3.0, 3.5]
  algorithm: [collision-only, adaptive]
"""


def run(sweep: Path, out: Path, workers: int, scheduler: str | None) -> tuple[float, float, int]:
    cmd = [sys.executable, "-m", "manet_sim", "sweep", str(sweep), "--out", str(out),
           "--workers", str(workers)]
    if scheduler:
        cmd += ["--scheduler", scheduler]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"sweep failed: {proc.stderr.strip()}")
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    return wall, sum(r["wall_s"] for r in records), len(records)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sweep = tmp / "sweep.yaml"
        sweep.write_text(SWEEP.format(base=ROOT / "scenarios" / "paper-4-robots.yaml",
                                      seeds=args.seeds))
        rows = []
        configs = [("local", 1, None), ("local", 2, None)]
        try:
            import distributed  # noqa: F401
            if not args.no_dask:
                configs.append(("dask LocalCluster", 2, "local"))
        except ImportError:
            print("(dask not installed: pip install -e '.[dask]' to measure it)")
        for name, workers, scheduler in configs:
            out = tmp / f"out-{name.split()[0]}-{workers}"
            wall, busy, n = run(sweep, out, workers, scheduler)
            rows.append((name, workers, n, wall, busy))
            shutil.rmtree(out)
        base_rate = rows[0][2] / rows[0][3] * 60
        print(f"{'executor':<18} {'workers':>7} {'runs':>5} {'wall s':>7} {'runs/min':>9} "
              f"{'speed-up':>8} {'overhead/run s':>15}")
        for name, workers, n, wall, busy in rows:
            rate = n / wall * 60
            overhead = (wall - busy / workers) / n
            print(f"{name:<18} {workers:>7} {n:>5} {wall:>7.2f} {rate:>9.1f} "
                  f"{rate / base_rate:>8.2f} {overhead:>15.3f}")
        if len(rows) == 3:
            print(f"Dask costs {rows[2][3] / n - rows[1][3] / n:+.3f} s per run against the "
                  f"local pool at 2 workers (wall time per run, start-up included)")


if __name__ == "__main__":
    main()
