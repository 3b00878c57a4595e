"""The implementation study's figure: every member's accuracy and convergence time against its
delay margin (:func:`analysis.implementation_study.implementation_study`)."""

from __future__ import annotations

from analysis.implementation_study import VARIANTS


def front_figure(study: dict):
    """The figure of the study: steady accuracy and t_s against the total delay margin, every
    member drawn, the front ringed, the goals' thresholds dashed.

    Parameters
    ----------
    study : dict
        :func:`implementation_study`'s result.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    variants = list(VARIANTS)
    colours = plt.get_cmap("tab10")
    for i, m in enumerate(study["members"]):
        x = m["delay_margin_total_s"]
        x = 0.0 if x is None else 1e3 * x
        colour = colours(variants.index(m["variant"]))
        for ax, key in zip(axes, ("steady_accuracy_deg", "settling_time_s")):
            y = m["run"].get(key)
            if y is None:
                continue
            ax.scatter(x, y, color=colour, s=28, label=m["variant"])
            if i in study["front"]:
                ax.scatter(x, y, facecolors="none", edgecolors="k", s=90)
    delay = 2e3 * study["computer"]["delay_s"]
    for ax, key, level, unit in (
        (axes[0], "steady accuracy", study["accuracy_bound_deg"], "deg"),
        (axes[1], "t_s(0.1 deg)", study["T_c_s"], "s"),
    ):
        ax.axvline(delay, ls="--", color="grey")
        ax.axhline(level, ls="--", color="grey")
        ax.set_xlabel("delay margin: largest computer delay that converges [ms] (0: none)")
        ax.set_ylabel(f"{key} [{unit}]")
        ax.set_yscale("log")
    handles, labels = axes[0].get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    axes[1].legend(unique.values(), unique.keys(), fontsize=8, loc="best")
    axes[0].set_title("accuracy (goal: below, right of the dashes)")
    axes[1].set_title("convergence time (ringed: the Pareto front)")
    return fig
