"""The step-by-step task recogniser: every model's recursive Bayes, and their fusion.

One :class:`TaskRecogniser` learns, for one target (``task`` or ``grasp``),

* a learning table per feature family (000 eq. 18), each run as its own
  recursive Bayes classifier (000 eq. 19-20) - the papers' single models;
* optionally the kernel sequence model (:mod:`fusion.kernel`), ``trajectory``:
  the density of the steps seen so far;
* optionally the state model (:mod:`fusion.neighbours`), ``state``: the
  nearest training states of the motion at each step's end (and of the
  hand's displacement from where it started), learned from the training
  trials' prefixes of every length;
* optionally its discriminative counterpart (:mod:`fusion.logistic`),
  ``logistic``: a logistic regression of the class on the same states;

and fuses them step by step, either

* ``"entropy"`` - the papers: the weighted sum of the models' posteriors with
  entropy weights from validation trials (000 eq. 21-23), or
* ``"joint"`` - the product of every model's likelihood in one recursive
  Bayes update (003 eq. 5).

``method="paper"`` (:func:`paper_config`) is the papers' configuration:
dominant-feature updates, curvature and orientation tables, entropy fusion,
no kernel model. The default (:class:`RecogniserConfig`) was chosen by
measurement (``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from datasets.fields import Fields
from fusion._calibration import CALIBRATION_SCORES, fit_evidence_weights
from fusion.bayes import DEFAULT_MIN_PROBABILITY, RecursiveBayes, decision_step, shrink_by_sample
from fusion.entropy import entropy_weights, fuse
from fusion.errors import FusionError, ModelMismatchError, NotFittedError
from fusion.kernel import KernelSequenceModel
from fusion.logistic import StateLogistic
from fusion.neighbours import StateNeighbours
from fusion.recognition import Recognition, StepPosterior
from fusion.tables import UPDATES, LearningTable

#: Fusion rules.
FUSIONS = ("joint", "entropy")

#: Seed of the shuffle that deals trials without subject labels over the folds
#: of the internal cross-validation. Fixed so that the same sessions always give
#: the same model (a model file, its weights and its digest are reproducible);
#: it is no tuned value. With subject labels the folds are whole subjects and
#: the seed is not used.
VALIDATION_SEED = 0

#: Families the paper configuration uses (000: curvature + orientation; 003 eq. 5 adds
#: object curvature and grasp type; 001/002: 2D curvature).
PAPER_FAMILIES = ("curvature", "curvature_2d", "orientation", "object_curvature", "grasp_type")


class Steps(Protocol):
    """What the recogniser reads of a trial (see :class:`tasks.steps.StepFeatures`)."""

    @property
    def names(self) -> tuple[str, ...]: ...

    @property
    def t_end(self) -> np.ndarray: ...

    @property
    def counts(self) -> dict[str, np.ndarray]: ...

    @property
    def descriptors(self) -> np.ndarray: ...

    @property
    def displacement(self) -> np.ndarray: ...

    @property
    def sequence(self) -> np.ndarray: ...

    @property
    def is_complete(self) -> np.ndarray: ...

    @property
    def open_ended(self) -> bool: ...


@dataclass(frozen=True)
class RecogniserConfig:
    """Configuration of a :class:`TaskRecogniser`; every default documented.

    Attributes
    ----------
    method : str, default "default"
        A name recorded in the model (``default`` or ``paper``).
    families : tuple of str or None, default None
        Feature families to learn; None takes every family all training trials have.
    update : str, default "mean"
        How a step's counts enter a table's likelihood (``dominant`` is the
        papers' dominant feature; ``mean`` the normalised histogram; ``counts``
        the multinomial).
    laplace : float, default 1.0
        Laplace pseudo-count (000 eq. 18).
    kernel : bool, default True
        Add the kernel sequence model over the step descriptors.
    neighbours : bool, default True
        Add the state model (:class:`fusion.neighbours.StateNeighbours`). Both
        state models read the motion state and the hand's displacement from
        where it started (``Steps.displacement``).
    logistic : bool, default True
        Add the logistic state model (:class:`fusion.logistic.StateLogistic`).
        Measured on the real cut files through the CLI, leaving one user out
        (``benchmarks/RESULTS.md``, "Online recognition"): 0.906 / 0.948 / 0.985
        / 0.994 / 0.991 without it, 0.918 / 0.961 / 0.991 / 0.997 / 0.997 with
        it, 0.930 / 0.961 / 0.991 / 0.994 / 0.997 with the displacement in the
        nearest-neighbour state too, at 20 / 40 / 60 / 80 / 100 % of each file.
    fusion : str, default "joint"
        ``joint`` (003 eq. 5) or ``entropy`` (000 eq. 23).
    threshold : float, default 0.7
        Decision threshold (000 §V.B).
    min_probability : float, default 0.0
        Floor of every recursive Bayes posterior (:class:`fusion.bayes.RecursiveBayes`).
        No floor by default: the state model's evidence is the change of a level,
        which telescopes only without a floor (on the real cut files the
        floor of 1e-6 lost 0.015-0.05 of accuracy, ``benchmarks/RESULTS.md``);
        the paper configuration keeps 1e-6 so that one step cannot rule a
        class out for good.
    validation_folds : int, default 3
        Folds of the internal cross-validation that gives the entropy weights.
    select_models : bool, default True
        Keep only the models whose held-out accuracy in that cross-validation
        beats always answering the most frequent class by ``selection_margin``
        (the best model is always kept): a feature that carries no evidence for
        the target (wrist orientation for the task) only adds noise to the
        product.
    selection_margin : float, default 0.05
    calibrate : bool, default True
        Weigh each model's evidence in the product by an exponent fitted on the
        held-out subjects of that cross-validation (minimum mean
        ``calibration_score`` of the posteriors over every step, so over every
        prefix), so that the per-step posteriors are calibrated rather than the
        product of many correlated families.
    calibration_score : str, default "log"
        ``log`` (log loss) or ``brier`` (see :func:`fusion._calibration.fit_evidence_weights`).
    shrink : bool, default True
        Report every posterior shrunk toward the uniform prior by the number
        of training sessions per class (:func:`fusion.bayes.shrink_by_sample`,
        Laplace's rule of succession): a model trained on few sessions (16
        videos of 4 subjects) cannot report 0.998 for a subject unlike them.
        The label never changes; the papers' configuration does not shrink.
    """

    method: str = "default"
    families: tuple[str, ...] | None = None
    update: str = "mean"
    laplace: float = 1.0
    kernel: bool = True
    neighbours: bool = True
    logistic: bool = True
    fusion: str = "joint"
    threshold: float = 0.7
    min_probability: float = 0.0
    validation_folds: int = 3
    select_models: bool = True
    selection_margin: float = 0.05
    calibrate: bool = True
    calibration_score: str = "log"
    shrink: bool = True


def paper_config() -> RecogniserConfig:
    """The papers' choices (``--method paper``)."""
    return RecogniserConfig(method="paper", families=PAPER_FAMILIES, update="dominant",
                            kernel=False, neighbours=False, logistic=False, fusion="entropy",
                            select_models=False, calibrate=False,
                            min_probability=DEFAULT_MIN_PROBABILITY, shrink=False)


