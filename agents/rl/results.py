"""The RL results: learning curves, evaluation grids and their tables (``scripts/rl_results.py``).

Everything here reads what :func:`~agents.rl.training.train` wrote (the
Monitor files, ``config.yaml``) and what :func:`~agents.rl.evaluation.evaluate`
returns; nothing is estimated that was not measured.

* :func:`learning_curve`: episode returns of a run against the env steps at
  which they ended (``DummyVecEnv`` steps its envs in lockstep, so an episode
  that ends at env ``i``'s local step ``s`` ended at global step ``s n_envs``);
* :func:`binned_curve`: the curve averaged in bins of env steps;
* :func:`steps_to_reach`: sample efficiency, the first step at which the
  binned curve reaches a return;
* :func:`aggregate`: mean and spread over seeds of the evaluation rows.
"""

from __future__ import annotations

import csv
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "EvalJob",
    "aggregate",
    "binned_curve",
    "learning_curve",
    "mean_spread",
    "run_eval_job",
    "steps_to_reach",
]


def learning_curve(run_dir: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(steps, returns)`` of every training episode of a run, sorted by ``steps``."""
    folder = Path(run_dir) / "monitor"
    files = sorted(folder.glob("*.monitor.csv"))
    if not files:
        raise FileNotFoundError(f"no Monitor files in {folder}")
    steps: list[float] = []
    returns: list[float] = []
    n_envs = len(files)
    for file in files:
        with open(file) as fh:
            fh.readline()  # SB3's JSON header
            local = 0
            for row in csv.DictReader(fh):
                local += int(row["l"])
                steps.append(local * n_envs)
                returns.append(float(row["r"]))
    order = np.argsort(steps, kind="stable")
    return np.asarray(steps, dtype=np.float64)[order], np.asarray(returns)[order]


def binned_curve(
    steps: NDArray[np.float64], returns: NDArray[np.float64], edges: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Mean return of the episodes ending in each bin ``[edges[k], edges[k+1])`` (NaN if none)."""
    out = np.full(len(edges) - 1, np.nan)
    idx = np.searchsorted(edges, steps, side="right") - 1
    for k in range(len(out)):
        sel = idx == k
        if sel.any():
            out[k] = float(returns[sel].mean())
    return out


def steps_to_reach(centres: NDArray[np.float64], curve: NDArray[np.float64], level: float) -> float:
    """The first bin centre at which ``curve`` is at least ``level`` (NaN if never)."""
    hit = np.flatnonzero(np.nan_to_num(curve, nan=-np.inf) >= level)
    return float(centres[hit[0]]) if hit.size else math.nan


def mean_spread(values: Iterable[float]) -> tuple[float, float, float, int]:
    """``(mean, min, max, n)`` of the finite values (NaNs if none)."""
    v = np.array([float(x) for x in values], dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan, 0
    return float(v.mean()), float(v.min()), float(v.max()), int(v.size)


def aggregate(
    rows: Sequence[Mapping[str, Any]], keys: Sequence[str], by: Sequence[str]
) -> list[dict[str, Any]]:
    """Per group of ``by``: ``n`` and, per key, ``<key>``, ``<key>_min``, ``<key>_max``.

    ``diverged`` is counted (``diverged`` = how many rows diverged).
    """
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in by), []).append(r)
    out = []
    for group, rs in groups.items():
        line: dict[str, Any] = dict(zip(by, group, strict=True))
        line["n"] = len(rs)
        for key in keys:
            if key == "diverged":
                line[key] = sum(str(r[key]) in ("True", "true", "1") for r in rs)
                continue
            mean, lo, hi, _ = mean_spread(r[key] for r in rs)
            line[key], line[f"{key}_min"], line[f"{key}_max"] = mean, lo, hi
        out.append(line)
    return out


@dataclass(frozen=True)
class EvalJob:
    """One evaluation for the executor: an agent (``"classical"`` or a model path) on a task."""

    agent: str
    env_id: str
    allocator: str
    trajectory: int | str
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    episodes: int = 1
    seed: int = 0
    label: str = ""


