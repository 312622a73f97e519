"""The comparison's table and learning curves: every job's result grouped by learner.

Measured per job: after every update, the distance [m] of the *mean* policy (no exploration, the
policy one would deploy) against the exploration episodes used so far, plus the final mean policy
after the whole budget. :func:`summarise` makes the table (``table.json``; :func:`table_markdown`
writes ``table.md``), :func:`plot_curves` draws ``learning_curves.png``: per learner the mean over
seeds and a 95 % confidence band of that mean (Student t), the imitation's distance as a reference.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy.stats import t as student_t

from nac_robot.errors import ConfigError
from nac_robot.storage.json_io import JSON
from nac_robot.swing.plots import save_figure


@dataclass(frozen=True)
class LearnerCurves:
    """All seeds of one learner on a common episode grid."""

    learner: str
    episodes: np.ndarray  # (P,) episodes used when each point was measured
    distance_m: np.ndarray  # (S, P) mean-policy distance per seed [m]
    seeds: tuple[int, ...]
    wall_seconds: np.ndarray  # (S,)
    results: tuple[dict[str, JSON], ...]

    @property
    def mean(self) -> np.ndarray:
        return self.distance_m.mean(axis=0)

    @property
    def ci95(self) -> np.ndarray:
        """Half-width of the 95 % confidence interval of the seed mean, (P,) [m]."""
        s = self.distance_m.shape[0]
        if s < 2:
            return np.zeros(self.distance_m.shape[1])
        t975 = float(student_t.ppf(0.975, s - 1))  # two-sided 95 % Student-t quantile
        return t975 * self.distance_m.std(axis=0, ddof=1) / math.sqrt(s)


def collect_curves(results: Sequence[Mapping[str, JSON]]) -> list[LearnerCurves]:
    """Group job results by learner (in first-seen order) onto each learner's episode grid."""
    by: dict[str, list[Mapping[str, JSON]]] = {}
    for r in results:
        by.setdefault(str(r["learner"]), []).append(r)
    out = []
    for learner, unsorted in by.items():
        rs = sorted(unsorted, key=lambda r: int(r["seed"]))
        grid = np.array(rs[0]["curve_episodes"], dtype=float)
        if any(list(r["curve_episodes"]) != list(rs[0]["curve_episodes"]) for r in rs):
            raise ConfigError(f"{learner}: seeds ran different episode grids")
        out.append(
            LearnerCurves(
                learner=learner,
                episodes=grid,
                distance_m=np.array([r["curve_distance_m"] for r in rs], dtype=float),
                seeds=tuple(int(r["seed"]) for r in rs),
                wall_seconds=np.array([float(r["wall_seconds"]) for r in rs]),
                results=tuple(dict(r) for r in rs),
            )
        )
    return out


def _nanmean(results: Sequence[Mapping[str, JSON]], key: str) -> float | None:
    """Mean of a per-seed figure over the seeds where it exists (None/NaN: no hit)."""
    vals = [float(r[key]) for r in results if r.get(key) is not None]
    vals = [v for v in vals if math.isfinite(v)]
    return float(np.mean(vals)) if vals else None


def _first_reach(x: np.ndarray, y: np.ndarray, level: float) -> float | None:
    idx = np.flatnonzero(y >= level)
    return float(x[idx[0]]) if idx.size else None


