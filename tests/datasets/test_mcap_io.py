"""MCAP session files: lossless round trips, derived records and every error path."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from datasets.derived import Derived, PosteriorRecord
from datasets.errors import DatasetError
from datasets.mcap_io import read_session_mcap, write_session_mcap
from datasets.rotations import canonical_quaternion
from datasets.session import (
    CameraStream,
    Event,
    GloveStream,
    Phase,
    Session,
    TactileStream,
    TrackerStream,
)
from tests.datasets.derived_topics import read_derived

ROLES = ("thumb", "index", "middle", "ring", "pinky", "object")


def make_session(
    seed: int = 0, *, camera: bool = True, angles: bool = True, nan_tracker: bool = True
) -> Session:
    """A session with every stream, NaN where the formats allow it, and ground truth."""
    rng = np.random.default_rng(seed)
    n = 97
    t = np.arange(n) / 240.0
    positions = rng.normal(0.0, 0.3, (n, len(ROLES), 3))
    orientations = canonical_quaternion(rng.normal(size=(n, len(ROLES), 4)))
    if nan_tracker:
        # a dropped station sample: a pose is measured whole or not at all
        positions[5, 2] = orientations[5, 2] = np.nan
    tracker = TrackerStream(t, positions, orientations, ROLES)
    g = 41
    glove = GloveStream(
        0.013 + np.arange(g) / 97.0,
        rng.integers(0, 256, (g, 22)),
        tuple(f"s{i}" for i in range(22)),
        rng.normal(0.0, 1.0, (g, 22)) if angles else None,
    )
    pressure = rng.random((33, 4, 3)) * 80.0
    pressure[:, 0, 1] = np.nan  # a blanked cell
    pressure[3] = 0.0
    tactile = TactileStream(np.arange(33) / 100.0, pressure, rng.random(33) * 5.0, 1.61e-5)
    cam = None
    if camera:
        m = 12
        center = rng.random((m, 2)) * 640
        box = rng.random((m, 4)) * 100
        lost = np.zeros(m, dtype=bool)
        lost[4] = True
        center[4], box[4] = np.nan, np.nan
        corners = rng.random((m, 4, 2)) * 640
        object_center = rng.random((m, 2)) * 640
        object_center[7], corners[7] = np.nan, np.nan
        cam = CameraStream(
            np.arange(m) / 30.0,
            center,
            box,
            rng.random((m, 2)) * 640,
            lost,
            object_center,
            corners,
            rng.integers(0, 50, m),
            (640, 480),
        )
    return Session(
        name="s03-trial4",
        labels={"task": "pick-and-place", "grasp": "top", "subject": "s03", "trial": "4"},
        tracker=tracker,
        glove=glove,
        tactile=tactile,
        camera=cam,
        truth_phases=(Phase("reach", 0.0, 0.21), Phase("load", 0.21, 0.3)),
        truth_events=(Event("grasp", 0.21, (0.1, 0.2, 0.3)), Event("release", float("nan"))),
        object_position=np.array([0.35, 0.1, 0.02]),
        source={"tracker": "polhemus.txt", "tracker.units": "in"},
    )


def assert_same(a: np.ndarray | None, b: np.ndarray | None) -> None:
    assert a is not None and b is not None
    assert a.shape == b.shape
    np.testing.assert_array_equal(a, b)  # NaN == NaN here, every other value bit for bit


def test_round_trip_is_lossless_for_every_stream(tmp_path: Path) -> None:
    session = make_session()
    path = tmp_path / "s.mcap"
    write_session_mcap(session, path)
    back = read_session_mcap(path)
    assert back.name == session.name and back.labels == session.labels
    assert back.source == session.source
    for key in ("tracker", "glove", "tactile", "camera"):
        ours, theirs = getattr(session, key), getattr(back, key)
        for field in ours.__dataclass_fields__:
            value = getattr(ours, field)
            if field == "t":
                # Times are integer nanoseconds in MCAP.
                np.testing.assert_allclose(getattr(theirs, field), value, rtol=0, atol=0.6e-9)
            elif isinstance(value, np.ndarray):
                assert_same(getattr(theirs, field), value)
            else:
                assert getattr(theirs, field) == value, field
    assert back.glove is not None and back.glove.raw.dtype.kind == "i"
    assert back.truth_phases == session.truth_phases
    assert back.truth_events[0] == session.truth_events[0]
    assert back.truth_events[1].name == "release" and np.isnan(back.truth_events[1].t)
    assert_same(back.object_position, session.object_position)


def test_second_round_trip_is_exact_including_times(tmp_path: Path) -> None:
    once = read_session_mcap(_written(make_session(1), tmp_path / "a.mcap"))
    twice = read_session_mcap(_written(once, tmp_path / "b.mcap"))
    assert once.tracker is not None and twice.tracker is not None
    assert_same(twice.tracker.t, once.tracker.t)


def _written(session: Session, path: Path, **kwargs: object) -> Path:
    write_session_mcap(session, path, Derived(**kwargs))  # type: ignore[arg-type]
    return path


def test_file_layout_follows_spec(tmp_path: Path) -> None:
    path = _written(make_session(camera=False), tmp_path / "s.mcap")
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        assert reader.get_header().profile == "prehension"
        summary = reader.get_summary()
        assert summary is not None
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        channels = {c.topic: c for c in summary.channels.values()}
        assert channels["/tracker"].metadata["stations"] == ",".join(ROLES)
        assert summary.schemas[channels["/tracker"].schema_id].name == "foxglove.PosesInFrame"
        assert summary.schemas[channels["/tracker"].schema_id].encoding == "jsonschema"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}["session"]
        assert meta["label.task"] == "pick-and-place"
        assert json.loads(meta["truth_phases"])[0] == {"name": "reach", "start": 0.0, "end": 0.21}
        schema, channel, message = next(iter(reader.iter_messages(topics=["/tracker"])))
        body = json.loads(message.data)
        assert body["timestamp"] == {"sec": 0, "nsec": 0} and len(body["poses"]) == 6
        assert set(body["poses"][0]["orientation"]) == {"x", "y", "z", "w"}
        times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
        assert times == sorted(times)  # interleaved in time order


def test_derived_records_round_trip(tmp_path: Path) -> None:
    phases = (Phase("reach", 0.0, 0.8), Phase("lift", 0.8, 1.25))
    posteriors = (
        PosteriorRecord(0.8, 1, {"pick-and-place": 0.45, "pick-and-lift": 0.55}),
        PosteriorRecord(1.25, 2, {"pick-and-place": 0.2, "pick-and-lift": 0.8}),
    )
    path = _written(make_session(), tmp_path / "s.mcap", phases=phases, posteriors=posteriors)
    assert read_derived(path) == (phases, posteriors)
    assert read_derived(_written(make_session(), tmp_path / "plain.mcap")) == ((), ())


def test_glove_without_angles_and_negative_times(tmp_path: Path) -> None:
    session = make_session(2, camera=False, angles=False)
    assert session.glove is not None
    early = GloveStream(session.glove.t - 0.5, session.glove.raw, session.glove.sensor_names)
    path = _written(Session("early", glove=early, tracker=session.tracker), tmp_path / "e.mcap")
    back = read_session_mcap(path)
    assert back.glove is not None and back.glove.angles is None
    np.testing.assert_allclose(back.glove.t, early.t, rtol=0, atol=1e-9)
    assert back.glove.t[0] < 0


def test_foreign_key_order_is_read_by_the_slow_path(tmp_path: Path) -> None:
    """A writer that orders keys differently (or pretty-prints) still reads right."""
    session = make_session(3, camera=False)
    path = _written(session, tmp_path / "s.mcap")
    foreign = tmp_path / "foreign.mcap"
    with open(path, "rb") as src, open(foreign, "wb") as dst:
        reader = make_reader(src)
        writer = Writer(dst)
        writer.start(profile="prehension", library="other")
        summary = reader.get_summary()
        assert summary is not None
        ids = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas[channel.schema_id]
            sid = writer.register_schema(schema.name, schema.encoding, schema.data)
            ids[cid] = writer.register_channel(channel.topic, "json", sid, channel.metadata)
        for _, channel, message in reader.iter_messages():
            body = json.loads(message.data)
            data = json.dumps(body, sort_keys=True, indent=1).encode()
            writer.add_message(ids[channel.id], message.log_time, data, message.publish_time)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        writer.finish()
    back = read_session_mcap(foreign)
    assert back.tracker is not None and session.tracker is not None
    assert_same(back.tracker.orientations, session.tracker.orientations)
    assert back.tactile is not None and session.tactile is not None
    assert_same(back.tactile.pressure_kpa, session.tactile.pressure_kpa)
    assert back.glove is not None and session.glove is not None
    assert_same(back.glove.angles, session.glove.angles)


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    path.write_text("hello, this is not MCAP\n" * 10)
    with pytest.raises(DatasetError, match=r"bad\.mcap: expected an MCAP session file"):
        read_session_mcap(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"nope\.mcap: cannot read"):
        read_session_mcap(tmp_path / "nope.mcap")


@pytest.mark.parametrize("keep", [0.3, 0.7, 0.98])
def test_truncated_file(tmp_path: Path, keep: float) -> None:
    data = _written(make_session(), tmp_path / "s.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(DatasetError, match=r"cut\.mcap: expected an MCAP session file"):
        read_session_mcap(cut)


def test_wrong_profile(tmp_path: Path) -> None:
    path = tmp_path / "ros.mcap"
    with open(path, "wb") as handle:
        writer = Writer(handle)
        writer.start(profile="ros2", library="x")
        writer.finish()
    expected = r"ros\.mcap: field 'header\.profile': expected 'prehension'"
    with pytest.raises(DatasetError, match=expected):
        read_session_mcap(path)


def _single_topic_file(path: Path, topic: str, meta: dict[str, str], body: bytes) -> Path:
    with open(path, "wb") as handle:
        writer = Writer(handle)
        writer.start(profile="prehension", library="x")
        sid = writer.register_schema("x", "jsonschema", b"{}")
        cid = writer.register_channel(topic, "json", sid, meta)
        writer.add_message(cid, 0, body, 0)
        writer.add_metadata("session", {"name": "x"})
        writer.finish()
    return path


@pytest.mark.parametrize(
    ("topic", "meta", "body", "message"),
    [
        (
            "/tracker",
            {"stations": "wrist"},
            b'{"poses": []}',
            r"'/tracker message 0': expected a foxglove\.PosesInFrame .*1 poses",
        ),
        (
            "/tracker",
            {"stations": "wrist"},
            b'{"poses": [{"position": {"x": 1}}]}',
            r"'/tracker message 0': expected a foxglove\.PosesInFrame .*"
            r"missing required field `y` - at `\$\.poses\[0\]\.position`",
        ),
        (
            "/tracker",
            {"stations": "wrist"},
            b'{"poses": [',
            r"'/tracker message 0': expected a foxglove\.PosesInFrame \(JSON",
        ),
        (
            "/glove",
            {"sensor_names": "a,b"},
            b'{"raw": [1.5, 2]}',
            r"'/glove message 0': expected a prehension\.GloveSample .*2 integers",
        ),
        (
            "/glove",
            {"sensor_names": "a,b"},
            b'{"raw": [9223372036854775808, 2]}',
            r"'/glove message 0': expected a prehension\.GloveSample .*"
            r"<= 9223372036854775807 - at `\$\.raw\[0\]`",
        ),
        (
            "/tactile",
            {"sensel_area_m2": "1e-5"},
            b'{"rows": 2, "cols": 2, "pressure_kpa": [1], "total_force_n": 1}',
            r"'/tactile message 0': expected a prehension\.TactileFrame .*4 pressures",
        ),
        (
            "/glove",
            {},
            b'{"raw": []}',
            r"'/glove\.metadata\.sensor_names': expected a channel metadata entry",
        ),
    ],
)
def test_message_not_matching_schema(
    tmp_path: Path, topic: str, meta: dict[str, str], body: bytes, message: str
) -> None:
    path = _single_topic_file(tmp_path / "m.mcap", topic, meta, body)
    with pytest.raises(DatasetError, match=r"m\.mcap: field " + message):
        read_session_mcap(path)


def test_infinite_value_leaves_no_file(tmp_path: Path) -> None:
    session = make_session(camera=False)
    assert session.tactile is not None
    session.tactile.total_force_n[-1] = np.inf
    target = tmp_path / "out.mcap"
    with pytest.raises(DatasetError, match=r"out\.mcap: cannot write session 's03-trial4'"):
        write_session_mcap(session, target)
    assert list(tmp_path.iterdir()) == []


def test_failure_half_way_through_writing_leaves_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out.mcap"
    target.write_bytes(b"previous")
    calls = {"n": 0}
    original = Writer.add_message

    def failing(self: Writer, *args: object, **kwargs: object) -> None:
        calls["n"] += 1
        if calls["n"] > 50:
            raise OSError("disk full")
        original(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Writer, "add_message", failing)
    with pytest.raises(OSError, match="disk full"):
        write_session_mcap(make_session(), target)
    assert target.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["out.mcap"]


def test_non_string_label_is_rejected(tmp_path: Path) -> None:
    session = Session("x", labels={"trial": 4}, tracker=make_session().tracker)  # type: ignore[dict-item]
    with pytest.raises(DatasetError, match=r"field 'label\.trial': expected a string"):
        write_session_mcap(session, tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists()


#: Values that stress an exact JSON number parser: subnormals, extremes, 17-digit
#: mantissas above 2**53, negative zero, integers, powers of ten at the limits
#: of the exact fast paths (10**22, 10**27) and their neighbours.
ADVERSARIAL = np.array([
    0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, 1e-300,
    1.7976931348623157e308, 1e300, 0.1, 0.2, 0.30000000000000004, 1 / 3, -2 / 3,
    9007199254740993.0, 9007199254740992.0, 2.0**63, 2.0**64, 1e15, 1e16, 1e17, 1e22, 1e23,
    123456789.0, -42.0, 7.0, 1e-5, 1e-4, 0.00012345678901234567, 1e-22, 1e-27, 1e-28,
    0.9999999999999999, 1.0000000000000002, 4.35, 2.675, 0.035, 1e21, 1.5e-7,
])


def _bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit (so 0.0 and -0.0 differ), NaN equal to NaN."""
    same = a.view(np.uint64) == b.view(np.uint64)
    return bool((same | (np.isnan(a) & np.isnan(b))).all())