def _pad(values: Sequence[np.ndarray], n_steps: int, hold_last: bool) -> np.ndarray:
    """Stack per-trial step arrays (k_i, w) into (n_trials, n_steps, w).

    Missing steps are zero (counts: no evidence) or, with ``hold_last``, the
    trial's last step repeated (descriptors: the hand stays where it ended).
    """
    out = np.zeros((len(values), n_steps, values[0].shape[1]))
    for i, v in enumerate(values):
        k = min(len(v), n_steps)
        out[i, :k] = v[:k]
        if hold_last and 0 < k < n_steps:
            out[i, k:] = v[k - 1]
    return out


class TaskRecogniser:
    """Learn and apply the step-by-step recogniser for one target.

    Parameters
    ----------
    target : str
        The label the model predicts (``task`` or ``grasp``).
    config : RecogniserConfig

    Attributes
    ----------
    classes_ : tuple of str
        The target's values seen in training, sorted.
    families_ : tuple of str
        The feature families present in every training trial, one learning
        table each.
    n_steps_ : int
        Steps of the longest training trial (shorter ones are padded).
    tables_ : dict of str to LearningTable
        One per family (000 eq. 16-18).
    kernel_ : KernelSequenceModel or None
        The ``trajectory`` model (with ``config.kernel``).
    neighbours_ : StateNeighbours or None
        The ``state`` model (with ``config.neighbours``).
    logistic_ : StateLogistic or None
        The ``logistic`` model (with ``config.logistic``).
    weights_ : dict of str to float
        Entropy weights of the models (000 eq. 22), from internal cross-validation.
    validation_accuracy_ : dict of str to float
        Each model's accuracy on the held-out trials of that cross-validation.
    majority_rate_ : float
        The share of the most frequent class, the floor a model must beat.
    used_ : tuple of str
        The models the product uses (``config.select_models``).
    evidence_weights_ : dict of str to float
        The exponent of each used model's likelihood in the product, fitted
        on the held-out trials (all 1 without ``config.calibrate``).
    class_counts_ : dict of str to int
        Training trials of each class (``config.shrink`` reads the smallest).
    """

    def __init__(self, target: str, config: RecogniserConfig = RecogniserConfig()) -> None:
        self.target = target
        self.config = config

    # -- learning -----------------------------------------------------------------
    def fit(
        self, trials: Sequence[Steps], labels: Sequence[str],
        groups: Sequence[str] | None = None,
        prefixes: Sequence[Sequence[Steps]] | None = None,
    ) -> TaskRecogniser:
        """Learn the tables, the kernel model and the fusion weights.

        ``groups`` (the subject of each trial, optional) makes the internal
        validation leave whole subjects out, so that weights, model selection
        and the kernel width are judged on people the model has not seen.

        ``prefixes`` (optional, per trial: that trial seen up to earlier
        moments) teaches the model partial trials: the state model also learns
        the states of their steps in progress, and the evidence weights are
        fitted on the held-out subjects' prefixes as well as their whole trials,
        so that a posterior is calibrated at every moment and not only at the
        phase ends.

        Raises
        ------
        FusionError
            Fewer than two classes, or no feature family shared by all trials.
        """
        cfg = self.config
        if cfg.fusion not in FUSIONS:
            raise FusionError(f"fusion: expected one of {', '.join(FUSIONS)}, got {cfg.fusion!r}")
        if cfg.calibration_score not in CALIBRATION_SCORES:
            raise FusionError(f"calibration_score: expected one of "
                              f"{', '.join(CALIBRATION_SCORES)}, got {cfg.calibration_score!r}")
        names = [str(v) for v in labels]
        if len(set(names)) < 2:
            raise FusionError(
                f"labels: training needs at least two classes of {self.target!r}, found "
                f"{sorted(set(names))}"
            )
        subjects = [str(g) for g in groups] if groups is not None else None
        cuts = [list(p) for p in prefixes] if prefixes is not None else None
        if cuts is not None and len(cuts) != len(trials):
            raise FusionError(f"prefixes: expected one list per trial ({len(trials)}), "
                              f"got {len(cuts)}")
        self._fit_models(trials, names, subjects, cuts)
        self.class_counts_ = {c: names.count(c) for c in self.classes_}
        self.weights_, self.validation_accuracy_ = self._validation(trials, names, subjects,
                                                                    cuts)
        self.used_ = self._select()
        self.evidence_weights_ = self._evidence_weights()
        return self

    def _evidence_weights(self) -> dict[str, float]:
        if not (self.config.calibrate and self.config.fusion == "joint" and self._heldout):
            return {m: 1.0 for m in self.used_}
        return fit_evidence_weights(self._heldout, self.used_, len(self.classes_),
                                    self.config.calibration_score)

    def _select(self) -> tuple[str, ...]:
        models = self.model_names()
        if not self.config.select_models or not self.validation_accuracy_:
            return models
        acc = self.validation_accuracy_
        floor = self.majority_rate_ + self.config.selection_margin
        kept = tuple(m for m in models if acc.get(m, 0.0) >= floor)
        return kept or (max(models, key=lambda m: acc.get(m, 0.0)),)

    def _fit_models(
        self, trials: Sequence[Steps], names: list[str], groups: list[str] | None = None,
        prefixes: list[list[Steps]] | None = None,
    ) -> None:
        cfg = self.config
        shared = set.intersection(*(set(t.counts) for t in trials))
        wanted = cfg.families if cfg.families is not None else tuple(sorted(shared))
        families = tuple(f for f in wanted if f in shared)
        if not families and not (cfg.kernel or cfg.neighbours or cfg.logistic):
            raise FusionError("features: no feature family is present in every training trial")
        self.families_ = families
        self.n_steps_ = int(max(len(t.names) for t in trials))
        self.classes_ = tuple(sorted(set(names)))
        self.tables_ = {
            f: LearningTable(cfg.laplace, cfg.update).fit(  # type: ignore[arg-type]
                _pad([t.counts[f] for t in trials], self.n_steps_, hold_last=False), names)
            for f in families
        }
        self.kernel_ = (
            KernelSequenceModel().fit(
                _pad([t.sequence for t in trials], self.n_steps_, hold_last=True), names, groups)
            if cfg.kernel else None
        )
        states = [t.descriptors for t in trials]
        moved = [t.displacement for t in trials]
        state_labels = [y for t, y in zip(trials, names, strict=True) for _ in range(len(t.names))]
        for cuts, y in zip(prefixes or [], names, strict=False):
            # the states of the steps in progress: the motion at any moment
            for cut in cuts:
                partial = ~np.asarray(cut.is_complete)
                states.append(cut.descriptors[partial])
                moved.append(cut.displacement[partial])
                state_labels.extend([y] * int(partial.sum()))
        inputs = np.column_stack([np.concatenate(states), np.concatenate(moved)])
        self.neighbours_ = StateNeighbours().fit(inputs, state_labels) if cfg.neighbours else None
        self.logistic_ = StateLogistic().fit(inputs, state_labels) if cfg.logistic else None

    def _validation(
        self, trials: Sequence[Steps], names: list[str], groups: list[str] | None = None,
        prefixes: list[list[Steps]] | None = None,
    ) -> tuple[dict[str, float], dict[str, float]]:
        """Entropy weights from the final posteriors of held-out trials (000 eq. 21-22),
        and each model's held-out accuracy; the held-out evidence of the trials
        and their prefixes for the evidence weights."""
        models = self.model_names()
        counts = [names.count(c) for c in self.classes_]
        self.majority_rate_ = max(counts) / len(names)
        self._heldout: list[tuple[int, dict[str, list[np.ndarray | None]]]] = []
        if len(models) == 1:
            return {models[0]: 1.0}, {}
        folds = max(2, min(self.config.validation_folds, len(trials) // 2))
        order = np.random.default_rng(VALIDATION_SEED).permutation(len(trials))
        if groups is not None and len(set(groups)) >= 2:
            # whole subjects per fold, subjects dealt round-robin over the folds
            people = sorted(set(groups))
            folds = min(folds, len(people))
            rank = {p: i % folds for i, p in enumerate(people)}
            order = np.argsort([rank[g] for g in groups], kind="stable")
            sizes = np.bincount([rank[g] for g in groups], minlength=folds)
            bounds = np.concatenate([[0], np.cumsum(sizes)])
            fold_sets = [order[bounds[k] : bounds[k + 1]] for k in range(folds)]
        else:
            fold_sets = [order[k::folds] for k in range(folds)]
        finals: dict[str, list[np.ndarray]] = {m: [] for m in models}
        truth: list[int] = []
        self._heldout = []
        for test in fold_sets:
            train = np.setdiff1d(order, test)
            if len({names[i] for i in train}) < 2:
                continue
            inner = TaskRecogniser(self.target, self.config)
            inner._fit_models([trials[i] for i in train], [names[i] for i in train],
                              [groups[i] for i in train] if groups is not None else None,
                              [prefixes[i] for i in train] if prefixes is not None else None)
            for i in test:
                per_model = inner._run_models(trials[i])
                truth.append(self.classes_.index(names[i]))
                self._heldout.append((truth[-1], inner._log_likelihoods(trials[i])))
                for cut in prefixes[i] if prefixes is not None else ():
                    self._heldout.append((truth[-1], inner._log_likelihoods(cut)))
                for m in models:
                    finals[m].append(per_model[m][-1] if len(per_model[m]) else
                                     np.full(len(self.classes_), 1.0 / len(self.classes_)))
        if not finals[models[0]]:
            return {m: 1.0 / len(models) for m in models}, {}
        stacked = {m: np.stack(v) for m, v in finals.items()}
        accuracy = {m: float(np.mean(np.argmax(v, axis=1) == np.array(truth)))
                    for m, v in stacked.items()}
        return entropy_weights(stacked), accuracy

    # -- applying -----------------------------------------------------------------
    def model_names(self) -> tuple[str, ...]:
        self._check()
        return (self.families_ + (("trajectory",) if self.kernel_ is not None else ())
                + (("state",) if self.neighbours_ is not None else ())
                + (("logistic",) if self.logistic_ is not None else ()))

    def _check(self) -> None:
        if not hasattr(self, "tables_"):
            raise NotFittedError(type(self).__name__)

    def _log_likelihoods(self, trial: Steps) -> dict[str, list[np.ndarray | None]]:
        out: dict[str, list[np.ndarray | None]] = {}
        k = len(trial.names)
        for f, table in self.tables_.items():
            counts = trial.counts.get(f)
            if counts is None:
                continue
            out[f] = [table.log_likelihood(min(i, self.n_steps_ - 1), counts[i]) for i in range(k)]
        if self.kernel_ is not None:
            density = self.kernel_.log_densities(trial.sequence)
            # a phase in progress is not a step of the learned sequences: no evidence
            known = np.asarray(trial.is_complete) | (not trial.open_ended)
            out["trajectory"] = [
                (density[i] - density[i - 1] if i else density[0])
                if i < self.n_steps_ and known[i] else None
                for i in range(k)
            ]
        states = np.column_stack([trial.descriptors, trial.displacement])
        for name, model in (("state", self.neighbours_), ("logistic", self.logistic_)):
            if model is not None:
                # the recursion sums the increments: after step i it holds log p(s_i | c)
                levels = model.log_likelihood(states)
                out[name] = [levels[i] - levels[i - 1] if i else levels[0] for i in range(k)]
        return out

    def _run_models(
        self, trial: Steps, lls: dict[str, list[np.ndarray | None]] | None = None
    ) -> dict[str, np.ndarray]:
        runs: dict[str, np.ndarray] = {}
        for name, steps in (lls if lls is not None else self._log_likelihoods(trial)).items():
            bayes = RecursiveBayes(self.classes_, self.config.threshold,
                                   min_probability=self.config.min_probability)
            for ll in steps:
                bayes.update(ll)
            empty = np.zeros((0, len(self.classes_)))
            runs[name] = np.stack(bayes.history) if bayes.history else empty
        return runs

    def classify(self, trial: Steps) -> Recognition:
        """Classify one trial step by step.

        Raises
        ------
        FusionError
            When the trial has none of the model's feature families.

        A trial of no step (a camera track in which the hand was never seen)
        holds no evidence: its recognition is the prior, undecided, with no
        step and no model's posterior.
        """
        self._check()
        if not len(trial.names):
            return self._prior()
        every = self._log_likelihoods(trial)
        lls = {m: v for m, v in every.items() if m in self.used_}
        if not lls:
            raise FusionError(
                f"features: the trial has none of the model's feature families "
                f"({', '.join(self.model_names())})"
            )
        per_model = self._run_models(trial, every)
        k = len(trial.names)
        if self.config.fusion == "joint":
            bayes = RecursiveBayes(self.classes_, self.config.threshold,
                                   min_probability=self.config.min_probability)
            for i in range(k):
                parts = [self.evidence_weights_[m] * ll for m, steps in lls.items()
                         if (ll := steps[i]) is not None]
                bayes.update(np.sum(parts, axis=0) if parts else None)
            history = np.stack(bayes.history)
        else:
            weights = {m: w for m, w in self.weights_.items() if m in lls}
            history = np.stack([
                fuse({m: per_model[m][i] for m in weights}, weights) for i in range(k)
            ])
        if self.config.shrink:
            history = shrink_by_sample(history, min(self.class_counts_.values()))
            per_model = {m: shrink_by_sample(h, min(self.class_counts_.values()))
                         for m, h in per_model.items()}
        final = history[-1]
        best = int(np.argmax(final))
        complete = trial.is_complete
        steps = tuple(
            StepPosterior(i + 1, trial.names[i], float(trial.t_end[i]),
                          dict(zip(self.classes_, map(float, history[i]), strict=True)),
                          bool(complete[i]))
            for i in range(k)
        )
        return Recognition(
            target=self.target,
            label=self.classes_[best],
            confidence=float(final[best]),
            decided=bool(final[best] >= self.config.threshold),
            decided_at_step=decision_step(history, self.config.threshold),
            steps=steps,
            models={m: dict(zip(self.classes_, map(float, h[-1]), strict=True))
                    for m, h in per_model.items() if len(h)},
            weights=dict(self.weights_),
            history=history,
        )

    def _prior(self) -> Recognition:
        """The recognition of a trial of no step: the prior, undecided."""
        prior = RecursiveBayes(self.classes_, self.config.threshold,
                               min_probability=self.config.min_probability).posterior
        best = int(np.argmax(prior))
        return Recognition(
            target=self.target, label=self.classes_[best], confidence=float(prior[best]),
            decided=False, decided_at_step=None, steps=(), models={},
            weights=dict(self.weights_), history=np.zeros((0, len(self.classes_))))

    # -- persistence --------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        self._check()
        return {
            "target": self.target,
            "config": {k: (list(v) if isinstance(v, tuple) else v)
                       for k, v in asdict(self.config).items()},
            "classes": list(self.classes_),
            "families": list(self.families_),
            "n_steps": self.n_steps_,
            "tables": {f: t.to_dict() for f, t in self.tables_.items()},
            "kernel": self.kernel_.to_dict() if self.kernel_ is not None else None,
            "neighbours": self.neighbours_.to_dict() if self.neighbours_ is not None else None,
            "logistic": self.logistic_.to_dict() if self.logistic_ is not None else None,
            "weights": self.weights_,
            "validation_accuracy": self.validation_accuracy_,
            "majority_rate": self.majority_rate_,
            "used": list(self.used_),
            "evidence_weights": self.evidence_weights_,
            "class_counts": self.class_counts_,
        }

    @classmethod
    def from_dict(cls, data: Any, source: str = "model", where: str = "recogniser"
                  ) -> TaskRecogniser:
        """Rebuild a fitted recogniser from :meth:`to_dict` output, every field
        checked: its type and range, and the agreement between the classes,
        the families, the step count and the models of every part.

        Raises
        ------
        ModelMismatchError
            In one line naming ``source`` and the field's dotted path under ``where``.
        """
        fields = Fields(data, source, where, ModelMismatchError)
        target = fields.text("target")
        classes = fields.names("classes", 2)
        config = _config_from_fields(fields.sub("config"), len(classes))
        model = cls(target, config)
        model.classes_ = classes
        model.families_ = fields.names("families", 0)
        model.n_steps_ = fields.integer("n_steps", 1)
        tables = fields.sub("tables")
        fields.same("tables", sorted(tables.keys()), sorted(model.families_),
                    "one table per family of 'families':")
        model.tables_ = {}
        for family in model.families_:
            table = LearningTable.from_dict(tables.raw(family), source, tables.path(family))
            place = tables.sub(family)
            place.same("classes", table.classes_, classes, "the recogniser's classes")
            place.same("update", table.update, config.update, "the configured update")
            if table.tables_.shape[1] != model.n_steps_:
                place.fail("tables", f"{model.n_steps_} steps (n_steps)",
                           f"shape {table.tables_.shape}")
            model.tables_[family] = table
        parts: tuple[tuple[str, Any], ...] = (
            ("kernel", KernelSequenceModel), ("neighbours", StateNeighbours),
            ("logistic", StateLogistic))
        for key, kind in parts:
            part = None
            if getattr(config, key) or not fields.is_null(key):
                if not getattr(config, key):
                    fields.fail(key, f"null (config.{key} is false)", "an object")
                part = kind.from_dict(fields.raw(key), source, fields.path(key))
                place = fields.sub(key)
                place.same("classes", part.classes_, classes, "the recogniser's classes")
                if key == "kernel" and part.references_.shape[1] != model.n_steps_:
                    place.fail("references", f"{model.n_steps_} steps (n_steps)",
                               f"shape {part.references_.shape}")
            setattr(model, f"{key}_", part)
        names = model.model_names()
        if not names:
            fields.fail("families", "at least one model (a family, kernel or neighbours)",
                        list(model.families_))
        model.weights_ = fields.numbers("weights", names, 0, 1)
        model.validation_accuracy_ = fields.numbers("validation_accuracy", None, 0, 1)
        if model.validation_accuracy_ and set(model.validation_accuracy_) != set(names):
            fields.fail("validation_accuracy", "nothing, or the models " + ", ".join(names),
                        sorted(model.validation_accuracy_))
        model.majority_rate_ = fields.number("majority_rate", 0, 1, low_open=True)
        model.used_ = fields.names("used", 1, names)
        model.evidence_weights_ = fields.numbers("evidence_weights", model.used_, 0)
        counts = fields.sub("class_counts")
        fields.same("class_counts", sorted(counts.keys()), sorted(classes), "one count per class:")
        model.class_counts_ = {c: counts.integer(c, 1) for c in classes}
        return model


def _config_from_fields(fields: Fields, n_classes: int) -> RecogniserConfig:
    """The stored :class:`RecogniserConfig`, every field present and checked."""
    families = None if fields.is_null("families") else fields.names("families", 0)
    return RecogniserConfig(
        method=fields.text("method", ("default", "paper")),
        families=families,
        update=fields.text("update", UPDATES),
        laplace=fields.number("laplace", 0, low_open=True),
        kernel=fields.flag("kernel"),
        neighbours=fields.flag("neighbours"),
        logistic=fields.flag("logistic"),
        fusion=fields.text("fusion", FUSIONS),
        threshold=fields.number("threshold", 0, 1),
        min_probability=_min_probability(fields, n_classes),
        validation_folds=fields.integer("validation_folds", 2),
        select_models=fields.flag("select_models"),
        selection_margin=fields.number("selection_margin", 0, 1),
        calibrate=fields.flag("calibrate"),
        calibration_score=fields.text("calibration_score", CALIBRATION_SCORES),
        shrink=fields.flag("shrink"),
    )


def _min_probability(fields: Fields, n_classes: int) -> float:
    value = fields.number("min_probability", 0, 1)
    if value >= 1.0 / n_classes:
        fields.fail("min_probability", f"a number in [0, 1/{n_classes})", value)
    return value
