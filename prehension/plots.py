"""Pictures of sessions and results with matplotlib (``prehension plot``, ``report``).

Every function returns a :class:`matplotlib.figure.Figure` drawn on the Agg
backend (no window, no display needed); :func:`figure_bytes` gives it as
PNG or SVG for the command's output plan to write. Nothing is computed here that the
library does not already compute: the phases come from
:func:`tasks.phases.segment_phases`, the posteriors from the recogniser, the
general trajectories from :func:`tasks.generalize.generalize`; the speed
shown is the plain finite difference of the hand trajectory.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")  # before pyplot: files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from datasets.session import Event, Phase, Session  # noqa: E402
from fusion.recognition import Recognition  # noqa: E402

#: The decision threshold drawn on posterior plots (docs/cli.md, 000 eq. 20).
THRESHOLD = 0.7
#: Image formats of ``plot -o``, by suffix.
FORMATS = {".png": "png", ".svg": "svg"}
#: Resolution of PNG files, dots per inch.
DPI = 110

_PHASE_COLORS = {
    "reach": "#4e79a7", "load": "#f28e2b", "lift": "#e15759", "hold": "#76b7b2",
    "transport": "#59a14f", "release": "#edc948", "withdraw": "#b07aa1",
    "manipulation": "#ff9da7", "contact": "#9c755f",
}
_EXTRA_COLORS = ["#bab0ac", "#86bcb6", "#d37295", "#fabfd2", "#8cd17d", "#b6992d"]
_EVENT_MARKERS = {"grasp": "v", "release": "^", "contact": "o", "change": "X"}


def phase_color(name: str) -> str:
    """The colour of an action phase (the same in every figure)."""
    if name not in _PHASE_COLORS:
        _PHASE_COLORS[name] = _EXTRA_COLORS[len(_PHASE_COLORS) % len(_EXTRA_COLORS)]
    return _PHASE_COLORS[name]


def figure_bytes(figure: Figure, kind: str = "png") -> bytes:
    """``figure`` as PNG (or SVG: ``kind="svg"``) bytes; the figure is closed."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format=kind, dpi=DPI, bbox_inches="tight")
    plt.close(figure)
    return buffer.getvalue()


# -- one session ----------------------------------------------------------------------
def _phase_of(t: np.ndarray, phases: Sequence[Phase]) -> list[str]:
    names = ["" for _ in range(len(t))]
    for p in phases:
        for i in np.flatnonzero((t >= p.start) & (t <= p.end)):
            names[i] = p.name
    return names


def draw_trajectory(ax: Any, t: np.ndarray, points: np.ndarray, phases: Sequence[Phase],
                    events: Sequence[Event] = (), *, legend: bool = True) -> None:
    """The trajectory (3D axes for 3D points, else 2D) coloured by phase, events marked."""
    three_d = points.shape[1] == 3
    names = _phase_of(t, phases)
    shown: set[str] = set()
    start = 0
    for i in range(1, len(t) + 1):
        if i < len(t) and names[i] == names[start]:
            continue
        name = names[start]
        segment = points[start:min(i + 1, len(t))]
        label = name if name and name not in shown else None
        shown.add(name)
        color = phase_color(name) if name else "#999999"
        ax.plot(*segment.T, color=color, lw=2.0, label=label)
        start = i
    for e in events:
        if e.position is None:
            continue
        where = np.asarray(e.position, dtype=float)[: points.shape[1]]
        key = f"event {e.name}"
        ax.scatter(*[[v] for v in where], marker=_EVENT_MARKERS.get(e.name, "o"), s=70,
                   color="black", zorder=5, label=e.name if key not in shown else None)
        shown.add(key)
    ax.scatter(*[[v] for v in points[0]], marker="s", s=30, color="#333333", zorder=5,
               label="start" if "start" not in shown else None)
    unit = "m" if three_d else "px"
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    if three_d:
        ax.set_zlabel(f"z ({unit})")
        finite = points[np.isfinite(points).all(axis=1)]
        if len(finite):
            span = np.ptp(finite, axis=0)
            # near true proportions, but no axis squashed to a line
            ax.set_box_aspect(np.maximum(span, span.max() * 0.5))
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))
    else:
        ax.set_aspect("equal", adjustable="datalim")
    if legend:
        ax.legend(loc="upper left", fontsize=7, framealpha=0.8)


def _phase_bands(ax: Any, phases: Sequence[Phase], labels: bool = False) -> None:
    for p in phases:
        ax.axvspan(p.start, p.end, color=phase_color(p.name), alpha=0.18, lw=0)
        if labels:
            ax.text((p.start + p.end) / 2, 1.0, p.name, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=7)