def test_adversarial_floats_round_trip_bit_for_bit(tmp_path: Path) -> None:
    n = 40
    rng = np.random.default_rng(8)
    pool = np.concatenate([ADVERSARIAL, -ADVERSARIAL])
    positions = rng.choice(pool, (n, 2, 3))
    orientations = rng.choice(pool, (n, 2, 4))
    pressure = rng.choice(np.concatenate([pool, np.zeros(40)]), (n, 4, 3))
    session = Session(
        "adversarial", {},
        tracker=TrackerStream(np.arange(n) / 240.0, positions, orientations, ("wrist", "object")),
        tactile=TactileStream(np.arange(n) / 100.0, pressure, rng.choice(pool, n), 1.61e-5),
    )
    back = read_session_mcap(_written(session, tmp_path / "a.mcap"))
    assert back.tracker is not None and back.tactile is not None
    assert _bits_equal(back.tracker.positions, positions)
    assert _bits_equal(back.tracker.orientations, orientations)
    assert _bits_equal(back.tactile.pressure_kpa, pressure)
    assert _bits_equal(back.tactile.total_force_n, session.tactile.total_force_n)  # type: ignore[union-attr]


def test_nan_in_the_bulk_layout_is_read_as_nan(tmp_path: Path) -> None:
    session = make_session(camera=False)
    back = read_session_mcap(_written(session, tmp_path / "s.mcap"))
    assert back.tracker is not None and back.tactile is not None
    assert np.isnan(back.tracker.positions[5, 2]).all()
    blanked = np.isnan(back.tactile.pressure_kpa[:, 0, 1])
    assert blanked.sum() == 32 and not blanked[3]  # frame 3 was zeroed after blanking


