"""The reproduction's figures, like the dissertation's, from the runs' logs.

Per robot, with the thesis preset (the dissertation's experiments):

* ``<robot>_paths_t<k>.png``: every allocator's path against the reference on
  trajectory ``k`` (Figs 4.3-4.7, 4.11-4.13, 4.22-4.24, 4.31-4.32);
* ``<robot>_<allocator>_virtual.png``: the demanded ``nu_d`` against the achieved
  ``B u`` over time, one column per trajectory (Figs 4.14-4.20, 4.25-4.28, 4.33);
* ``<robot>_<allocator>_actuators.png``: each actuator's command against its
  limits (Figs 4.8-4.9, 4.16, 4.26);
* ``<robot>_summary.png``: VCE mean per allocator and trajectory, both presets
  (the README shows these);
* ``CoopManipulators_forces.png``, ``CoopManipulators_growth.png``: the arms'
  forces over time and their peaks against speed (Figs 4.32-4.33,
  :func:`allocenvs.agents.chapter4_experiments.arm_figures`).

Each figure is one task for the executor, so they are drawn in parallel.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["make_figures"]

_TRAJ = (1, 2, 3)


def _label(robot: str, preset: str, allocator: str, traj: Any, scenario: str = "grid") -> str:
    return f"{robot}_{preset}_{allocator}_t{traj}_{scenario}"


def _load(out: Path, label: str) -> dict[str, np.ndarray] | None:
    path = out / "logs" / f"{label}.npz"
    if not path.exists():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _figure(kind: str, out: Path, robot: str, allocators: list[str], extra: Any) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = out / "figures"
    if kind == "paths":
        traj = extra
        fig, ax = plt.subplots(figsize=(6.4, 5.0), dpi=90)
        ref_drawn = False
        for name in allocators:
            log = _load(out, _label(robot, "thesis", name, traj))
            if log is None or "position" not in log:
                continue
            # the arms move the box in the y-z plane; the vehicles are seen from above
            i, j = (1, 2) if robot == "CoopManipulators" else (0, 1)
            pos, ref = log["position"], log["reference"]
            if not ref_drawn:
                style = "ko" if robot == "DiffDrive" else "k--"  # the Roomba's are waypoints
                ax.plot(ref[:, i], ref[:, j], style, lw=1.5, ms=4, label="reference")
                ref_drawn = True
            ax.plot(pos[:, i], pos[:, j], lw=1.0, label=name)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("y (m)" if robot == "CoopManipulators" else "x (m)")
        ax.set_ylabel("z (m)" if robot == "CoopManipulators" else "y (m)")
        ax.set_title(f"{robot}: paths, trajectory {traj} (thesis preset)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        name = f"{robot}_paths_t{traj}.png"
    elif kind in ("virtual", "actuators"):
        allocator = extra
        logs = [_load(out, _label(robot, "thesis", allocator, k)) for k in _TRAJ]
        key = "nu_d" if kind == "virtual" else "u"
        width = next((lg[key].shape[1] for lg in logs if lg is not None and key in lg), 1)
        fig, axes = plt.subplots(width, 3, figsize=(11, 1.7 * width + 1), dpi=80, squeeze=False,
                                 sharex="col")  # fmt: skip
        for col, log in enumerate(logs):
            if log is None or key not in log:
                continue
            t = log["t"]
            for row in range(width):
                ax = axes[row, col]
                if kind == "virtual":
                    ax.plot(t, log["nu_d"][:, row], "k-", lw=0.8, label="demanded nu_d")
                    ax.plot(t, log["nu"][:, row], "r-", lw=0.8, label="achieved B u")
                    lim = np.nanpercentile(np.abs(log["nu"][:, row]), 99.5) * 3 + 1e-9
                    ax.set_ylim(-lim, lim)  # the demand's start may be 100x the rest
                else:
                    ax.plot(t, log["u"][:, row], "b-", lw=0.8, label="command u")
                    ax.plot(t, log["u_min"][:, row], "k:", lw=0.8, label="limits")
                    ax.plot(t, log["u_max"][:, row], "k:", lw=0.8)
                ax.tick_params(labelsize=6)
                if col == 0:
                    ax.set_ylabel(f"{'nu' if kind == 'virtual' else 'u'}{row + 1}", fontsize=7)
            axes[0, col].set_title(f"trajectory {_TRAJ[col]}", fontsize=8)
            axes[-1, col].set_xlabel("t (s)", fontsize=7)
        axes[0, 0].legend(fontsize=6)
        what = "virtual control" if kind == "virtual" else "actuator commands"
        fig.suptitle(f"{robot}, {allocator}: {what} (thesis preset)", fontsize=9)
        name = f"{robot}_{allocator}_{kind}.png"
    else:  # summary
        rows = extra
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), dpi=90, sharey=True)
        for ax, preset in zip(axes, ("thesis", "default"), strict=True):
            width = 0.27
            x = np.arange(len(allocators))
            for i, traj in enumerate(_TRAJ):
                vals = []
                for a in allocators:
                    match = [r for r in rows if r["robot"] == robot and r["preset"] == preset
                             and r["allocator"] == a and str(r["trajectory"]) == str(traj)
                             and r["scenario"] == "grid"]  # fmt: skip
                    vals.append(float(match[0]["vce_mean"]) if match else np.nan)
                ax.bar(x + (i - 1) * width, np.maximum(vals, 1e-16), width, label=f"t{traj}")
            ax.set_yscale("log")
            ax.set_xticks(x, allocators, fontsize=7, rotation=30)
            ax.set_title(f"{robot}, {preset} preset: VCE mean", fontsize=9)
            ax.grid(True, axis="y", alpha=0.3)
        axes[0].legend(fontsize=7)
        name = f"{robot}_summary.png"
    fig.tight_layout()
    fig_dir.mkdir(parents=True, exist_ok=True)
    fig.savefig(fig_dir / name)
    plt.close(fig)
    return name


def _task(args: tuple[str, str, str, list[str], Any]) -> str:
    kind, out, robot, allocators, extra = args
    return _figure(kind, Path(out), robot, allocators, extra)


def make_figures(
    out: Path, rows: Sequence[dict[str, Any]], executor: Any, every: bool = True
) -> list[str]:
    """The figures of the module docstring that the runs in ``rows`` allow; their file names.

    ``every=False`` draws one figure of each kind per robot (quick runs).
    """
    robots: dict[str, list[str]] = {}
    for r in rows:
        if r["scenario"] == "grid" and r["allocator"] not in robots.setdefault(r["robot"], []):
            robots[r["robot"]].append(r["allocator"])
    tasks: list[tuple[str, str, str, list[str], Any]] = []
    for robot, allocators in robots.items():
        trajs = sorted({int(r["trajectory"]) for r in rows if r["robot"] == robot
                        and r["scenario"] == "grid"})  # fmt: skip
        shown = allocators if every else allocators[:1]
        tasks += [
            ("paths", str(out), robot, allocators, k) for k in (trajs if every else trajs[:1])
        ]
        tasks += [(kind, str(out), robot, allocators, a) for a in shown
                  for kind in ("virtual", "actuators")]  # fmt: skip
        tasks.append(("summary", str(out), robot, allocators, [dict(r) for r in rows]))
    names = [name for _, name in executor.map(_task, tasks, desc="figures")]
    from .chapter4_experiments import arm_figures

    return names + arm_figures(out, rows)