def run_eval_job(job: EvalJob) -> list[dict[str, Any]]:
    """Run ``job`` (top level, so the executor's processes can import it)."""
    import torch

    from .evaluation import PolicyAgent, Task, evaluate, load_agent

    torch.set_num_threads(1)
    agent = load_agent(job.agent)
    kwargs = dict(job.env_kwargs)
    if isinstance(agent, PolicyAgent):
        kwargs = {**agent.default_task().env_kwargs, **kwargs}
    rows = evaluate(
        agent,
        Task(job.env_id, job.allocator, job.trajectory, kwargs),
        episodes=job.episodes,
        seed=job.seed,
    )
    for r in rows:
        r["label"] = job.label
    return rows


# ------------------------------------------------------------- the grid
#: the vehicles of the results and their allocators beside ``raw``: the dissertation's
#: baseline (``none``), ``wls``, and the arms' own ``sla``; ``best other`` is screened
GRID: dict[str, tuple[str, ...]] = {
    "DiffDrive-Alloc-v0": ("raw", "none", "wls"),
    "ROV-Alloc-v0": ("raw", "none", "wls"),
    "Quadrotor-Alloc-v0": ("raw", "none", "wls"),
    "CoopManipulators-Alloc-v0": ("raw", "none", "wls", "sla"),
}
#: candidates for "the best other allocator": the other methods of the dissertation
#: (pdip and osqp solve wls's problem; cgi and linf cost 3-10x more per step; sequential
#: without priorities, which no preset gives it, is pinv-then-clip to the last bit: its
#: runs were the `none` runs again)
SCREEN_CANDIDATES: tuple[str, ...] = ("dca", "simplex")
#: the robots screened (the arms' fourth allocator is their own, sla)
SCREENED: tuple[str, ...] = ("DiffDrive-Alloc-v0", "ROV-Alloc-v0", "Quadrotor-Alloc-v0")
#: the seed of the screening runs (not one of the table's seeds)
SCREEN_SEED = 100


def final_return(run_dir: str | Path, fraction: float = 0.2) -> float:
    """Mean training return over the last ``fraction`` of the run's env steps."""
    steps, returns = learning_curve(run_dir)
    if steps.size == 0:
        return math.nan
    sel = steps >= (1.0 - fraction) * steps.max()
    return float(returns[sel].mean())


def plot_curves(
    curves: Mapping[str, Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]]],
    path: Path,
    title: str,
    bins: int = 40,
    reference: Mapping[str, float] | None = None,
) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Learning curves, one line per config (mean over seeds) with the min-max band.

    Returns, per config, ``(bin centres, mean curve)`` (what the plot shows).
    ``reference``: horizontal lines (e.g. the classical controller's return on
    the same random tasks).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # runs too short to finish an episode have no points (then an empty axis, not an error)
    top = max((float(s.max()) for runs in curves.values() for s, _ in runs if s.size), default=1.0)
    edges = np.linspace(0.0, top, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=100)
    out = {}
    for name, runs in curves.items():
        per_seed = np.array([binned_curve(s, r, edges) for s, r in runs])
        with warnings.catch_warnings():  # bins no seed reaches are NaN, as they should be
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(per_seed, axis=0) if len(runs) > 1 else per_seed[0]
            lo, hi = np.nanmin(per_seed, axis=0), np.nanmax(per_seed, axis=0)
        (line,) = ax.plot(centres, mean, label=f"{name} ({len(runs)} seeds)")
        if len(runs) > 1:
            ax.fill_between(centres, lo, hi, color=line.get_color(), alpha=0.2)
        out[name] = (centres, mean)
    for name, value in (reference or {}).items():
        ax.axhline(value, color="k", linestyle="--", linewidth=1, label=name)
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return (random tasks)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return out


# ------------------------------------------------------------------ stages
def _robot(env_id: str) -> str:
    return env_id.split("-Alloc-")[0]


def _entry_steps(env_id: str, hyperparams: str | Path | None = None) -> int:
    from .config import load_hyperparams

    return int(float(load_hyperparams("ppo", env_id, hyperparams)["n_timesteps"]))


def _done(run_dir: Path) -> bool:
    import yaml

    cfg = run_dir / "config.yaml"
    if not (cfg.is_file() and (run_dir / "model.zip").is_file()):
        return False
    return "result" in (yaml.safe_load(cfg.read_text()) or {})


