"""Matplotlib figures of a :class:`~robust_impedance.loop.simulation.Run`: the paper's figures
2-10 for its two scenarios, and the same set for any run. PNG files, labelled, with units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robust_impedance.controllers.contact_task import PHASES
from robust_impedance.errors import MissingExtraError
from robust_impedance.loop.simulation import Run
from robust_impedance.studies.narrowing import NarrowingHistory, history_of_run


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise MissingExtraError("matplotlib", "viz") from exc
    return plt


def _axis_names(run: Run) -> list[str]:
    names = list(run.info.task_axes) or [f"x{i}" for i in range(run.e.shape[1])]
    if run.info.controller.parameters.get("task_frame") is not None:  # the surface's turned axes (D24)
        names = [f"{a}'" for a in names]
    return names


def _unit(axis: str) -> str:
    return "rad" if axis.startswith("r") else "m"


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def plot_run(run: Run, outdir: str | Path, prefix: str = "", numbers: dict[str, str] | None = None) -> list[Path]:
    """Write the standard figures of a run into ``outdir``; returns the paths.

    Figures: motion along each motion axis with its reference, tracking errors, interaction
    forces with their references, the switching function with its boundary layer, and the
    joint torques; a contact task's phases, and a narrowed box's intervals (D26), when the run has
    them. ``numbers`` renames them (e.g. to the paper's figure numbers).
    """
    plt = _plt()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    names = _axis_names(run)
    force_axes = list(run.info.force_axes)
    motion_axes = [i for i in range(len(names)) if i not in force_axes]
    t = run.t
    title = run.info.scenario.name if run.info.scenario else "run"
    numbers = numbers or {}
    paths = []

    def fname(key, default):
        return out / f"{prefix}{numbers.get(key, default)}.png"

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for i in motion_axes:
        ax.plot(t, run.x[:, i], label=f"{names[i]}")
        ax.plot(t, run.x_d[:, i], "--", label=f"{names[i]} desired")
    ax.set(xlabel="time [s]", ylabel="position [m] / [rad]", title=f"{title}: motion")
    if motion_axes:  # (a task all on force axes has no motion to label)
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, fname("motion", "motion")))

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for i in motion_axes:
        ax.plot(
            t,
            1e3 * run.e[:, i] if _unit(names[i]) == "m" else run.e[:, i],
            label=f"e_{names[i]} [{'mm' if _unit(names[i]) == 'm' else 'rad'}]",
        )
    ax.set(xlabel="time [s]", ylabel="tracking error [mm] / [rad]", title=f"{title}: tracking error")
    if motion_axes:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, fname("error", "tracking_error")))

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for i in range(len(names)):
        if i in force_axes or np.abs(run.F[:, i]).max() > 1e-9:
            ax.plot(t, run.F[:, i], label=f"F_{names[i]}")
    for i in force_axes:
        ax.plot(t, run.F_d[:, i], "--", label=f"F_{names[i]} desired")
    ax.set(xlabel="time [s]", ylabel="force on the environment [N]", title=f"{title}: interaction force")
    if ax.get_legend_handles_labels()[0]:  # free space: no force drawn, nothing to label
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, fname("force", "interaction_force")))

    fig, ax = plt.subplots(figsize=(6, 3.6))
    layer = np.asarray(run.info.boundary_layer or [], dtype=float)
    for i in range(len(names)):
        (line,) = ax.plot(t, run.s[:, i], label=f"s_{i + 1} ({names[i]})")
        if layer.size and layer[i] > 0:
            ax.axhline(layer[i], color=line.get_color(), ls=":", lw=0.8)
            ax.axhline(-layer[i], color=line.get_color(), ls=":", lw=0.8)
    ax.set(xlabel="time [s]", ylabel="switching function s [m/s]", title=f"{title}: sliding surface (dotted: ±Δ)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, fname("sliding", "sliding_surface")))

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for j in range(run.tau.shape[1]):
        ax.plot(t, run.tau[:, j], label=f"τ_{j + 1}")
    ax.set(xlabel="time [s]", ylabel="joint torque [N m]", title=f"{title}: joint torques")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, fname("torque", "joint_torque")))
    if "phase" in run.series and np.isfinite(run.series["phase"]).any():
        paths.append(contact_figure(run, fname("contact", "contact_task")))
    return paths + _narrowing_figures(run, fname("narrowing", "narrowing"))


def _narrowing_figures(run: Run, path: Path) -> list[Path]:
    """The narrowed box's figure of a run that narrowed it (D26); none for another run."""
    return [narrowing_figure(history_of_run(run), path)] if run.info.extra.get("narrowing") else []


def contact_figure(run: Run, path: str | Path) -> Path:
    """A contact task's force on the normal with its reference (top) and its phase (bottom)
    against time, the first contact marked (docs/derivations.md D20).
    """
    plt = _plt()
    task = run.info.controller.parameters.get("task", {})
    axis = int(task.get("axis", (list(run.info.force_axes) or [0])[0]))
    names = _axis_names(run)
    t = run.t
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 5.0), sharex=True, height_ratios=(3, 1.4))
    top.plot(t, run.F[:, axis], label=f"F_{names[axis]}")
    top.plot(t, run.F_d[:, axis], "--", label=f"F_{names[axis]} desired")
    m = run.metrics()
    if m.get("first_contact") == m.get("first_contact"):  # not NaN
        top.axvline(m["first_contact"], color="0.4", ls=":", lw=0.8)
        predicted = m.get("impact_predicted")
        label = f"impact {m['impact_peak']:.3g} N" + (
            f" (predicted {predicted:.3g} N)" if predicted == predicted and predicted is not None else ""
        )
        pressing = run.F[:, axis].min() if task.get("force", 1) < 0 else run.F[:, axis].max()
        top.annotate(label, (m["first_contact"], pressing), fontsize=8, xytext=(8, 0), textcoords="offset points")
    title = run.info.scenario.name if run.info.scenario else "run"
    top.set(ylabel="force on the surface [N]", title=f"{title}: contact task")
    top.legend(fontsize=8)
    top.grid(alpha=0.3)
    bottom.step(t, run.series["phase"], where="post")
    bottom.set(xlabel="time [s]", ylabel="phase", yticks=range(len(PHASES)))
    bottom.set_yticklabels(PHASES, fontsize=7)
    bottom.grid(alpha=0.3)
    return _save(fig, Path(path))


