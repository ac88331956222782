"""Tampered model files: every single-field mutation is refused in one line naming
the file, or gives exactly the untampered output; never a traceback (issue 9).

A model trained on simulated sessions is saved, then each of its fields - every
key of every object and the first and last element of every list - is
made text, -1, NaN, null, or deleted, one at a time:

* as a user's editor would leave it (the digest as written): every change is
  refused by the digest;
* with the digest recomputed (a tool that rewrites the file, or a bug): the
  field checks refuse everything that is not a value the program could have
  written; what they accept is a different but valid model, and it must
  classify without a traceback.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from datasets.errors import PrehensionError
from datasets.synthetic import simulate_dataset
from fusion.model_file import DIGEST_KEY, content_digest
from prehension import pipeline
from tests.prehension._cli import assert_one_line_error, run

#: Where -1 is a coordinate like any other (standardised descriptors, their
#: means, the logistic model's weights, the palm axis): a valid, different model.
FREE_NUMBERS = ("recogniser.kernel.mean", "recogniser.kernel.references",
                "recogniser.neighbours.mean", "recogniser.neighbours.states",
                "recogniser.logistic.mean", "recogniser.logistic.coef",
                "step_config.wrist_palm_axis")

Path_ = tuple[str | int, ...]


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("tamper")
    sessions = list(simulate_dataset(2, 1, 4))
    model = pipeline.train(sessions, "task")
    path = root / "model.json"
    model.save(path)
    session = sessions[0]
    return {"root": root, "path": path, "session": session, "sessions": sessions,
            "document": json.loads(path.read_text()),
            "expected": pipeline.classify(model, session).to_dict()}


def _sites(value: Any, path: Path_ = ()) -> Iterator[Path_]:
    """Every key of every object, and the first and last element of every list."""
    if isinstance(value, dict):
        for key, inner in value.items():
            yield (*path, key)
            yield from _sites(inner, (*path, key))
    elif isinstance(value, list) and value:
        for index in sorted({0, len(value) - 1}):
            yield (*path, index)
            yield from _sites(value[index], (*path, index))


MUTATIONS = ("text", "minus-one", "nan", "null", "deleted")


def _every_mutation(document: dict[str, Any]) -> Iterator[tuple[Path_, str, dict[str, Any]]]:
    """Each single-field mutation of ``document``, made in place and undone after the yield."""
    for site in list(_sites(document)):
        holder: Any = document
        for key in site[:-1]:
            holder = holder[key]
        last = site[-1]
        old = holder[last]
        for how in MUTATIONS:
            if how == "null" and old is None:
                continue  # no change
            if how == "deleted":
                del holder[last]
            else:
                holder[last] = {"text": old + "x" if isinstance(old, str) else str(old),
                                "minus-one": -1, "nan": float("nan"), "null": None}[how]
            yield site, how, document
            if how == "deleted" and isinstance(holder, list):
                holder.insert(last, old)  # type: ignore[arg-type]
            else:
                holder[last] = old


def _dotted(site: Path_) -> str:
    return "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in site).lstrip(".")


def _load(path: Path) -> tuple[pipeline.Model | None, str | None]:
    try:
        return pipeline.Model.load(path), None
    except PrehensionError as error:
        return None, str(error)


def test_the_model_has_every_kind_of_field(trained: dict[str, Any]) -> None:
    # the mutations below reach every part of the file: a test that can fail
    sites = {_dotted(s) for s in _sites(trained["document"])}
    for field in ("digest", "step_config.stops.go_speed_m_s", "recogniser.config.threshold",
                  "recogniser.tables.curvature.tables[0][0][0]", "recogniser.kernel.bandwidth",
                  "recogniser.neighbours.labels[0]", "recogniser.evidence_weights.curvature",
                  "grasp_model.prototypes[0][0]", "n_sessions"):
        assert field in sites, field
    assert len(sites) > 250


def test_every_edit_is_refused_by_the_digest(trained: dict[str, Any]) -> None:
    path: Path = trained["root"] / "edited.json"
    refused = 0
    for site, how, document in _every_mutation(trained["document"]):
        path.write_text(json.dumps(document))
        model, message = _load(path)
        assert model is None, (_dotted(site), how)
        assert message is not None and message.startswith(str(path)), message
        assert "\n" not in message
        refused += 1
    assert refused > 1200


def test_with_the_digest_recomputed_every_field_is_checked(trained: dict[str, Any]) -> None:
    path: Path = trained["root"] / "rewritten.json"
    accepted = []
    for site, how, document in _every_mutation(trained["document"]):
        if site[0] in ("format", "version", DIGEST_KEY):
            continue  # the header: the test above
        payload = {k: v for k, v in document.items() if k not in ("format", "version",
                                                                    DIGEST_KEY)}
        written = dict(document)
        try:
            written[DIGEST_KEY] = content_digest(payload)
        except ValueError:  # NaN: the file then holds a NaN, which JSON reading refuses
            pass
        path.write_text(json.dumps(written))
        model, message = _load(path)
        name = _dotted(site)
        if model is None:
            assert message is not None and message.startswith(str(path)), message
            assert "\n" not in message
            assert how == "nan" or any(str(k) in message for k in site
                                       if isinstance(k, str)), (name, how, message)
            continue
        # accepted: only a valid value, and then it classifies without a traceback
        output = pipeline.classify(model, trained["session"]).to_dict()
        if output != trained["expected"]:
            judged = {k: v for k, v in output.items() if k not in ("in_distribution", "outside")}
            if name.startswith("input.") and judged == {
                    k: v for k, v in trained["expected"].items() if k != "in_distribution"}:
                # a valid record of other training data: only the judgement changes
                continue
            assert how == "minus-one" and name.startswith(FREE_NUMBERS), (name, how)
        accepted.append((name, how))
    # what the checks let through is -1 as a coordinate, a grasp type's new
    # name, or a value that changes nothing the classification reads
    others = [(name, how) for name, how in accepted
              if how != "minus-one" and not name.startswith("grasp_model.type_names")]
    assert not others, others


@pytest.mark.parametrize(("field", "value", "recompute"), [
    (("recogniser", "config", "threshold"), "0.7", False),
    (("recogniser", "config", "threshold"), "0.7", True),
    (("recogniser", "evidence_weights", "curvature"), -1.0, True),
    (("target",), "grasp", True),
    (("recogniser", "tables", "curvature", "tables", 0, 0, 0), None, True),
])
def test_classify_refuses_a_tampered_model_in_one_line(
    trained: dict[str, Any], tmp_path: Path, field: Path_, value: Any, recompute: bool,
) -> None:
    document = json.loads(json.dumps(trained["document"]))
    holder: Any = document
    for key in field[:-1]:
        holder = holder[key]
    holder[field[-1]] = value
    if recompute:
        document[DIGEST_KEY] = content_digest(
            {k: v for k, v in document.items() if k not in ("format", "version", DIGEST_KEY)})
    path = tmp_path / "tampered.json"
    path.write_text(json.dumps(document))
    session = tmp_path / "s.mcap"
    from datasets.mcap_io import write_session_mcap
    write_session_mcap(trained["session"], session)
    result = run("classify", path, session)
    line = assert_one_line_error(result, str(path))
    assert ("digest" in line) != recompute, line
    if recompute:
        assert _dotted(field).split("[")[0] in line, line
