"""The RL results' stages: screen, train, evaluate (``scripts/rl_results.py``).

Each stage is resumable (runs already finished are kept) and writes into one
folder ``out``:

* :func:`screen`: the "best other allocator" per robot (``screen/``,
  ``screen.csv``, ``best_other.json``);
* :func:`train_grid`: the table's runs, :func:`grid_configs` (``runs/``);
* :func:`evaluate_grid`: every run and the classical controller on the thesis
  trajectories, one row per episode (``eval.csv``, read back typed by
  :func:`read_eval`).

The tables are :mod:`allocenvs.agents.rl.results_report`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..tabular import atomic_write_text, markdown_table, read_rows, write_results
from .curves import final_return

__all__ = [
    "EVAL_TYPES",
    "GRID",
    "SCREENED",
    "SCREEN_CANDIDATES",
    "SCREEN_SEED",
    "EvalJob",
    "evaluate_grid",
    "evaluation_jobs",
    "grid_configs",
    "grid_runs",
    "read_eval",
    "rl_rate_kwargs",
    "run_eval_job",
    "screen",
    "train_grid",
]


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


# ------------------------------------------------------------------ stages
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
    atomic_write_text(out / "best_other.json", json.dumps(best, indent=1) + "\n")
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


#: the columns of ``eval.csv`` the tables read, and their types (the others stay text)
EVAL_TYPES: dict[str, type] = {
    "env_id": str,
    "kind": str,
    "rate": str,
    "train_seed": int,  # empty (None) for the classical controller
    "allocator": str,
    "trajectory": str,  # 1, 2, 3 or random
    "control_dt": float,
    "return": float,
    "tracking_rmse": float,
    "vce_mean": float,
    "de_mean": float,
    "saturation_rate": float,
    "diverged": bool,
}


def read_eval(path: str | Path) -> list[dict[str, Any]]:
    """The rows of an ``eval.csv`` that :func:`evaluate_grid` wrote, typed by :data:`EVAL_TYPES`."""
    return read_rows(path, EVAL_TYPES)