def _rewritten(source: Path, target: Path, **writer_options: object) -> Path:
    """``source`` copied record for record by the mcap library's writer with other options."""
    with open(source, "rb") as handle, open(target, "wb") as out:
        reader = make_reader(handle)
        writer = Writer(out, chunk_size=200_000, **writer_options)  # type: ignore[arg-type]
        writer.start(profile=reader.get_header().profile, library="test")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schema_ids:
                schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                               schema.data)
            if channel.id not in channel_ids:
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding,
                    schema_ids[channel.schema_id], dict(channel.metadata))
            writer.add_message(channel_ids[channel.id], message.log_time, message.data,
                               message.publish_time)
        for entry in reader.iter_metadata():
            writer.add_metadata(entry.name, dict(entry.metadata))
        writer.finish()
    return target


@pytest.mark.parametrize(
    "options",
    [{"index_types": 16}, {"index_types": 20}, {"use_chunking": False}, {}],
    ids=["no chunk indexes", "no message indexes", "no chunks", "small chunks"],
)
def test_files_from_other_writer_settings_read_the_same(
    tmp_path: Path, options: dict[str, object]
) -> None:
    from mcap.writer import IndexType

    if "index_types" in options:
        options = {"index_types": IndexType(options["index_types"])}
    # The session metadata record is found through the metadata index, kept in every case.
    session = make_session(camera=False)
    ours = read_session_mcap(_written(session, tmp_path / "a.mcap"))
    back = read_session_mcap(_rewritten(tmp_path / "a.mcap", tmp_path / "b.mcap", **options))
    for key in ("tracker", "glove", "tactile"):
        for field in ("t", "positions", "orientations", "raw", "angles", "pressure_kpa"):
            if hasattr(getattr(ours, key), field):
                assert _bits_equal(np.asarray(getattr(getattr(back, key), field), dtype=float),
                                   np.asarray(getattr(getattr(ours, key), field), dtype=float))


@pytest.mark.parametrize(
    ("box_w", "image_size", "message"),
    [
        (-5.0, (640, 480), r"'/camera/hand message 0': expected a prehension\.HandTrack "
                           r"\(a box of width and height >= 0, found -5\.0 x "),
        (5.0, (-640, 480), r"'/camera/hand\.metadata\.image_size': expected 'w,h', "
                           r"two integers >= 0, found '-640,480'"),
    ],
)
def test_camera_window_or_image_of_negative_size_is_refused(
    tmp_path: Path, box_w: float, image_size: tuple[int, int], message: str
) -> None:
    session = make_session(camera=True)
    assert session.camera is not None
    box = session.camera.box.copy()
    box[:, 2] = box_w  # the writer keeps what it is given; the reader judges it
    camera = dataclasses.replace(session.camera, box=box, image_size=image_size)
    path = tmp_path / "m.mcap"
    write_session_mcap(dataclasses.replace(session, camera=camera), path)
    with pytest.raises(DatasetError, match=r"m\.mcap: field " + message):
        read_session_mcap(path)
