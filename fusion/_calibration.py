"""Weights of the models' evidence in the recogniser's product, fitted on held-out trials."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fusion.bayes import logsumexp

#: Exponents of the models' likelihoods tried by the calibration: roughly
#: geometric from 0.03 (a model worth 1/30 of its raw evidence, the kernel's
#: many-dimensional increments on the simulated data) to 1 (taken as it is).
#: Measured (pipeline.train, default method): the fitted weights are 0.7 and 1.0
#: on the 330 real FasTrak trajectories (task), 0.05-1.0 on 48 simulated
#: sessions (6 subjects x 2 trials, seed 7; task and grasp) - inside the grid.
WEIGHT_GRID = (0.03, 0.05, 0.08, 0.12, 0.18, 0.25, 0.35, 0.5, 0.7, 1.0)

HeldOut = Sequence[tuple[int, dict[str, list[np.ndarray | None]]]]


#: Scores the calibration can minimise.
CALIBRATION_SCORES = ("log", "brier")


def fit_evidence_weights(
    heldout: HeldOut, models: Sequence[str], n_classes: int, score: str = "log"
) -> dict[str, float]:
    """Exponent of each model's likelihood in the product (003 eq. 5), fitted on
    held-out trials by coordinate descent on the mean score of the per-step
    posteriors: the log loss (``"log"``), or the Brier score.

    Both are proper. The log loss punishes a confident wrong answer without
    bound, which is what a new person's trials produce when the evidence is
    trusted too much; on the real cut files it kept the wrong answers' mean
    confidence at or below 0.8 where the Brier score let it reach 0.87, and
    gained accuracy at 40 % of each file (``benchmarks/RESULTS.md``, "Online
    recognition"). The Brier score is bounded, so one confidently wrong step
    cannot dictate the weights.

    One temperature for the whole product lets the noisiest model (the
    kernel's chain-rule increments) set it for all; a weight per model keeps
    the consistent small evidence of the tables while taming the noisy one.
    A weight of 0 drops a model.

    Parameters
    ----------
    heldout : sequence of (true class index, {model: per-step log-likelihoods})
    models : sequence of str
        The models to weigh.
    n_classes : int
    score : {"log", "brier"}

    Returns
    -------
    dict of str to float
    """
    # every step of every held-out trial is one row; a model a trial lacks adds nothing
    rows: dict[str, list[np.ndarray]] = {m: [] for m in models}
    truth_rows, trial_rows = [], []
    for index, (truth, lls) in enumerate(heldout):
        k = len(next(iter(lls.values())))
        for m in models:
            rows[m].append(np.cumsum(np.stack([ll if m in lls and (ll := lls[m][i]) is not None
                                               else np.zeros(n_classes) for i in range(k)]),
                                     axis=0) if k else np.zeros((0, n_classes)))
        truth_rows.append(np.full(k, truth, dtype=np.int64))
        trial_rows.append(np.full(k, index, dtype=np.int64))
    cum = {m: np.concatenate(v) for m, v in rows.items()}
    truths = np.concatenate(truth_rows) if truth_rows else np.zeros(0, dtype=np.int64)
    trial_of = np.concatenate(trial_rows) if trial_rows else np.zeros(0, dtype=np.int64)
    steps = np.bincount(trial_of, minlength=len(heldout)).astype(float)
    with_steps = steps > 0
    picked = np.arange(len(truths))

    def loss(weights: dict[str, float]) -> float:
        logits = sum((w * cum[m] for m, w in weights.items() if m in cum),
                     np.zeros((len(truths), n_classes)))
        log_post = logits - logsumexp(logits, axis=1)[:, None]
        if score == "log":
            per_row = -log_post[picked, truths]
        else:
            post = np.exp(log_post)
            post[picked, truths] -= 1.0
            per_row = np.sum(post * post, axis=1)
        per_trial = np.bincount(trial_of, weights=per_row, minlength=len(heldout))
        # the mean over every trial's steps, then over the trials
        return float(np.sum(per_trial[with_steps] / steps[with_steps]) / len(heldout))

    scale = min(WEIGHT_GRID, key=lambda w: loss({m: w for m in models}))
    weights = {m: scale for m in models}
    best = loss(weights)
    for _ in range(3):
        changed = False
        for m in models:
            for w in (0.0, *WEIGHT_GRID):
                trial = {**weights, m: w}
                value = loss(trial)
                if value < best - 1e-12:
                    best, weights, changed = value, trial, True
        if not changed:
            break
    return weights