def screen(
    out: Path,
    fraction: float = 0.5,
    workers: int = 1,
    ray: str | None = None,
    envs: Sequence[str] = SCREENED,
    hyperparams: str | Path | None = None,
) -> dict[str, str]:
    """Train each candidate once (seed :data:`SCREEN_SEED`, ``fraction`` of the budget); the
    best per robot by its final training return (random tasks, never the thesis tasks).

    Writes ``out/screen/`` (the runs), ``out/screen.csv`` and ``out/best_other.json``.
    ``hyperparams``: another PPO file than the shipped one (as everywhere below).
    """
    import json

    from ..tabular import markdown_table, write_results
    from .config import RunConfig
    from .training import train_sweep

    configs = [
        RunConfig(
            env,
            cand,
            "ppo",
            SCREEN_SEED,
            n_timesteps=max(1, int(fraction * _entry_steps(env, hyperparams))),
            hyperparams_file=str(hyperparams or ""),
        )
        for env in envs
        for cand in SCREEN_CANDIDATES
    ]
    todo = [c for c in configs if not _done(out / "screen" / c.label)]
    if todo:
        train_sweep(todo, out / "screen", workers=workers, ray=ray, progress_bar=False)
    rows, best = [], {}
    for env in envs:
        scores = {}
        for c in (c for c in configs if c.env_id == env):
            scores[c.allocator] = final_return(out / "screen" / c.label)
            rows.append(
                {
                    "env_id": env,
                    "allocator": c.allocator,
                    "seed": c.seed,
                    "timesteps": c.n_timesteps,
                    "final_return": scores[c.allocator],
                }
            )
        best[env] = max(scores, key=lambda k: scores[k])
    write_results(rows, markdown_table(rows, list(rows[0])), out / "screen")
    (out / "best_other.json").write_text(json.dumps(best, indent=1) + "\n")
    return best


def grid_configs(
    out: Path,
    seeds: Sequence[int],
    envs: Sequence[str],
    hyperparams: str | Path | None = None,
) -> list[Any]:
    """The table's runs: per robot its :data:`GRID` allocators plus the screened one."""
    import json

    from .config import RunConfig

    best_file = out / "best_other.json"
    best = json.loads(best_file.read_text()) if best_file.is_file() else {}
    configs = []
    for env in envs:
        allocs = list(GRID[env])
        if env in SCREENED:
            if env not in best:
                raise FileNotFoundError(
                    f"{best_file} has no best other allocator for {env}: run the screen first"
                )
            allocs.append(best[env])
        configs += [
            RunConfig(env, a, "ppo", s, hyperparams_file=str(hyperparams or ""))
            for a in allocs
            for s in seeds
        ]
    # the longest runs first, so that the last ones running in parallel are short
    return sorted(configs, key=lambda c: -c.timesteps)


def train_grid(
    out: Path,
    seeds: Sequence[int] = (0, 1, 2),
    envs: Sequence[str] = tuple(GRID),
    workers: int = 1,
    ray: str | None = None,
    hyperparams: str | Path | None = None,
) -> None:
    """Train :func:`grid_configs` into ``out/runs/`` (runs already finished are kept)."""
    from .training import train_sweep

    configs = grid_configs(out, seeds, envs, hyperparams)
    todo = [c for c in configs if not _done(out / "runs" / c.label)]
    if todo:
        train_sweep(todo, out / "runs", workers=workers, ray=ray, progress_bar=False)


def rl_rate_kwargs(env_id: str, hyperparams: str | Path | None = None) -> dict[str, Any]:
    """The robot arguments of the RL task (its control period), without the task."""
    from .config import load_hyperparams
    from .envs import task_kwargs

    kw = task_kwargs(load_hyperparams("ppo", env_id, hyperparams))
    for key in ("trajectory", "rescale"):
        kw.pop(key, None)
    return kw


