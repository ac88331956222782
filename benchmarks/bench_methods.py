"""Method comparison: the default recogniser, the papers' method and single-factor variants.

Every row is one :func:`prehension.evaluation.evaluate` with leave-one-subject-out
folds (``folds="subject"``); it reports accuracy, Brier score, early accuracy
after 20/40/60/80 % of each test trial and the 1-NN Euclidean baseline of the
same folds. Each variant changes one factor of the default
(:class:`fusion.recogniser.RecogniserConfig`, :class:`tasks.steps.StepConfig`).

Data:

* REAL - the FasTrak dataset (``/work/shared/data/hand-polhemus-dataset``):
  ``pick_and_place/`` labelled ``task=pick-and-place``, ``placements_removals/``
  labelled ``task=place-or-remove``. It has no contact events, so the phase
  layout falls back to kinematic phases; steps compare ``time`` and ``slices``.
* SIMULATED - ``simulate_dataset(8, 3, seed=11)``, targets ``task`` and ``grasp``;
  steps compare ``phases``, ``time`` and ``slices``.

Run: ``.venv/bin/python -m benchmarks.bench_methods [real | simulated]``
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from datasets.errors import DatasetError
from datasets.loader import load_sessions
from datasets.session import Session
from datasets.synthetic import simulate_dataset
from fusion.errors import FusionError
from fusion.recogniser import RecogniserConfig
from prehension.evaluation import evaluate
from tasks.errors import TaskError
from tasks.steps import StepConfig

#: The real dataset, relative to the repository's parent folder.
DATASET = Path(__file__).resolve().parents[2] / "shared" / "data" / "hand-polhemus-dataset"
#: Early fractions reported (1.0 is the accuracy column).
EARLY = (0.2, 0.4, 0.6, 0.8)


@dataclass(frozen=True)
class Variant:
    """One row: a name and what :func:`prehension.evaluation.evaluate` is given."""

    name: str
    method: str = "default"
    steps: StepConfig | None = None
    recogniser: RecogniserConfig | None = None


def variants(step_layouts: Sequence[str]) -> list[Variant]:
    """The default, the paper, and each single-factor change of the default."""
    base_r, base_s = RecogniserConfig(), StepConfig()
    rows = [Variant("default", steps=base_s, recogniser=base_r),
            Variant("paper (method=paper)", method="paper")]
    rows += [Variant(f"update={u}", steps=base_s, recogniser=replace(base_r, update=u))
             for u in ("dominant", "counts") if u != base_r.update]
    rows += [Variant(f"rescale={r}", steps=replace(base_s, rescale=r), recogniser=base_r)
             for r in ("per-axis", "uniform") if r != base_s.rescale]
    rows += [Variant(f"steps={s}", steps=replace(base_s, steps=s), recogniser=base_r)
             for s in step_layouts if s != base_s.steps]
    rows.append(Variant(f"kernel={not base_r.kernel}", steps=base_s,
                        recogniser=replace(base_r, kernel=not base_r.kernel)))
    rows += [Variant(f"fusion={f}", steps=base_s, recogniser=replace(base_r, fusion=f))
             for f in ("joint", "entropy") if f != base_r.fusion]
    rows.append(Variant(f"calibrate={not base_r.calibrate}", steps=base_s,
                        recogniser=replace(base_r, calibrate=not base_r.calibrate)))
    rows.append(Variant(f"select_models={not base_r.select_models}", steps=base_s,
                        recogniser=replace(base_r, select_models=not base_r.select_models)))
    return rows


def real_sessions(root: Path = DATASET) -> list[Session]:
    """The two folders of the real dataset, labelled by task."""
    return (load_sessions([root / "pick_and_place"], {"task": "pick-and-place"})
            + load_sessions([root / "placements_removals"], {"task": "place-or-remove"}))


def _row(variant: Variant, sessions: Sequence[Session], target: str) -> str:
    start = time.perf_counter()
    try:
        e = evaluate(sessions, target, folds="subject", method=variant.method,
                     steps=variant.steps, recogniser=variant.recogniser,
                     fractions=(*EARLY, 1.0))
    except (DatasetError, TaskError, FusionError) as exc:  # a failing variant is a row
        return f"| {variant.name} | failed: {type(exc).__name__}: {exc} |"
    seconds = time.perf_counter() - start
    early = {p.at: p.accuracy for p in e.early}
    cells = " | ".join(f"{early[f]:.3f}" for f in EARLY)
    return (f"| {variant.name} | {e.accuracy:.3f} | {e.brier:.3f} | {cells} | "
            f"{e.decided_rate:.2f} | {e.baseline_accuracy:.3f} | {seconds:.0f} s |")


def table(title: str, sessions: Sequence[Session], target: str,
          step_layouts: Sequence[str]) -> None:
    """Print one markdown table, a row as soon as it is measured."""
    subjects = len({s.labels["subject"] for s in sessions})
    classes = sorted({s.labels[target] for s in sessions})
    print(f"\n### {title}: target `{target}`, {len(sessions)} sessions, {subjects} subjects, "
          f"classes {', '.join(classes)}\n")
    head = " | ".join(f"early {int(f * 100)} %" for f in EARLY)
    print(f"| variant | accuracy | Brier | {head} | decided | 1-NN baseline | time |")
    print("| --- |" + " ---: |" * (len(EARLY) + 5))
    sys.stdout.flush()
    for variant in variants(step_layouts):
        print(_row(variant, sessions, target), flush=True)


def main(argv: Sequence[str] | None = None) -> None:
    """Print the comparison on the real and the simulated data (``real`` or
    ``simulated`` as the one argument: that data only)."""
    args = sys.argv[1:] if argv is None else list(argv)
    which = set(args) or {"real", "simulated"}
    print("Leave-one-subject-out `prehension.evaluation.evaluate`; early = accuracy on the first "
          "20/40/60/80 % of each test trial (the trial cut there, nothing of the rest "
          "given); 1-NN = Euclidean 1-NN of the same folds.")
    present = (DATASET / "pick_and_place").is_dir() and (DATASET / "placements_removals").is_dir()
    if "real" in which and present:
        table("Real FasTrak data", real_sessions(), "task", ("period", "slices"))
    elif "real" in which:
        print(f"\nReal data skipped: {DATASET} is absent.")
    if "simulated" in which:
        simulated = list(simulate_dataset(8, 3, seed=11))
        for target in ("task", "grasp"):
            table("Simulated, simulate_dataset(8, 3, seed=11)", simulated, target,
                  ("phases", "period", "slices"))


if __name__ == "__main__":
    main()