def summarise(
    curves: Sequence[LearnerCurves], *, reference_distance_m: float | None = None
) -> dict[str, JSON]:
    """The comparison table (JSON-able): one row per learner, plus the 90 % level used.

    ``best_distance_m`` is the highest mean-policy distance of any learner, seed and update;
    "episodes to 90 %" is where a learner's *seed-mean* curve first reaches 0.9 of it (None:
    never), and ``seeds_reaching_90`` counts the seeds whose own curve does;
    ``episodes_to_2x_imitation`` is where it first reaches twice the imitated swing's distance.
    """
    best = max(float(np.max(c.distance_m)) for c in curves)
    level = 0.9 * best
    # twice the imitated swing's distance (the curves' common first point)
    start = reference_distance_m if reference_distance_m is not None else curves[0].mean[0]
    rows = []
    for c in curves:
        finals = c.distance_m[:, -1]
        rows.append(
            {
                "learner": c.learner,
                "seeds": list(c.seeds),
                "episodes": int(c.episodes[-1]),
                "batch_size": int(c.episodes[1] - c.episodes[0]) if c.episodes.size > 1 else None,
                "episodes_to_90pct": _first_reach(c.episodes, c.mean, level),
                "episodes_to_2x_imitation": _first_reach(c.episodes, c.mean, 2.0 * start),
                "seeds_reaching_90pct": int(
                    sum(_first_reach(c.episodes, row, level) is not None for row in c.distance_m)
                ),
                "initial_distance_m": float(c.distance_m[0, 0]),
                "final_distance_mean_m": float(finals.mean()),
                "final_distance_std_m": float(finals.std(ddof=1)) if finals.size > 1 else 0.0,
                "final_distance_ci95_m": float(c.ci95[-1]),
                "best_mean_policy_distance_m": float(np.max(c.distance_m)),
                "final_hits": int(sum(bool(r.get("final_hit")) for r in c.results)),
                "final_launch_speed_mean_mps": _nanmean(c.results, "final_launch_speed_mps"),
                "final_launch_angle_mean_deg": _nanmean(c.results, "final_launch_angle_deg"),
                "final_bat_speed_mean_mps": _nanmean(c.results, "final_bat_speed_mps"),
                "wall_seconds_per_run_mean": float(c.wall_seconds.mean()),
                "wall_seconds_total": float(c.wall_seconds.sum()),
            }
        )
    return {
        "best_distance_m": best,
        "level_90pct_m": level,
        "reference_distance_m": reference_distance_m,
        "rows": rows,
    }


def table_markdown(table: Mapping[str, JSON]) -> str:
    """``table.md``: the comparison table with its definitions."""

    def fmt(v: float | None, spec: str = ".0f") -> str:
        return "never" if v is None else format(v, spec)

    def launch(r: Mapping[str, JSON]) -> str:
        speed, angle = r.get("final_launch_speed_mean_mps"), r.get("final_launch_angle_mean_deg")
        return "-" if speed is None or angle is None else f"{speed:.1f}, {angle:.1f}"

    lines = [
        f"Best distance of any method's mean policy: **{table['best_distance_m']:.2f} m**; "
        f"90 % of it: {table['level_90pct_m']:.2f} m.",
        "",
        "| learner | episodes to 90 % of best (seed mean) | seeds reaching 90 % | episodes to 2x "
        "imitation (seed mean) | final distance [m] (mean ± std) | best [m] | final launch "
        "[m/s, deg] | wall time per run [s] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in table["rows"]:
        lines.append(
            f"| {r['learner']} | {fmt(r['episodes_to_90pct'])} | "
            f"{r['seeds_reaching_90pct']}/{len(r['seeds'])} | "
            f"{fmt(r['episodes_to_2x_imitation'])} | "
            f"{r['final_distance_mean_m']:.2f} ± {r['final_distance_std_m']:.2f} | "
            f"{r['best_mean_policy_distance_m']:.2f} | {launch(r)} | "
            f"{r['wall_seconds_per_run_mean']:.1f} |"
        )
    ref = table.get("reference_distance_m")
    lines += [
        "",
        "Distances are those of the mean policy (no exploration) after the learner's last update, "
        f"over seeds {table['rows'][0]['seeds']}; {table['rows'][0]['episodes']} exploration "
        "episodes per run (plus one evaluation of the mean policy per update, not counted)."
        + (f" The imitated swing flies {ref:.2f} m." if ref is not None else "")
        + " Wall time per run: one job on one simulation thread, while the sweep ran "
        "one job per core.",
        "",
    ]
    return "\n".join(lines)


def plot_curves(
    path: Path, curves: Sequence[LearnerCurves], reference_distance_m: float | None = None
) -> None:
    """``learning_curves.png``: seed mean and 95 % confidence band per learner."""
    fig = Figure(figsize=(8, 5))
    ax = fig.subplots()
    for i, c in enumerate(curves):
        label = f"{c.learner} ({len(c.seeds)} seeds)"
        ax.plot(c.episodes, c.mean, "-", color=f"C{i}", lw=1.8, label=label)
        ax.fill_between(
            c.episodes, c.mean - c.ci95, c.mean + c.ci95, color=f"C{i}", alpha=0.18, lw=0
        )
    if reference_distance_m is not None:
        ax.axhline(reference_distance_m, ls="--", color="0.4", lw=1, label="imitation")
    ax.set_xlabel("exploration episodes")
    ax.set_ylabel("distance of the mean policy [m]")
    ax.set_title("T-ball swing from the imitated primitive: mean and 95 % CI over seeds")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
