"""Plots in the style of the paper's figure 3: task success vs. set size and vs. help."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from calibration.atomic import atomic_write
from calibration.registry import METHODS


def _color(method: str) -> str:
    """One colour per method in every plot (its place in the registry)."""
    return f"C{list(METHODS).index(method)}"


def _pyplot():
    """matplotlib, headless; imported on first plot (it costs ~0.5 s at CLI start-up)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    with atomic_write(path, "wb") as f:
        fig.savefig(f, format="png", dpi=120, bbox_inches="tight")
    _pyplot().close(fig)


def plot_success_curves(rows: Sequence[dict], out_dir: str | Path, target: float | None = None) -> list[Path]:
    """Two PNGs from sweep rows: success vs. average set size, and vs. help rate."""
    out_dir = Path(out_dir)
    paths = []
    for x_key, x_label, name in (("set_size", "Average prediction set size", "success_vs_set_size.png"),
                                 ("help_rate", "Human help rate (per step)", "success_vs_help.png")):
        fig, ax = _pyplot().subplots(figsize=(5.5, 4))
        for method in dict.fromkeys(r["method"] for r in rows):
            pts = sorted((r[x_key], r["task_success"]) for r in rows
                         if r["method"] == method and r[x_key] is not None)
            if pts:
                xs, ys = zip(*pts)
                ax.plot(xs, ys, "o-" if len(pts) > 1 else "s", label=METHODS[method].label,
                        ms=4, color=_color(method))
        if target is not None:
            ax.axhline(target, color="grey", ls="--", lw=1, label=f"target {target:.2f}")
        ax.set_xlabel(x_label)
        ax.set_ylabel("Task success rate")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        _save(fig, out_dir / name)
        paths.append(out_dir / name)
    return paths


def plot_deviation(deviations: dict[str, dict[str, float]], path: str | Path, target: float) -> Path:
    """Bars of (empirical - target) task success per setting and method (paper figure 2)."""
    settings = list(deviations)
    methods = list(dict.fromkeys(m for d in deviations.values() for m in d))
    fig, ax = _pyplot().subplots(figsize=(1.5 + 1.2 * len(settings) * max(1, len(methods)) / 3, 4))
    width = 0.8 / max(1, len(methods))
    for i, method in enumerate(methods):
        xs = [j + i * width for j in range(len(settings))]
        ax.bar(xs, [deviations[s].get(method, float("nan")) for s in settings], width,
               label=METHODS[method].label, color=_color(method))
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xticks([j + width * (len(methods) - 1) / 2 for j in range(len(settings))], settings)
    ax.set_ylabel(f"Task success - target ({target:.2f})")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    _save(fig, Path(path))
    return Path(path)
