"""The recogniser on the real FasTrak dataset: leave-one-subject-out, and online.

All 330 ``.traj`` trials (110 pick-and-place, 220 placements and removals),
wrist-only tracker logs, so the steps are the online 0.1 s periods. One
evaluation (about a minute of CPU, its folds on every core) is shared by the
module; the figures it pins are those of ``benchmarks/RESULTS.md`` ("Online
recognition"), with a margin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from datasets.loader import load_sessions
from datasets.session import Session
from prehension.evaluation import Evaluation, evaluate
from prehension.parallel import Workers
from prehension.pipeline import classify, train

#: Measured (this module's evaluation, and benchmarks/RESULTS.md "Online recognition",
#: which gives the same figures through the CLI; `prehension evaluate` on 9bf933b): 0.997
#: whole, 0.930 after 20 % of each file's samples, wrong answers' mean confidence at most
#: 0.791 at every fraction and 0.781 after 0.5 s.
MIN_ACCURACY = 0.975
MIN_EARLY_ACCURACY_AT_20 = 0.91
MAX_WRONG_CONFIDENCE = 0.85


@pytest.fixture(scope="module")
def sessions(polhemus_dataset: Path) -> list[Session]:
    found = [
        *load_sessions([polhemus_dataset / "pick_and_place"], {"task": "pick-and-place"}),
        *load_sessions([polhemus_dataset / "placements_removals"], {"task": "place-or-remove"}),
    ]
    assert len(found) == 330
    return found


@pytest.fixture(scope="module")
def evaluation(sessions: list[Session]) -> Evaluation:
    # the four folds on every core (the result is the same as in one process)
    return evaluate(sessions, target="task", folds="subject", workers=Workers(jobs=0))


def test_leave_one_subject_out_accuracy(evaluation: Evaluation) -> None:
    assert evaluation.n == 330
    assert evaluation.folds == "subject" and len(evaluation.per_fold) >= 2
    assert sum(sum(row.values()) for row in evaluation.confusion.values()) == 330
    assert sum(evaluation.confusion["pick-and-place"].values()) == 110
    assert evaluation.accuracy >= MIN_ACCURACY, evaluation.to_dict()


def test_early_recognition_on_cut_sessions(evaluation: Evaluation) -> None:
    early = {p.at: p for p in evaluation.early}
    assert early[0.2].accuracy >= MIN_EARLY_ACCURACY_AT_20, evaluation.to_dict()
    assert early[1.0].accuracy == evaluation.accuracy
    for point in (*evaluation.early, *evaluation.early_seconds):
        assert point.n == 330
        assert point.wrong_confidence is None or point.wrong_confidence <= MAX_WRONG_CONFIDENCE
    # the peer learns prefixes of every length and is behind at every fraction
    for ours, peer in zip(evaluation.early, evaluation.baseline_early, strict=True):
        assert ours.accuracy > peer.accuracy


def test_posteriors_are_causal_on_real_files(sessions: list[Session]) -> None:
    """The posterior of every step ending by t is the same from ``until(t)`` as whole."""
    rng = np.random.default_rng(3)
    train_set = [s for s in sessions if s.labels["subject"] != "user2"][::3]
    model = train(train_set, "task")
    test = [s for s in sessions if s.labels["subject"] == "user2"]
    for k in rng.choice(len(test), size=8, replace=False):
        session = test[int(k)]
        whole = classify(model, session).recognition
        t = session.tracker.t  # type: ignore[union-attr]
        for cut in rng.uniform(t[2], t[-1], size=3):
            part = classify(model, session.until(float(cut))).recognition
            done = [s for s in part.steps if s.complete]
            assert all(s.t_end <= cut + 1e-9 for s in done)
            np.testing.assert_allclose(part.history[: len(done)], whole.history[: len(done)],
                                       rtol=0, atol=1e-9)


def test_classify_until_and_short_files_through_the_cli(
    sessions: list[Session], polhemus_dataset: Path, tmp_path: Path
) -> None:
    """A few tenths of a second classify (exit 0, undecided allowed); 2 samples are refused."""
    import json

    from tests.prehension._cli import run

    model = train([s for s in sessions if s.labels["subject"] != "user2"][::4], "task")
    model.save(tmp_path / "m.json")
    source = polhemus_dataset / "pick_and_place" / "user2_cup0.traj"
    blocks = [b for b in source.read_text().strip().split("\n\n") if b.strip()]
    (tmp_path / "short.traj").write_text("\n\n".join(blocks[:30]) + "\n\n")
    (tmp_path / "two.traj").write_text("\n\n".join(blocks[:2]) + "\n\n")
    until = run("classify", tmp_path / "m.json", source, "--until", "0.35", "--json")
    assert until.exit_code == 0, until.output
    record = json.loads(until.stdout)
    assert record["steps"][-1]["t_end"] <= 0.35 + 1e-9
    assert [s["complete"] for s in record["steps"]] == [True, True, True, False]
    short = run("classify", tmp_path / "m.json", tmp_path / "short.traj", "--json")
    assert short.exit_code == 0, short.output
    steps = json.loads(short.stdout)["steps"]  # 0.29 s: two periods and the one in progress
    assert [s["complete"] for s in steps] == [True, True, False]
    assert steps[:2] == record["steps"][:2]  # what was seen by then, the same
    refused = run("classify", tmp_path / "m.json", tmp_path / "two.traj")
    assert refused.exit_code == 1
    assert "needed at least 3 samples" in refused.stderr