def grid_runs(
    out: Path,
    seeds: Sequence[int],
    envs: Sequence[str],
    hyperparams: str | Path | None = None,
) -> list[tuple[Path, dict[str, Any]]]:
    """``(folder, saved config)`` of every run of :func:`grid_configs`; an error if one is
    missing (other folders under ``out/runs``, e.g. of an earlier grid, are not read)."""
    import yaml

    found = []
    for config in grid_configs(out, seeds, envs, hyperparams):
        folder = out / "runs" / config.label
        if not _done(folder):
            raise FileNotFoundError(f"{folder} is not a finished run: run the train stage")
        found.append((folder, yaml.safe_load((folder / "config.yaml").read_text())))
    return found


def evaluation_jobs(
    out: Path,
    envs: Sequence[str],
    seeds: Sequence[int] = (0, 1, 2),
    random_episodes: int = 10,
    hyperparams: str | Path | None = None,
) -> list[EvalJob]:
    """Every run of the grid on trajectories 1-3; the classical controller through each of
    the runs' allocators on 1-3 at the RL task's control period and at the robot's own,
    and on ``random_episodes`` random tasks at the RL period (the curves' reference)."""
    from allocenvs.envs import RECOMMENDED_ALLOCATORS

    jobs: list[EvalJob] = []
    allocs: dict[str, set[str]] = {e: set() for e in envs}
    for folder, cfg in grid_runs(out, seeds, envs, hyperparams):
        allocs[cfg["env_id"]].add(cfg["allocator"])
        for traj in (1, 2, 3):
            jobs.append(
                EvalJob(
                    str(folder / "model.zip"),
                    cfg["env_id"],
                    cfg["allocator"],
                    traj,
                    label=f"policy,{cfg['seed']}",
                )
            )
    for env in envs:
        rl_kw = tuple(sorted(rl_rate_kwargs(env, hyperparams).items()))
        for alloc in sorted(allocs[env] - {"raw"}):
            for traj in (1, 2, 3):
                jobs.append(EvalJob("classical", env, alloc, traj, rl_kw, label="classical,rl"))
                if rl_kw:
                    jobs.append(EvalJob("classical", env, alloc, traj, label="classical,native"))
        jobs.append(
            EvalJob(
                "classical",
                env,
                RECOMMENDED_ALLOCATORS[env],
                "random",
                rl_kw,
                episodes=random_episodes,
                seed=1000,
                label="classical,rl",
            )
        )
    return jobs


def evaluate_grid(
    out: Path,
    envs: Sequence[str] = tuple(GRID),
    workers: int = 1,
    ray: str | None = None,
    seeds: Sequence[int] = (0, 1, 2),
    random_episodes: int = 10,
    hyperparams: str | Path | None = None,
) -> list[dict[str, Any]]:
    """Run :func:`evaluation_jobs`; write ``out/eval.csv`` (one row per episode)."""
    from ..executor import make_executor
    from ..tabular import markdown_table, write_results

    jobs = evaluation_jobs(out, envs, seeds, random_episodes, hyperparams)
    executor = make_executor(workers, ray)
    rows: list[dict[str, Any]] = []
    try:
        for _, result in executor.map(run_eval_job, jobs, desc="evaluations"):
            rows.extend(result)
    finally:
        executor.close()
    for r in rows:
        kind, _, tag = str(r.pop("label")).partition(",")
        r["kind"] = kind
        r["train_seed"] = int(tag) if kind == "policy" else ""
        r["rate"] = "rl" if kind == "policy" else tag
    rows.sort(
        key=lambda r: (
            r["env_id"],
            r["kind"],
            r["rate"],
            str(r["allocator"]),
            str(r["trajectory"]),
            str(r["train_seed"]),
        )
    )
    write_results(rows, markdown_table(rows, list(rows[0])), out / "eval")
    return rows


def _read_csv(path: Path) -> list[dict[str, Any]]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _cell(mean: float, lo: float, hi: float, n: int, digits: int = 3) -> str:
    from ..tabular import format_cell

    if not math.isfinite(mean):
        return "—"
    if n <= 1 or lo == hi:
        return format_cell(mean, digits)
    return f"{format_cell(mean, digits)} [{format_cell(lo, digits)}, {format_cell(hi, digits)}]"