def draw_posterior(ax: Any, recognition: Recognition, *, threshold: float = THRESHOLD) -> None:
    """The fused posterior of every class after each step (a step function), the
    threshold, and the decision."""
    steps = recognition.steps
    classes = list(steps[0].posterior) if steps else []
    ends = np.array([0.0] + [s.t_end for s in steps])
    for k, name in enumerate(classes):
        values = [1.0 / len(classes)] + [s.posterior[name] for s in steps]
        ax.step(ends, values, where="post", lw=2, color=f"C{k}", label=name)
    ax.axhline(threshold, color="black", ls="--", lw=1, label=f"threshold {threshold:g}")
    at = recognition.decided_at_step
    if at:
        t = steps[at - 1].t_end
        ax.axvline(t, color="black", lw=1)
        ax.annotate(f"decided: {recognition.label}\n(step {at}, {t:.2f} s)", (t, threshold),
                    xytext=(6, -28), textcoords="offset points", fontsize=8,
                    bbox={"boxstyle": "round", "fc": "white", "alpha": 0.8})
    else:
        ax.text(0.99, 0.03, f"undecided (best {recognition.label}, "
                f"p {recognition.confidence:.2f})", transform=ax.transAxes, ha="right",
                fontsize=8)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("posterior")
    ax.legend(loc="center right", fontsize=7)


def session_figure(session: Session, t: np.ndarray, points: np.ndarray,
                   phases: Sequence[Phase], events: Sequence[Event] = (),
                   recognition: Recognition | None = None) -> Figure:
    """One session (``prehension plot``): the hand trajectory by phase with its
    events; hand speed, grip force and grip aperture over time with phase bands;
    and, with a recognition, the posterior over time.

    Parameters
    ----------
    session : Session
    t, points : ndarray, shape (n,) and (n, 3) or (n, 2)
        The hand trajectory (:func:`tasks.steps.hand_trajectory`).
    phases, events : from :func:`tasks.phases.segment_phases` (or the truth)
    recognition : Recognition, optional
    """
    aperture = None
    tracker = session.tracker
    if tracker is not None and tracker.has("thumb") and tracker.has("index"):
        aperture = (tracker.t, np.linalg.norm(tracker.position("index")
                                               - tracker.position("thumb"), axis=1))
    force = None
    if session.tactile is not None and session.tactile.samples:
        force = (session.tactile.t, session.tactile.total_force_n)
    rows = [("speed", None)] + ([("force", force)] if force else []) \
        + ([("aperture", aperture)] if aperture else []) \
        + ([("posterior", None)] if recognition is not None else [])
    figure = plt.figure(figsize=(12, max(6.0, 2.2 * len(rows))))
    grid = figure.add_gridspec(len(rows), 2, width_ratios=(1.1, 1.4))
    three_d = points.shape[1] == 3
    ax = figure.add_subplot(grid[:, 0], projection="3d" if three_d else None)
    draw_trajectory(ax, t, points, phases, events)
    ax.set_title(f"{session.name}: hand trajectory by phase", fontsize=10)
    axes = [figure.add_subplot(grid[i, 1]) for i in range(len(rows))]
    for k, (ax_i, (kind, data)) in enumerate(zip(axes, rows, strict=True)):
        if k:
            ax_i.sharex(axes[0])
        _phase_bands(ax_i, phases, labels=k == 0)
        if kind == "speed":
            ok = np.isfinite(points).all(axis=1)
            speed = np.full(len(t), np.nan)
            if ok.sum() > 2:
                speed[ok] = np.linalg.norm(np.gradient(points[ok], t[ok], axis=0), axis=1)
            ax_i.plot(t, speed, color="#333333", lw=1)
            ax_i.set_ylabel("hand speed (m/s)" if three_d else "hand speed (px/s)")
        elif kind == "force" and data is not None:
            ax_i.plot(*data, color="#e15759", lw=1)
            ax_i.set_ylabel("grip force (N)")
        elif kind == "aperture" and data is not None:
            ax_i.plot(data[0], 100 * data[1], color="#59a14f", lw=1)
            ax_i.set_ylabel("aperture (cm)")
        elif kind == "posterior" and recognition is not None:
            draw_posterior(ax_i, recognition)
        for e in events:
            if np.isfinite(e.t):
                ax_i.axvline(e.t, color="black", lw=0.8, ls=":")
    axes[-1].set_xlabel("time (s)")
    figure.tight_layout()
    return figure


