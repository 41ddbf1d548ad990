"""Plots of a Monte Carlo study (matplotlib, Agg backend, PNG files)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from agas_sim_plant.actuators import GAS_BUDGET_INPUTS
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from agas_tools.montecarlo import StudyResult


def _scatter(ax, result, title: str, color: str) -> None:
    miss = result.miss_m
    cep = float(np.median(miss))
    rel = result.landing_en_m - result.target_en_m
    ax.scatter(rel[:, 0], rel[:, 1], s=8, alpha=0.6, color=color, label='landing points')
    circle = plt.Circle((0.0, 0.0), cep, fill=False, color='k', lw=1.5,
                        label=f'CEP {cep:.0f} m')
    ax.add_patch(circle)
    ax.plot(0.0, 0.0, 'r+', ms=14, mew=2, label='target')
    lim = max(float(np.percentile(np.abs(rel), 98)) * 1.1, cep * 1.3, 50.0)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect('equal')
    ax.set_xlabel('east of target [m]')
    ax.set_ylabel('north of target [m]')
    ax.set_title(f'{title}: CEP {cep:.0f} m, mean miss {miss.mean():.0f} m (n={miss.size})')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper right', fontsize=8)


def montecarlo_plots(study: 'StudyResult', out_dir: Path) -> list[Path]:
    """Landing scatter with CEP circles, a 3-D plot of trajectories, inputs histogram."""
    written: list[Path] = []
    panels = [(study.uncontrolled, 'uncontrolled', 'tab:gray')]
    if study.controlled is not None:
        panels.insert(0, (study.controlled, 'controlled (paper)', 'tab:blue'))
    fig, axes = plt.subplots(1, len(panels), figsize=(6.5 * len(panels), 6.2))
    for ax, (result, title, color) in zip(np.atleast_1d(axes), panels):
        _scatter(ax, result, title, color)
    fig.tight_layout()
    path = out_dir / 'landing_scatter.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    base = study.controlled or study.uncontrolled
    if base.tracks:
        fig = plt.figure(figsize=(8, 7))
        ax = fig.add_subplot(projection='3d')
        for i, track in enumerate(base.tracks):
            pos = track['pos_enu_m']
            ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], lw=1, color=f'C{i % 10}')
            ax.scatter(pos[0, 0], pos[0, 1], pos[0, 2], color=f'C{i % 10}', s=12, marker='^')
            plan = track['plan_en_m']
            ax.plot(plan[:, 0], plan[:, 1], track['plan_altitude_m'], lw=0.8, ls='--',
                    color=f'C{i % 10}', alpha=0.6)
        ax.scatter([0.0], [0.0], [0.0], color='r', s=40, marker='x', label='target')
        ax.set_xlabel('east [m]')
        ax.set_ylabel('north [m]')
        ax.set_zlabel('height above target [m]')
        ax.set_title(f'{len(base.tracks)} drops: release points (^), flown paths (solid), '
                     'plans (dashed)\n(cf. paper Fig. 20)', fontsize=10)
        ax.legend(loc='upper left')
        fig.tight_layout()
        path = out_dir / 'trajectories_3d.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    if study.controlled is not None:
        inputs = study.controlled.inputs_used
        fig, ax = plt.subplots(figsize=(7, 4.5))
        bins = np.arange(0, max(int(inputs.max()), 26) + 2) - 0.5
        ax.hist(inputs, bins=bins, color='tab:blue', alpha=0.8)  # type: ignore[arg-type]
        ax.axvline(GAS_BUDGET_INPUTS, color='r', ls='--',
                   label=f'gas budget ({GAS_BUDGET_INPUTS} inputs)')
        ax.axvline(inputs.mean(), color='k', label=f'mean {inputs.mean():.1f}')
        ax.set_xlabel('riser inputs per drop')
        ax.set_ylabel('drops')
        ax.set_title(f'Control inputs per drop (max {int(inputs.max())}, '
                     f'{int((inputs > GAS_BUDGET_INPUTS).sum())} drops over budget)')
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out_dir / 'inputs_histogram.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
