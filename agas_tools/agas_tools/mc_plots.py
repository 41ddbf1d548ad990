"""Plots of a Monte Carlo study (matplotlib ``Figure`` objects drawn by Agg, PNG files).

No pyplot: a figure is a :class:`matplotlib.figure.Figure` saved through the Agg canvas,
so neither pyplot's state nor its backend machinery is imported. The margins are set in
inches from the widest tick label an axis can have (:func:`_label_room_in`) rather than by
``tight_layout``, which lays out every label once more before the figure is drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from agas_sim_plant.actuators import GAS_BUDGET_INPUTS
from matplotlib.figure import Figure
from matplotlib.patches import Circle
import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from agas_tools.montecarlo import StudyResult
    from matplotlib.axes import Axes

DPI = 110

_CHAR_IN = 0.09
"""Width of one tick-label character at the default 10 pt font, inches (measured with the
Agg renderer at 110 dpi: '00000' is 0.45 in, the minus sign 0.12 in)."""


def _label_room_in(largest: float, negative: bool) -> float:
    """Inches left of an axis for its label and tick labels up to ``largest`` in size."""
    chars = len(f'{int(largest):d}') + (1 if negative else 0)
    return 0.48 + _CHAR_IN * chars


def _scatter_limit_m(result) -> float:
    """Half-width of a scatter panel, m: 98 % of the points and the CEP circle inside."""
    rel = result.landing_en_m - result.target_en_m
    return max(float(np.percentile(np.abs(rel), 98)) * 1.1, float(np.median(result.miss_m)) * 1.3,
               50.0)


def _scatter(ax: Axes, result, title: str, color: str) -> None:
    miss = result.miss_m
    cep = float(np.median(miss))
    rel = result.landing_en_m - result.target_en_m
    ax.scatter(rel[:, 0], rel[:, 1], s=8, alpha=0.6, color=color, label='landing points')
    ax.add_patch(Circle((0.0, 0.0), cep, fill=False, color='k', lw=1.5,
                        label=f'CEP {cep:.0f} m'))
    ax.plot(0.0, 0.0, 'r+', ms=14, mew=2, label='target')
    lim = _scatter_limit_m(result)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect('equal')
    ax.set_xlabel('east of target [m]')
    ax.set_ylabel('north of target [m]')
    ax.set_title(f'{title}: CEP {cep:.0f} m, mean miss {miss.mean():.0f} m (n={miss.size})')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper right', fontsize=8)


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def landing_scatter(study: 'StudyResult', out_dir: Path) -> Path:
    """Landing points of each run (controlled if flown, uncontrolled) with their CEP circle."""
    panels = [(study.uncontrolled, 'uncontrolled', 'tab:gray')]
    if study.controlled is not None:
        panels.insert(0, (study.controlled, 'controlled (paper)', 'tab:blue'))
    width_in, height_in = 6.5 * len(panels), 6.2
    fig = Figure(figsize=(width_in, height_in))
    room_in = max(_label_room_in(_scatter_limit_m(result), True) for result, _, _ in panels)
    panel_in = (width_in - room_in * len(panels) - 0.15) / len(panels)
    fig.subplots_adjust(left=room_in / width_in, right=1 - 0.15 / width_in,
                        bottom=0.5 / height_in, top=1 - 0.27 / height_in,
                        wspace=room_in / panel_in)
    for ax, (result, title, color) in zip(fig.subplots(1, len(panels), squeeze=False)[0],
                                          panels):
        _scatter(ax, result, title, color)
    return _save(fig, out_dir / 'landing_scatter.png')


def trajectories_3d(study: 'StudyResult', out_dir: Path) -> Path | None:
    """Flown paths and plans of the recorded drops in 3-D (None: no drop recorded)."""
    base = study.controlled or study.uncontrolled
    if not base.tracks:
        return None
    fig = Figure(figsize=(8, 7))
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.925)
    ax = fig.add_subplot(projection='3d')
    colors = [f'C{i % 10}' for i in range(len(base.tracks))]
    for track, color in zip(base.tracks, colors):
        pos = track['pos_enu_m']
        ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], lw=1, color=color)
        plan = track['plan_en_m']
        ax.plot(plan[:, 0], plan[:, 1], track['plan_altitude_m'], lw=0.8, ls='--',
                color=color, alpha=0.6)
    release = np.array([track['pos_enu_m'][0] for track in base.tracks])
    ax.scatter(release[:, 0], release[:, 1], release[:, 2], color=colors, s=12,
               marker='^', depthshade=False)  # one collection, each in its track's color
    ax.scatter([0.0], [0.0], [0.0], color='r', s=40, marker='x', label='target')
    ax.set_xlabel('east [m]')
    ax.set_ylabel('north [m]')
    ax.set_zlabel('height above target [m]')
    ax.set_title(f'{len(base.tracks)} drops: release points (^), flown paths (solid), '
                 'plans (dashed)\n(cf. paper Fig. 20)', fontsize=10)
    ax.legend(loc='upper left')
    return _save(fig, out_dir / 'trajectories_3d.png')


def inputs_histogram(study: 'StudyResult', out_dir: Path) -> Path | None:
    """Riser inputs per controlled drop against the gas budget (None: no controlled run)."""
    if study.controlled is None:
        return None
    inputs = study.controlled.inputs_used
    fig = Figure(figsize=(7, 4.5))
    ax = fig.add_subplot()
    bins = np.arange(0, max(int(inputs.max()), 26) + 2) - 0.5
    ax.hist(inputs, bins=bins, color='tab:blue', alpha=0.8)  # type: ignore[arg-type]
    tallest = float(np.bincount(inputs.astype(int)).max())
    fig.subplots_adjust(left=(_label_room_in(1.05 * tallest, False) - 0.05) / 7,
                        right=1 - 0.15 / 7, bottom=0.585 / 4.5, top=1 - 0.365 / 4.5)
    ax.axvline(GAS_BUDGET_INPUTS, color='r', ls='--',
               label=f'gas budget ({GAS_BUDGET_INPUTS} inputs)')
    ax.axvline(inputs.mean(), color='k', label=f'mean {inputs.mean():.1f}')
    ax.set_xlabel('riser inputs per drop')
    ax.set_ylabel('drops')
    ax.set_title(f'Control inputs per drop (max {int(inputs.max())}, '
                 f'{int((inputs > GAS_BUDGET_INPUTS).sum())} drops over budget)')
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, out_dir / 'inputs_histogram.png')


FIGURES = (landing_scatter, trajectories_3d, inputs_histogram)
"""The study's figures, in the order their files are listed."""


def montecarlo_plots(study: 'StudyResult', out_dir: Path) -> list[Path]:
    """Landing scatter with CEP circles, a 3-D plot of trajectories, inputs histogram."""
    return [path for figure in FIGURES if (path := figure(study, out_dir)) is not None]