# -- evaluation -----------------------------------------------------------------------
def confusion_figure(confusion: Mapping[str, Mapping[str, int]], title: str) -> Figure:
    """The confusion matrix (rows true, columns predicted), counts and row shares."""
    classes = sorted(set(confusion) | {p for row in confusion.values() for p in row})
    counts = np.array([[confusion.get(a, {}).get(b, 0) for b in classes] for a in classes])
    share = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
    figure, ax = plt.subplots(figsize=(4.8, 4.2))
    ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
    for i in range(len(classes)):
        for j in range(len(classes)):
            ax.text(j, i, f"{counts[i, j]}\n{100 * share[i, j]:.0f} %", ha="center",
                    va="center", color="white" if share[i, j] > 0.6 else "black", fontsize=9)
    ax.set_xticks(range(len(classes)), classes, rotation=20)
    ax.set_yticks(range(len(classes)), classes)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=10)
    figure.tight_layout()
    return figure


def early_figure(early: Sequence[tuple[float, float]],
                 baseline: Sequence[tuple[float, float]], baseline_name: str) -> Figure:
    """Accuracy against the fraction of each trial seen, ours and the baseline's."""
    figure, ax = plt.subplots(figsize=(5.5, 3.8))
    for series, name, style in ((early, "Prehension", "-o"), (baseline, baseline_name, "--s")):
        if series:
            x, y = zip(*series, strict=True)
            ax.plot(100 * np.array(x), y, style, label=name, lw=2)
    ax.set_xlabel("part of the trial seen (%)")
    ax.set_ylabel("accuracy")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("early recognition (trials cut at each point)", fontsize=10)
    figure.tight_layout()
    return figure


def per_fold_figure(per_fold: Mapping[str, float], overall: float, what: str) -> Figure:
    """Accuracy of each held-out fold (subject) as bars, the overall as a line."""
    names = list(per_fold)
    figure, ax = plt.subplots(figsize=(max(4.0, 0.8 * len(names) + 2), 3.6))
    bars = ax.bar(names, [per_fold[k] for k in names], color="#4e79a7")
    for bar, name in zip(bars, names, strict=True):
        ax.text(bar.get_x() + bar.get_width() / 2, per_fold[name] + 0.01,
                f"{per_fold[name]:.2f}", ha="center", va="bottom", fontsize=8)
    ax.axhline(overall, color="black", ls="--", lw=1, label=f"all: {overall:.3f}")
    ax.set_ylim(0, 1.1)
    ax.set_ylabel("accuracy")
    ax.set_xlabel(f"held-out {what}")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"accuracy per held-out {what}", fontsize=10)
    figure.tight_layout()
    return figure


def trajectories_figure(examples: Sequence[tuple[str, np.ndarray, np.ndarray, Sequence[Phase],
                                                 Sequence[Event]]]) -> Figure:
    """Example trajectories, each coloured by its phases (one panel each)."""
    n = len(examples)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    figure = plt.figure(figsize=(4.3 * cols, 4.0 * rows))
    for k, (title, t, points, phases, events) in enumerate(examples):
        three_d = points.shape[1] == 3
        ax = figure.add_subplot(rows, cols, k + 1, projection="3d" if three_d else None)
        draw_trajectory(ax, t, points, phases, events, legend=k == 0)
        ax.set_title(title, fontsize=9)
    figure.tight_layout()
    return figure


def posteriors_figure(examples: Sequence[tuple[str, Recognition]]) -> Figure:
    """Example posteriors over time, one panel each."""
    figure, axes = plt.subplots(len(examples), 1, figsize=(7, 2.4 * len(examples)),
                                squeeze=False)
    for ax, (title, recognition) in zip(axes[:, 0], examples, strict=True):
        draw_posterior(ax, recognition)
        ax.set_title(title, fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    figure.tight_layout()
    return figure


def general_figure(general: Mapping[str, np.ndarray],
                   trials: Mapping[str, Sequence[np.ndarray]]) -> Figure:
    """The general trajectory of each class over its trials (003 §4.2-4.4)."""
    dims = next(iter(general.values())).shape[1] if general else 3
    figure = plt.figure(figsize=(5.5 * max(1, len(general)), 4.6))
    for k, (name, points) in enumerate(sorted(general.items())):
        ax = figure.add_subplot(1, max(1, len(general)), k + 1,
                                projection="3d" if dims == 3 else None)
        for trial in trials.get(name, ()):
            ax.plot(*trial.T, color="#bbbbbb", lw=0.6)
        ax.plot(*points.T, color=f"C{k}", lw=3, label=f"general ({len(trials.get(name, ()))} "
                                                       "trials)")
        ax.set_title(f"{name}: general trajectory", fontsize=10)
        ax.legend(fontsize=8, loc="upper left")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    figure.tight_layout()
    return figure