#: The paper's figure numbers for its two simulations.
PAPER_FIGURES = {
    "elastic": {
        "motion": "fig02_position_y",
        "error": "fig03_error_y",
        "force": "fig04_interaction_force",
        "sliding": "fig05_sliding_surface",
        "torque": "fig06_joint_torque",
    },
    "rigid": {
        "motion": "rigid_position_y",
        "error": "fig07_error_y",
        "force": "fig08_interaction_force",
        "sliding": "fig09_sliding_surface",
        "torque": "fig10_joint_torque",
    },
}


def paper_figures(run: Run, kind: str, outdir: str | Path) -> list[Path]:
    """The paper's figures 2-6 (``kind="elastic"``) or 7-10 (``"rigid"``) from a run."""
    if kind not in PAPER_FIGURES:
        raise ValueError(f"kind must be 'elastic' or 'rigid', got {kind!r}")
    return plot_run(run, outdir, numbers=PAPER_FIGURES[kind])


#: The line style of each plant in a comparison (the controller's colour is the other key).
_PLANT_STYLES = {
    "true": ("-", "true plant (the arm as it is)"),
    "exact": ("--", "exact plant (the controller's model)"),
}


def comparison_figure(runs: dict[str, Run], outdir: str | Path, name: str = "comparison") -> Path:
    """Tracking error and force error of several runs on one figure: a colour per controller,
    a line style per plant (runs named ``"controller/plant"``), the legend beside the axes.
    """
    plt = _plt()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 5.5), sharex=True)
    cycle = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0", "C1", "C2", "C3"])
    colours: dict[str, str] = {}
    for label, run in runs.items():
        ctl, _, plant = label.partition("/")
        colour = colours.setdefault(ctl, cycle[len(colours) % len(cycle)])
        style = _PLANT_STYLES.get(plant, ("-", plant))[0]
        err = np.linalg.norm(run.e[:, [i for i in range(run.e.shape[1]) if _axis_names(run)[i][0] != "r"]], axis=1)
        axes[0].plot(run.t, 1e3 * err, color=colour, linestyle=style, linewidth=1.2)
        fa = list(run.info.force_axes)
        if fa:
            force_error = np.linalg.norm(run.F[:, fa] - run.F_d[:, fa], axis=1)
            axes[1].plot(run.t, force_error, color=colour, linestyle=style, linewidth=1.2)
    axes[0].set(ylabel="|position error| [mm]", title="each controller on the true and the exact plant")
    axes[1].set(xlabel="time [s]", ylabel="|force error| [N]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_yscale("log")
    plants = sorted({label.partition("/")[2] for label in runs}, key=lambda p: p != "true")
    handles = [plt.Line2D([], [], color=c, label=ctl) for ctl, c in colours.items()]
    handles += [plt.Line2D([], [], color="0.3", linestyle=_PLANT_STYLES.get(p, ("-", p))[0],
                           label=_PLANT_STYLES.get(p, ("-", p))[1]) for p in plants]  # fmt: skip
    axes[0].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    return _save(fig, out / f"{name}.png")


def narrowing_figure(
    history: NarrowingHistory, path: str | Path, truth: np.ndarray | None = None, names: list[str] | None = None
) -> Path:
    """The narrowed box's intervals along a run (docs/derivations.md D25), one panel per
    coordinate (``names``: default those that narrowed), the true value dashed when known
    (``truth``, else the history's own), an online run's switches of the gains as vertical lines.
    """
    plt = _plt()
    truth = history.truth if truth is None else truth
    prior_lo, prior_hi = history.lo[0], history.hi[0]
    shown = names or [
        n
        for i, n in enumerate(history.names)
        if history.hi[-1, i] - history.lo[-1, i] < 0.999 * (prior_hi[i] - prior_lo[i])
    ]
    shown = shown or list(history.names[:1])
    fig, axes = plt.subplots(len(shown), 1, figsize=(6, 1.0 + 1.6 * len(shown)), squeeze=False)
    for ax, name in zip(axes[:, 0], shown, strict=True):
        i = history.names.index(name)
        ax.fill_between(history.t, history.lo[:, i], history.hi[:, i], step="post", alpha=0.35, label="narrowed box")
        if truth is not None:
            ax.axhline(float(truth[i]), ls="--", color="k", lw=1, label="the plant's")
        for k, at in enumerate(history.switches):  # an online run's switches of the gains (D26)
            ax.axvline(at, color="C3", lw=0.8, alpha=0.7, label="gains switched" if k == 0 else None)
        width, prior = history.hi[-1, i] - history.lo[-1, i], prior_hi[i] - prior_lo[i]
        if len(history.t) > 2 and width < 0.2 * prior:  # narrowed far: zoom past the prior's first step
            lo, hi = history.lo[1:, i].min(), history.hi[1:, i].max()
            pad = 0.15 * max(hi - lo, 1e-12)
            ax.set_ylim(lo - pad, hi + pad)
            name = f"{name}\n(prior [{prior_lo[i]:.3g}, {prior_hi[i]:.3g}])"
        ax.set(ylabel=name)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set(xlabel="time [s]")
    axes[0, 0].set_title("the box narrowed by what the arm does")
    return _save(fig, Path(path))
