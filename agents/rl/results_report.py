"""The RL results' tables: ``rl_results.md`` and the learning curves (``scripts/rl_results.py``).

:func:`write_rl_results_report` reads what the stages of
:mod:`allocenvs.agents.rl.pipeline` wrote (the runs' folders and ``eval.csv``) and
writes, per robot, the training table, the tracking RMSE per thesis
trajectory and the allocation's numbers, means over the seeds with
[min, max], the interquartile means with stratified-bootstrap intervals and the
probabilities of improvement (:func:`.stats.interval_tables`), and
``curves_<Robot>.png``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..runs import robot_name
from ..tabular import as_float, atomic_write_text, format_cell, markdown_table
from .curves import final_return, learning_curve, mean_spread, plot_curves, steps_to_reach
from .pipeline import GRID, grid_runs, read_eval
from .stats import interval_tables

__all__ = ["write_rl_results_report"]


def _cell(mean: float, lo: float, hi: float, n: int, digits: int = 3) -> str:
    """``mean [min, max]`` (the mean alone for one value or none spread; "—" for none)."""
    if not math.isfinite(mean):
        return "—"
    if n <= 1 or lo == hi:
        return format_cell(mean, digits)
    return f"{format_cell(mean, digits)} [{format_cell(lo, digits)}, {format_cell(hi, digits)}]"


def write_rl_results_report(
    out: Path,
    envs: Sequence[str] = tuple(GRID),
    seeds: Sequence[int] = (0, 1, 2),
    level: float = 0.9,
    hyperparams: str | Path | None = None,
) -> str:
    """The results in Markdown (``out/rl_results.md``) and the curves (``out/curves_*.png``).

    Per robot: training (final return on the random tasks, steps to reach
    ``level`` of the best configuration's final return, wall time and steps/s),
    the tracking RMSE per thesis trajectory, and the allocation's numbers
    (return, VCE, DE, saturation rate, divergences) over the three trajectories.
    Means over the seeds with [min, max].
    """
    from .envs import task_kwargs

    evals = read_eval(out / "eval.csv")
    runs = grid_runs(out, seeds, envs, hyperparams)
    text = []
    for env in envs:
        mine = [(d, c) for d, c in runs if c["env_id"] == env]
        if not mine:
            continue
        robot = robot_name(env)
        allocs = sorted({c["allocator"] for _, c in mine}, key=lambda a: (a != "raw", a))
        steps = sorted({int(c["result"]["timesteps"]) for _, c in mine})
        seeds = sorted({int(c["seed"]) for _, c in mine})
        rl_kw = {
            k: v
            for k, v in task_kwargs(mine[0][1]["hyperparams"]).items()
            if k not in ("trajectory", "rescale")
        }
        rl_dt = as_float(
            next(
                (r["control_dt"] for r in evals if r["env_id"] == env and r["kind"] == "policy"),
                math.nan,
            )
        )
        ev = [r for r in evals if r["env_id"] == env]
        classical_random = [
            r for r in ev if r["kind"] == "classical" and r["trajectory"] == "random"
        ]
        ref = {}
        if classical_random:
            mean, *_ = mean_spread(r["return"] for r in classical_random)
            name = classical_random[0]["allocator"]
            ref[f"classical, {name} ({len(classical_random)} random tasks)"] = mean
        curves = {a: [learning_curve(d) for d, c in mine if c["allocator"] == a] for a in allocs}
        shown = plot_curves(
            curves,
            out / f"curves_{robot}.png",
            f"{robot}: PPO, IQM over seeds {seeds} (band: bootstrap 95 %)",
            reference=ref,
            band="bootstrap",
        )
        finals = {
            a: mean_spread(final_return(d) for d, c in mine if c["allocator"] == a) for a in allocs
        }
        best = max(v[0] for v in finals.values())
        train_rows = []
        for a in allocs:
            cs = [c for _, c in mine if c["allocator"] == a]
            centres, curve = shown[a]
            reach = steps_to_reach(centres, curve, level * best) if best > 0 else math.nan
            wall = mean_spread(c["result"]["wall_s"] for c in cs)
            sps = mean_spread(c["result"]["steps_per_s"] for c in cs)
            train_rows.append(
                {
                    "allocator": a,
                    "final return (random tasks)": _cell(*finals[a]),
                    f"steps to {level:.0%} of best": "never"
                    if math.isnan(reach)
                    else f"{reach:.3g}",
                    "wall s": _cell(*wall, digits=3),
                    "steps/s": _cell(*sps, digits=3),
                }
            )
        for name, value in ref.items():
            train_rows.append(
                {
                    "allocator": name,
                    "final return (random tasks)": f"{value:.3g}",
                    f"steps to {level:.0%} of best": "—",
                    "wall s": "—",
                    "steps/s": "—",
                }
            )
        text.append(f"### {robot}\n")
        rate = f"control period {rl_dt:g} s" + (
            " (the env's default is finer; the classical controller is scored at both)"
            if rl_kw
            else " (the env's default)"
        )
        text.append(
            f"PPO, {', '.join(f'{s:,}' for s in steps)} env steps per run, seeds "
            f"{', '.join(map(str, seeds))}, {rate}.  Learning curves: "
            f"`curves_{robot}.png`.\n"
        )
        text.append(markdown_table(train_rows, list(train_rows[0])) + "\n")

        # the agents of the tables: PPO per allocator, then the classical controller
        groups: list[tuple[str, str, list[dict[str, Any]]]] = [
            ("PPO", a, [r for r in ev if r["kind"] == "policy" and r["allocator"] == a])
            for a in allocs
        ]
        for tag in ("rl", "native"):
            cl = [
                r
                for r in ev
                if r["kind"] == "classical" and r["rate"] == tag and r["trajectory"] != "random"
            ]
            for a in [x for x in allocs if x in {r["allocator"] for r in cl}]:
                rs = [r for r in cl if r["allocator"] == a]
                groups.append((f"classical @ {as_float(rs[0]['control_dt']):g} s", a, rs))
        track_rows, alloc_rows = [], []
        for agent, a, rs in groups:
            line: dict[str, Any] = {"agent": agent, "allocator": a}
            for t in ("1", "2", "3"):
                sel = [r for r in rs if r["trajectory"] == t]
                div = sum(r["diverged"] is True for r in sel)
                cell = _cell(*mean_spread(r["tracking_rmse"] for r in sel))
                line[f"traj {t}"] = cell + (f" ({div}/{len(sel)} diverged)" if div else "")
            track_rows.append(line)
            sel = [r for r in rs if r["trajectory"] in ("1", "2", "3")]
            div = sum(r["diverged"] is True for r in sel)
            alloc_rows.append(
                {
                    "agent": agent,
                    "allocator": a,
                    "return": _cell(*mean_spread(r["return"] for r in sel)),
                    "VCE mean": _cell(*mean_spread(r["vce_mean"] for r in sel)),
                    "DE mean": _cell(*mean_spread(r["de_mean"] for r in sel)),
                    "saturation rate": _cell(*mean_spread(r["saturation_rate"] for r in sel)),
                    "diverged": f"{div}/{len(sel)}",
                }
            )
        text.append(
            "Tracking RMSE on the thesis trajectories (mean [min, max] over the seeds; "
            "a classical controller is deterministic):\n"
        )
        text.append(markdown_table(track_rows, list(track_rows[0])) + "\n")
        text.append("Return and allocation, over trajectories 1-3 (and the seeds):\n")
        text.append(markdown_table(alloc_rows, list(alloc_rows[0])) + "\n")
        rows, poi_rows = interval_tables(
            ev,
            {a: [final_return(d) for d, c in mine if c["allocator"] == a] for a in allocs},
            curves,
            level,
        )
        text.append(
            "Interquartile mean and stratified-bootstrap 95 % interval over the seeds "
            "(`agents/rl/stats.py`; RMSE resampled within each trajectory; success: "
            "the share of episodes not lost; an interval from fewer than 5 seeds is "
            "wide and under-covers, marked *wide*):\n"
        )
        text.append(markdown_table(rows, list(rows[0])) + "\n")
        if poi_rows:
            text.append(
                "Probability of improvement, P(X > Y) + 0.5 P(X = Y) over seed pairs "
                "averaged over the trajectories (better: higher return, lower RMSE), with "
                "its stratified-bootstrap 95 % interval; *no detectable difference* where "
                "the interval contains 0.5:\n"
            )
            text.append(markdown_table(poi_rows, list(poi_rows[0])) + "\n")
    md = "\n".join(text)
    atomic_write_text(out / "rl_results.md", md)
    return md
