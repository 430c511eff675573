#!/usr/bin/env python3
"""The cost of calling the estimator from Python, on T1-class arms.

For each robot, N times, interleaved:

  (i)  the wall time of ``ftw.evaluate(robot, threads=T, map=False)`` seen from
       Python, against ``Estimate.seconds`` (Rust's own timing of the estimator
       call inside that same call): the difference is what the binding adds
       (argument conversion, releasing and taking the GIL, building the
       Estimate);
  (ii) ``ftw evaluate ROBOT --json --threads T`` in a separate process: its
       ``seconds`` field (the CLI's timing of the same estimator call).

Prints a Markdown table of medians: overhead = (python_wall - rust_inside) /
rust_inside, and python_wall against the CLI's seconds (which also shows
run-to-run noise of the machine, since it is another process).

    python crates/python/bench/overhead.py [--repeats 10] [--threads T] [--check]

``--check`` exits 1 when a robot's median overhead is above ``--max-overhead``
percent (default 2).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
DEFAULT_ROBOTS = [
    "examples/t1.toml",
    "examples/spatial5.toml",
    "examples/special/coax12-f5.toml",
]


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("robots", nargs="*", default=DEFAULT_ROBOTS, help="robot files (default: T1, S5, coax12-f5)")
    p.add_argument("--repeats", "-n", type=int, default=10, help="runs per robot and side (default 10)")
    p.add_argument("--threads", "-t", type=int, default=os.cpu_count() or 1, help="estimator threads (default: cores)")
    p.add_argument(
        "--bin",
        default=os.environ.get("FTW_BIN") or str(REPO / "target" / "release" / "ftw"),
        help="the ftw binary (default: FTW_BIN or target/release/ftw)",
    )
    p.add_argument("--check", action="store_true", help="exit 1 when a median overhead exceeds --max-overhead")
    p.add_argument("--max-overhead", type=float, default=2.0, help="percent (default 2)")
    p.add_argument("--json", dest="json_out", metavar="FILE", help="also write the raw timings as JSON")
    return p.parse_args(argv)


def resolve(path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() or p.exists() else REPO / p


def cli_seconds(binary: str, robot: Path, threads: int) -> float:
    out = subprocess.run(
        [binary, "evaluate", str(robot), "--json", "--threads", str(threads)],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    return float(json.loads(out.stdout)["seconds"])


def main(argv=None) -> int:
    args = parse_args(argv)
    import ftw

    if not Path(args.bin).is_file():
        print(f"error: the ftw binary is missing: {args.bin} (cargo build --release -p ftw, or FTW_BIN)", file=sys.stderr)
        return 2
    rows, raw = [], {}
    for name in args.robots:
        path = resolve(name)
        robot = ftw.Robot(path)
        # One untimed run of each side: page cache, lazy initialisation, thread pools.
        ftw.evaluate(robot, threads=args.threads, map=False)
        cli_seconds(args.bin, path, args.threads)
        wall, inside, cli = [], [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            est = ftw.evaluate(robot, threads=args.threads, map=False)
            wall.append(time.perf_counter() - t0)
            inside.append(est.seconds)
            cli.append(cli_seconds(args.bin, path, args.threads))
        overheads = [100.0 * (w - r) / r for w, r in zip(wall, inside)]
        med = statistics.median
        row = {
            "robot": robot.name or path.stem,
            "file": name,
            "runs": args.repeats,
            "python_wall": med(wall),
            "rust_inside": med(inside),
            "overhead_pct": med(overheads),
            "overhead_ms": 1e3 * med([w - r for w, r in zip(wall, inside)]),
            "cli_seconds": med(cli),
            "wall_vs_cli_pct": 100.0 * (med(wall) - med(cli)) / med(cli),
        }
        rows.append(row)
        raw[name] = {"python_wall": wall, "rust_inside": inside, "cli_seconds": cli}
        print(
            f"{row['robot']}: wall {row['python_wall']:.4f} s, inside {row['rust_inside']:.4f} s, "
            f"CLI {row['cli_seconds']:.4f} s",
            file=sys.stderr,
            flush=True,
        )

    print(f"\nftw {ftw.__version__}, {args.threads} threads, {args.repeats} interleaved runs per robot, medians\n")
    print("| robot | Python wall (s) | Rust inside (s) | overhead | overhead (ms) | CLI seconds (s) | Python wall vs CLI |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(
            f"| {r['robot']} (`{r['file']}`) | {r['python_wall']:.4f} | {r['rust_inside']:.4f} | "
            f"{r['overhead_pct']:+.3f} % | {r['overhead_ms']:.3f} | {r['cli_seconds']:.4f} | "
            f"{r['wall_vs_cli_pct']:+.1f} % |"
        )
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({"summary": rows, "raw": raw}, indent=2) + "\n")
    if args.check:
        bad = [r for r in rows if r["overhead_pct"] > args.max_overhead]
        for r in bad:
            print(
                f"error: {r['robot']}: median overhead {r['overhead_pct']:.3f} % > {args.max_overhead} %",
                file=sys.stderr,
            )
        if bad:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