def _f(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def report(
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
    from ..tabular import markdown_table
    from .envs import task_kwargs

    evals = _read_csv(out / "eval.csv")
    runs = grid_runs(out, seeds, envs, hyperparams)
    text = []
    for env in envs:
        mine = [(d, c) for d, c in runs if c["env_id"] == env]
        if not mine:
            continue
        robot = _robot(env)
        allocs = sorted({c["allocator"] for _, c in mine}, key=lambda a: (a != "raw", a))
        steps = sorted({int(c["result"]["timesteps"]) for _, c in mine})
        seeds = sorted({int(c["seed"]) for _, c in mine})
        rl_kw = {
            k: v
            for k, v in task_kwargs(mine[0][1]["hyperparams"]).items()
            if k not in ("trajectory", "rescale")
        }
        rl_dt = _f(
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
            mean, *_ = mean_spread(_f(r["return"]) for r in classical_random)
            name = classical_random[0]["allocator"]
            ref[f"classical, {name} ({len(classical_random)} random tasks)"] = mean
        curves = {a: [learning_curve(d) for d, c in mine if c["allocator"] == a] for a in allocs}
        shown = plot_curves(
            curves,
            out / f"curves_{robot}.png",
            f"{robot}: PPO, mean over seeds {seeds} (band: min-max)",
            reference=ref,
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
                groups.append((f"classical @ {_f(rs[0]['control_dt']):g} s", a, rs))
        track_rows, alloc_rows = [], []
        for agent, a, rs in groups:
            line: dict[str, Any] = {"agent": agent, "allocator": a}
            for t in ("1", "2", "3"):
                sel = [r for r in rs if r["trajectory"] == t]
                div = sum(r["diverged"] == "True" for r in sel)
                cell = _cell(*mean_spread(_f(r["tracking_rmse"]) for r in sel))
                line[f"traj {t}"] = cell + (f" ({div}/{len(sel)} diverged)" if div else "")
            track_rows.append(line)
            sel = [r for r in rs if r["trajectory"] in ("1", "2", "3")]
            div = sum(r["diverged"] == "True" for r in sel)
            alloc_rows.append(
                {
                    "agent": agent,
                    "allocator": a,
                    "return": _cell(*mean_spread(_f(r["return"]) for r in sel)),
                    "VCE mean": _cell(*mean_spread(_f(r["vce_mean"]) for r in sel)),
                    "DE mean": _cell(*mean_spread(_f(r["de_mean"]) for r in sel)),
                    "saturation rate": _cell(*mean_spread(_f(r["saturation_rate"]) for r in sel)),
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
    md = "\n".join(text)
    (out / "rl_results.md").write_text(md)
    return md


def speed(
    envs: Sequence[str] = tuple(GRID),
    steps: int = 16384,
    hyperparams: str | Path | None = None,
) -> list[dict[str, Any]]:
    """Training steps/s of SB3's default PPO against the shipped CPU settings, same envs.

    Both on the shipped RL task of each robot (8 envs, VecNormalize, one torch
    thread), through its recommended allocator, for ``steps`` env steps (SB3's
    defaults: 2048 steps per env and rollout, minibatches of 64, 10 epochs: one
    rollout of 8 x 2048).  The ratio is what the CPU settings buy.
    """
    import time

    import torch
    from stable_baselines3 import PPO

    from allocenvs.envs import RECOMMENDED_ALLOCATORS

    from .config import RunConfig, load_hyperparams
    from .training import build_model, make_vec_env

    torch.set_num_threads(1)
    rows = []
    for env in envs:
        hp = load_hyperparams("ppo", env, hyperparams)
        alloc = RECOMMENDED_ALLOCATORS[env]
        line: dict[str, Any] = {"env_id": env, "allocator": alloc}
        for name in ("SB3 defaults", "shipped"):
            venv = make_vec_env(env, alloc, hp, seed=0)
            if name == "shipped":
                model = build_model(RunConfig(env, alloc, hyperparams=hp), venv, None)
            else:
                model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0)
            t0 = time.perf_counter()
            model.learn(steps)
            line[f"{name} steps/s"] = round(model.num_timesteps / (time.perf_counter() - t0))
            venv.close()
        line["ratio"] = round(line["shipped steps/s"] / line["SB3 defaults steps/s"], 2)
        rows.append(line)
    return rows
