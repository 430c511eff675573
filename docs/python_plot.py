#!/usr/bin/env python3
"""Plots the failure-tolerant and the unrestricted workspace of T1 (and of P4)
with the Python package (docs/python.md).

    python docs/python_plot.py [OUT.png] [--p4 OUT_P4.png | --no-p4]

writes OUT.png (default docs/python-t1-workspace.png): the r-z half-plane of
examples/t1.toml, the failure-tolerant share of the turn about joint 1 next to
the reachable share; and docs/python-p4-workspace.png: the x-y plane of
examples/p4.toml (planar pose), the failure-tolerant share of the orientation
samples next to the reachable share.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import ftw  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def si(value: float) -> str:
    return f"{value:.4g}"


def unit(text: str) -> str:
    """``m^3 rad^3`` as mathtext superscripts."""
    return re.sub(r"\^(\d+)", r"$^{\1}$", text)


def plot(robot_file: Path, out: Path, axis: tuple[str, str], share: str) -> ftw.Estimate:
    est = ftw.evaluate(robot_file)
    grid = est.map
    x0, x1, y0, y1 = grid.extent
    height = 4.8
    panel = max(2.6, height * (x1 - x0) / (y1 - y0))
    fig, axes = plt.subplots(
        1, 2, figsize=(2 * panel + 2.0, height + 1.0), sharex=True, sharey=True, constrained_layout=True
    )
    units = unit(est.units)
    panels = [
        (grid.tolerant, f"failure tolerant $W_F$\n$S_F$ = {si(est.s_f)} {units}"),
        (grid.reachable, f"unrestricted $W_0$\n$S_{{0max}}$ = {si(est.s_0max)} {units}"),
    ]
    for ax, (values, title) in zip(axes, panels):
        image = ax.imshow(
            values,
            origin="lower",
            extent=grid.extent,
            vmin=0.0,
            vmax=1.0,
            cmap="viridis",
            interpolation="nearest",
        )
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(f"{axis[0]} / m")
        ax.set_aspect("equal")
    axes[0].set_ylabel(f"{axis[1]} / m")
    fig.colorbar(image, ax=axes, shrink=0.85, label=share)
    name = est.name or robot_file.stem
    fig.suptitle(
        f"{name} ({robot_file.name}): $S_F / S_{{0max}}$ = {100 * est.ratio:.2f} %\n"
        f"grid {est.grid} of the reach (cell {si(est.cell_side)} m)",
        fontsize=11,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight", pad_inches=0.15)
    plt.close(fig)
    print(f"{out}: S_F = {si(est.s_f)} {est.units}, S_0max = {si(est.s_0max)} {est.units}, ratio {100 * est.ratio:.2f} %")
    return est


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", nargs="?", default=str(REPO / "docs" / "python-t1-workspace.png"))
    p.add_argument("--p4", default=str(REPO / "docs" / "python-p4-workspace.png"), help="the P4 figure")
    p.add_argument("--no-p4", action="store_true", help="only the T1 figure")
    args = p.parse_args(argv)
    plot(REPO / "examples" / "t1.toml", Path(args.out), ("r", "z"), "share of the turn about joint 1")
    if not args.no_p4:
        plot(REPO / "examples" / "p4.toml", Path(args.p4), ("x", "y"), "share of the orientation samples")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
