"""Tests of the MCAP log writer and reader (estimation.logio)."""

from __future__ import annotations

import dataclasses
import errno
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from logseries import series as _series
from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from estimation.errors import InputError
from estimation.logio import LogWriter, read_log, write_log
from estimation.logio import _logfile as logfile_module
from estimation.logio._cdr import seconds_to_ns
from estimation.logio._layouts import (
    imu_layout,
    mag_layout,
    odom_layout,
    pose_layout,
    raw_layout,
    temperature_layout,
)
from estimation.logio.msgdefs import MSGDEFS


def _assert_bitwise(a: object, b: object) -> None:
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert isinstance(y, np.ndarray), f.name
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            assert x.tobytes() == y.tobytes(), f"{f.name} differs"
        else:
            assert x == y, f.name


def test_round_trip_is_bit_for_bit(tmp_path: Path) -> None:
    imu, raw, mocap, truth = _series()
    t_est = imu.t_s[:100]
    q_est = np.tile([1.0, 0.0, 0.0, 0.0], (100, 1))
    path = write_log(
        tmp_path / "run.mcap",
        imu=imu,
        raw=raw,
        mocap=mocap,
        truth=truth,
        estimates={"ekf": {"t_s": t_est, "q": q_est, "omega_rad_s": np.ones((100, 3))}},
        metadata={"scenario": "unit", "seed": 3, "params": {"a": [1, 2]}},
    )
    assert path.exists() and not Path(str(path) + ".partial").exists()
    log = read_log(path)
    assert log.complete
    _assert_bitwise(imu, log.imu)
    _assert_bitwise(raw, log.raw)
    _assert_bitwise(mocap, log.mocap)
    _assert_bitwise(truth, log.truth)
    est = log.estimates["ekf"]
    np.testing.assert_array_equal(seconds_to_ns(est.t_s), seconds_to_ns(t_est))  # to the ns
    np.testing.assert_array_equal(est.q, q_est)
    assert est.p_w_m is None and est.omega_rad_s is not None
    assert log.run["scenario"] == "unit" and log.run["seed"] == 3
    assert log.run["params"] == {"a": [1, 2]}
    assert "numpy" in log.run["versions"]
    assert log.channels["/imu/data_raw"].count == len(imu)
    assert log.channels["/mocap/pose"].count == len(mocap)  # skipped by the chunk index
    assert log.channels["/mocap/markers"].rate_hz == pytest.approx(250.0, rel=1e-3)
    assert log.channels["/truth/block"].rate_hz == pytest.approx(1000.0)
    # Reading every channel front to back gives the same arrays and measured rates.
    full = read_log(path, all_channels=True)
    for name in ("imu", "raw", "mocap", "truth"):
        _assert_bitwise(getattr(log, name), getattr(full, name))
    assert full.channels["/mocap/pose"].rate_hz == pytest.approx(250.0, rel=1e-3)
    assert full.channels["/truth/odom"].rate_hz == pytest.approx(50.0)


def test_streaming_equals_batch(tmp_path: Path) -> None:
    imu, raw, mocap, truth = _series(n_imu=50, n_mocap=300, n_truth=700)
    with LogWriter(tmp_path / "live.mcap", live=True, truth_block_rows=128) as w:
        for i in range(len(imu)):
            w.write_imu(
                imu.t_s[i],
                imu.gyro_rad_s[i],
                imu.accel_mps2[i],
                mag_T=imu.mag_T[i],
                temp_C=imu.temp_C[i],
                valid=bool(imu.valid[i]),
                saturated=bool(imu.saturated[i]),
            )
            w.write_raw(
                raw.t_s[i],
                int(raw.counter[i]),
                raw.accel_counts[i],
                raw.gyro_counts[i],
                mag_counts=raw.mag_counts[i],
                temp_counts=int(raw.temp_counts[i]),
                flags=int(raw.flags[i]),
                settings=raw.settings,
            )
        for i in range(len(mocap)):
            w.write_mocap(mocap.t_s[i], mocap.p_wm_m[i], mocap.q_wm[i], mocap.markers_w_m[i])
        for i in range(len(truth)):
            row = {
                f.name: getattr(truth, f.name)[i]
                for f in dataclasses.fields(truth)
                if isinstance(getattr(truth, f.name), np.ndarray) and f.name != "t_s"
            }
            w.write_truth(truth.t_s[i], joint_names=truth.joint_names, **row)
    log = read_log(tmp_path / "live.mcap")
    _assert_bitwise(imu, log.imu)
    _assert_bitwise(raw, log.raw)
    _assert_bitwise(mocap, log.mocap)
    _assert_bitwise(truth, log.truth)


@pytest.mark.parametrize(
    ("datatype", "layout", "message"),
    [
        (
            "sensor_msgs/msg/Imu",
            imu_layout("imu"),
            {
                "orientation": [0.1, 0.2, 0.3, 0.9],
                "orientation_covariance": list(np.arange(9.0)),
                "angular_velocity": [1.5, -2.5, 3.5],
                "angular_velocity_covariance": list(np.arange(9.0) + 10),
                "linear_acceleration": [0.1, 9.8, -0.3],
                "linear_acceleration_covariance": list(np.arange(9.0) + 20),
            },
        ),
        (
            "sensor_msgs/msg/MagneticField",
            mag_layout("imu"),
            {"magnetic_field": [2e-5, -1e-6, -4e-5], "magnetic_field_covariance": [0.5] * 9},
        ),
        ("sensor_msgs/msg/Temperature", temperature_layout("imu"), {"temperature": 24.5}),
        (
            "geometry_msgs/msg/PoseStamped",
            pose_layout("mocap"),
            {"position": [1.0, 2.0, 3.0], "orientation": [0.0, 0.0, 0.6, 0.8]},
        ),
        (
            "nav_msgs/msg/Odometry",
            odom_layout("world", "base_link"),
            {
                "position": [1.0, 2.0, 3.0],
                "orientation": [0.0, 0.0, 0.6, 0.8],
                "pose_covariance": list(np.arange(36.0)),
                "linear": [0.4, 0.5, 0.6],
                "angular": [0.7, 0.8, 0.9],
                "twist_covariance": list(np.arange(36.0) * 2),
            },
        ),
        (
            "trotlab_msgs/msg/ImuRaw",
            raw_layout("imu"),
            {
                "t_s": 12.345,
                "counter": 77,
                "accel_counts": [-2048, 5, 2047],
                "gyro_counts": [-32768, 0, 32767],
                "mag_counts": [-4096, 100, 200],
                "temp_counts": -13000,
                "flags": 0x0A09,  # bits above 255 need the uint16 field
                "series_flags": 2,
                "has_counts": 1,
                "has_mag": 1,
                "accel_range_g": 2.0,
                "gyro_range_dps": 2000.0,
                "gyro_dlpf_cfg": 3,
            },
        ),
    ],
)
def test_fixed_layouts_are_byte_identical_to_mcap_ros2(
    datatype: str, layout: object, message: dict
) -> None:
    """Our vectorised CDR equals the reference encoder of mcap-ros2-support, byte for byte."""
    rec = layout.empty(1, np.array([1_700_000_123_000_456_789]))
    for key, value in message.items():
        rec[key] = value
    ours = rec.tobytes()
    encoder = serialize_dynamic(datatype, MSGDEFS[datatype])[datatype]
    header = {
        "stamp": {"sec": 1_700_000_123, "nanosec": 456_789},
        "frame_id": layout.constants["frame_id"][:-1].decode(),
    }
    nested = _nest(datatype, message, header, layout)
    assert encoder(nested) == ours


def _nest(datatype: str, m: dict, header: dict, layout: object) -> dict:
    def v3(v: list) -> dict:
        return {"x": v[0], "y": v[1], "z": v[2]}

    def q4(v: list) -> dict:
        return {"x": v[0], "y": v[1], "z": v[2], "w": v[3]}

    if datatype == "sensor_msgs/msg/Imu":
        return {
            "header": header,
            "orientation": q4(m["orientation"]),
            "orientation_covariance": m["orientation_covariance"],
            "angular_velocity": v3(m["angular_velocity"]),
            "angular_velocity_covariance": m["angular_velocity_covariance"],
            "linear_acceleration": v3(m["linear_acceleration"]),
            "linear_acceleration_covariance": m["linear_acceleration_covariance"],
        }
    if datatype == "sensor_msgs/msg/MagneticField":
        return {
            "header": header,
            "magnetic_field": v3(m["magnetic_field"]),
            "magnetic_field_covariance": m["magnetic_field_covariance"],
        }
    if datatype == "sensor_msgs/msg/Temperature":
        return {"header": header, "temperature": m["temperature"], "variance": 0.0}
    if datatype == "geometry_msgs/msg/PoseStamped":
        return {
            "header": header,
            "pose": {"position": v3(m["position"]), "orientation": q4(m["orientation"])},
        }
    if datatype == "nav_msgs/msg/Odometry":
        return {
            "header": header,
            "child_frame_id": layout.constants["child_frame_id"][:-1].decode(),
            "pose": {
                "pose": {"position": v3(m["position"]), "orientation": q4(m["orientation"])},
                "covariance": m["pose_covariance"],
            },
            "twist": {
                "twist": {"linear": v3(m["linear"]), "angular": v3(m["angular"])},
                "covariance": m["twist_covariance"],
            },
        }
    out = {"header": header, "mag_odr_hz": 0.0, "mag_range_gauss": 0.0, "accel_odr_hz": 0.0}
    out.update({"gyro_odr_hz": 0.0, **m})
    return out


def test_log_opens_in_the_generic_mcap_reader(tmp_path: Path) -> None:
    imu, raw, mocap, truth = _series(n_imu=40, n_mocap=100, n_truth=1500)
    path = write_log(tmp_path / "ref.mcap", imu=imu, raw=raw, mocap=mocap, truth=truth)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts: dict[str, int] = {}
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/imu/data_raw" and counts[channel.topic] == 1:
                assert decoded.header.frame_id == "imu"
                assert decoded.angular_velocity.x == imu.gyro_rad_s[0, 0]
                assert decoded.orientation_covariance[0] == -1.0
            if channel.topic == "/truth/block" and counts[channel.topic] == 1:
                assert decoded.series == "truth" and decoded.columns[0] == "t_s"
                assert decoded.data[0] == truth.t_s[0]
            if channel.topic == "/mocap/pose" and counts[channel.topic] == 1:
                assert decoded.pose.orientation.w == mocap.q_wm[0, 0]
        assert counts["/imu/data_raw"] == len(imu) == counts["/imu/raw"]
        assert counts["/mocap/pose"] == len(mocap)
        assert summary.statistics.message_count == sum(counts.values())
        assert reader.get_header().profile == "ros2"


def test_reads_a_generic_ros2_bag(tmp_path: Path) -> None:
    path = tmp_path / "bag.mcap"
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", MSGDEFS["sensor_msgs/msg/Imu"])
        for i in range(20):
            w.write_message(
                "/camera/imu",
                schema,
                {
                    "header": {
                        "stamp": {"sec": 100 + i // 10, "nanosec": (i % 10) * 100_000_000},
                        "frame_id": "camera_imu_optical_frame" if i % 2 else "imu_link",
                    },
                    "angular_velocity": {"x": 0.1 * i, "y": 0.0, "z": -0.1},
                    "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.8},
                },
                log_time=i * 100_000_000,
            )
        w.finish()
    log = read_log(path)
    assert log.imu is not None and len(log.imu) == 20
    np.testing.assert_allclose(log.imu.gyro_rad_s[:, 0], 0.1 * np.arange(20))
    np.testing.assert_allclose(log.imu.t_s, 100.0 + 0.1 * np.arange(20))
    assert log.raw is None and log.truth is None
    # A foreign bag has no trotlab close record; its intact summary and statistics make it
    # complete (as mcap itself judges a finished file).
    assert log.complete and log.health.summary and not log.health.close_record


def test_generic_bag_marks_invalid_only_when_neither_quantity_is_provided(tmp_path: Path) -> None:
    """REP-145: covariance[0] = -1 means "not provided"; same rule on both decode paths."""
    path = tmp_path / "bag.mcap"
    not_given = [-1.0] + [0.0] * 8
    given = [0.0] * 9
    covs = [(given, given), (not_given, given), (given, not_given), (not_given, not_given)]
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", MSGDEFS["sensor_msgs/msg/Imu"])
        for i, (gyro_cov, accel_cov) in enumerate(covs):
            w.write_message(
                "/imu",
                schema,
                {
                    # Frame ids of different lengths force the generic (slow) decoder.
                    "header": {"stamp": {"sec": 1, "nanosec": i * 1000}, "frame_id": "i" * (i + 1)},
                    "angular_velocity_covariance": gyro_cov,
                    "linear_acceleration_covariance": accel_cov,
                    "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.8},
                },
                log_time=i * 1000,
            )
        w.finish()
    log = read_log(path)
    assert log.imu is not None and log.imu.valid is not None
    np.testing.assert_array_equal(log.imu.valid, [True, True, True, False])


def test_unwritable_path_fails_clearly_and_leaves_nothing(tmp_path: Path) -> None:
    imu, raw, _, _ = _series(n_imu=20)
    with pytest.raises(InputError, match="directory does not exist") as info:
        write_log(tmp_path / "missing" / "run.mcap", imu=imu)
    assert "\n" not in str(info.value)
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    with pytest.raises(InputError):
        write_log(blocker / "run.mcap", imu=imu)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_disk_full_leaves_no_half_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ENOSPC in the middle of a write: InputError, and neither the log nor .partial exists."""
    real_open = open

    class _Full:
        def __init__(self, f: object) -> None:
            self._f = f
            self.written = 0

        def write(self, data: bytes) -> int:
            self.written += len(data)
            if self.written > 20_000:
                raise OSError(errno.ENOSPC, "No space left on device")
            return self._f.write(data)

        def __getattr__(self, name: str) -> object:
            return getattr(self._f, name)

    def fake_open(path: object, mode: str = "r", *args: object, **kw: object) -> object:
        return _Full(real_open(path, mode, *args, **kw))

    monkeypatch.setattr(logfile_module, "open", fake_open, raising=False)
    imu, raw, mocap, truth = _series()
    target = tmp_path / "run.mcap"
    with pytest.raises(InputError, match="No space left on device"):
        write_log(target, imu=imu, raw=raw, mocap=mocap, truth=truth)
    assert list(tmp_path.iterdir()) == []


def test_crash_leaves_a_readable_partial(tmp_path: Path) -> None:
    """A live recorder killed mid-run: the .partial holds every flushed chunk, readable."""
    imu, raw, _, _ = _series(n_imu=3000)
    target = tmp_path / "live.mcap"
    w = LogWriter(target, live=True, metadata={"scenario": "live"})
    for i in range(2000):
        w.write_imu(imu.t_s[i], imu.gyro_rad_s[i], imu.accel_mps2[i])
    w._file.flush()  # what the OS has after the writer's periodic flushes
    crashed = tmp_path / "crashed.mcap.partial"
    shutil.copy(w.partial_path, crashed)  # a snapshot = the file after SIGKILL
    w.close()
    log = read_log(crashed)  # unfinished, not damaged: read as far as it goes
    assert not log.complete and not log.health.damaged
    assert log.health.partial_file and not log.health.summary
    assert log.run["scenario"] == "live"
    n = len(log.imu)
    assert 1000 < n <= 2000  # 16 KiB chunks: at most the open chunk is lost
    np.testing.assert_array_equal(log.imu.gyro_rad_s, imu.gyro_rad_s[:n])
    final = read_log(target)
    assert final.complete and len(final.imu) == 2000


def test_exceptions_and_interrupts_inside_the_context(tmp_path: Path) -> None:
    """An error or Ctrl-C inside ``with LogWriter``: the final name is never created (an older
    file there stays as it was), what was written stays in ``.partial``, marked incomplete
    with the reason, and never carries the clean-close record."""
    imu, _, _, _ = _series(n_imu=30)
    old = tmp_path / "batch.mcap"
    old.write_bytes(b"an older log")
    for live, exc, reason in (
        (False, RuntimeError("boom"), "failed (RuntimeError: boom)"),
        (True, RuntimeError("boom"), "failed (RuntimeError: boom)"),
        (False, KeyboardInterrupt(), "interrupted (KeyboardInterrupt)"),
        (True, SystemExit(143), "stopped (SystemExit 143)"),
    ):
        with pytest.raises(type(exc)):
            with LogWriter(old, live=live) as w:
                w.write_imu_series(imu)
                raise exc
        assert old.read_bytes() == b"an older log"
        partial = tmp_path / "batch.mcap.partial"
        kept = read_log(partial)
        assert len(kept.imu) == 30 and not kept.complete
        assert kept.health.stopped == reason and not kept.health.close_record
        assert "trotlab.close" not in kept.metadata
        assert kept.metadata["trotlab.incomplete"]["message_counts"]["/imu/data_raw"] == 30
        partial.unlink()


def test_an_earlier_partial_is_never_overwritten(tmp_path: Path) -> None:
    """What an interrupted run left in ``.partial`` is recorded data: a new writer refuses
    to start over it (one line, nothing changed)."""
    imu, _, _, _ = _series(n_imu=30)
    partial = tmp_path / "run.mcap.partial"
    partial.write_bytes(b"recorded before")
    with pytest.raises(InputError, match="unfinished log from an earlier run") as info:
        write_log(tmp_path / "run.mcap", imu=imu)
    assert "\n" not in str(info.value)
    assert partial.read_bytes() == b"recorded before"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap.partial"]


def test_bad_files_raise_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        read_log(tmp_path / "nope.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, not an mcap file at all")
    with pytest.raises(InputError, match="not a readable MCAP"):
        read_log(junk)
    with pytest.raises(InputError, match="bad estimator name"):
        with LogWriter(tmp_path / "e.mcap") as w:
            w.write_estimate("a/b", 0.0, [1.0, 0.0, 0.0, 0.0])


def test_sparse_mag_lands_on_its_rows(tmp_path: Path) -> None:
    imu, _, _, _ = _series(n_imu=40)
    with LogWriter(tmp_path / "m.mcap", live=True) as w:
        for i in range(40):
            mag = imu.mag_T[i] if i % 3 == 0 else None  # a new mag sample every third read
            w.write_imu(imu.t_s[i], imu.gyro_rad_s[i], imu.accel_mps2[i], mag_T=mag)
    log = read_log(tmp_path / "m.mcap")
    rows = np.arange(40) % 3 == 0
    np.testing.assert_array_equal(log.imu.mag_T[rows], imu.mag_T[rows])
    assert np.all(np.isnan(log.imu.mag_T[~rows]))
    assert log.imu.temp_C is None


# ---------------------------------------------------------------------------- fast paths
def _block_vs_per_message(uncompressed: bool) -> tuple[bytes, bytes]:
    """The same messages through mcap's per-message add_message and our block method."""
    import io

    from mcap.writer import CompressionType, Writer

    from estimation.logio._mcapfast import BlockWriter

    def build(block: bool) -> bytes:
        rng = np.random.default_rng(5)
        f = io.BytesIO()
        kwargs = {"uncompressed_channels": {1}} if (block and uncompressed) else {}
        cls = BlockWriter if block else Writer
        w = cls(f, chunk_size=4096, compression=CompressionType.LZ4, **kwargs)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("s", "ros2msg", b"x")
        a = w.register_channel("/a", "cdr", sid)
        b = w.register_channel("/b", "cdr", sid)
        w.add_message(b, 5, b"first", 5, 0)  # a chunk already holding a message
        for cid, n, size, seq0 in ((a, 1000, 37, 0), (b, 300, 100, 1), (a, 7, 37, 1000)):
            t = np.sort(rng.integers(0, 10**10, n))
            blob = rng.bytes(n * size)
            if block:
                w.add_message_block(cid, t, blob, seq0)
            else:
                for i in range(n):
                    w.add_message(
                        cid, int(t[i]), blob[i * size : (i + 1) * size], int(t[i]), seq0 + i
                    )
        w.add_metadata("m", {"k": "v"})
        w.finish()
        return f.getvalue()

    return build(False), build(True)


def test_block_writer_writes_the_same_bytes_as_mcap() -> None:
    """Vectorised message records, chunk splits, indexes and statistics: byte-identical."""
    from estimation.logio._mcapfast import BLOCK_PATH

    assert BLOCK_PATH, "mcap's Writer internals changed: the block path falls back (slow)"
    reference, ours = _block_vs_per_message(uncompressed=False)
    assert ours == reference


def test_uncompressed_block_chunks_read_everywhere(tmp_path: Path) -> None:
    """Chunks of only the block channel are stored plain; mcap's reader and ours agree."""
    import io

    from estimation.logio._records import chunk_head, chunk_records, split_chunk

    reference, ours = _block_vs_per_message(uncompressed=True)
    assert ours != reference  # some chunks are stored without compression
    compressions = set()
    messages: list[list[tuple[int, int, bytes]]] = []
    for data in (reference, ours):
        reader = make_reader(io.BytesIO(data))
        messages.append([(c.id, m.log_time, m.data) for _, c, m in reader.iter_messages()])
        summary = reader.get_summary()
        assert summary is not None
        compressions |= {ci.compression for ci in summary.chunk_indexes}
        # Our chunk splitter returns the same payloads as mcap's record parser.
        from mcap.data_stream import ReadDataStream
        from mcap.records import Chunk, Message
        from mcap.stream_reader import breakup_chunk

        f = io.BytesIO(data)
        for ci in summary.chunk_indexes:
            f.seek(ci.chunk_start_offset + 9)
            recs = breakup_chunk(Chunk.read(ReadDataStream(f)))
            theirs = [(r.channel_id, r.log_time, r.data) for r in recs if isinstance(r, Message)]
            records = chunk_records(
                f, chunk_head(f, ci.chunk_start_offset, len(data)), require_crc=True
            )
            for keep in ({1, 2}, {2}):
                content = split_chunk(records, keep)
                assert list(zip(content.channel_ids, content.log_times_ns, strict=True)) == [
                    (c, t) for c, t, _ in theirs
                ]
                for cid in keep:
                    assert content.payloads.get(cid, []) == [d for c, _, d in theirs if c == cid]
    assert messages[0] == messages[1]
    assert compressions == {"lz4", ""}


def test_chunk_splitter_rejects_a_cut_record() -> None:
    from estimation.logio._records import Damaged, split_chunk

    record = b"\x05" + (30).to_bytes(8, "little") + b"\x01\x00" + bytes(28)
    content = split_chunk(record, {1})
    assert content.channel_ids == [1] and content.payloads == {1: [bytes(8)]}
    with pytest.raises(Damaged, match="past the end"):
        split_chunk(record[:-1], {1})


def test_new_raw_flag_bits_round_trip_streaming(tmp_path: Path) -> None:
    """Bits above 255 (retried, reinit, overrun, mag stuck/missing) survive the log."""
    from estimation.types import RAW_FLAGS

    high = [RAW_FLAGS[k] for k in ("retried", "reinit", "accel_overrun", "mag_stuck")]
    flags = [*high, RAW_FLAGS["mag_missing"] | RAW_FLAGS["missing"], 0xFFFF, 0]
    path = tmp_path / "flags.mcap"
    with LogWriter(path, live=True) as w:
        for i, f in enumerate(flags):
            t = 0.01 * (i + 1)
            w.write_imu(t, [0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
            w.write_raw(t, i, [0, 0, 1000], [1, 2, 3], flags=f)
    log = read_log(path)
    assert log.raw is not None and log.raw.flags is not None
    assert log.raw.flags.dtype == np.uint16
    np.testing.assert_array_equal(log.raw.flags, flags)
    assert min(high) > 64 and max(high) > 255  # beyond the first version's uint8 bits
    with pytest.raises(InputError, match="0 … 65535"), LogWriter(tmp_path / "bad.mcap") as w:
        w.write_imu(0.01, [0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
        w.write_raw(0.01, 0, [0, 0, 0], [0, 0, 0], flags=1 << 16)
    assert not (tmp_path / "bad.mcap").exists()


def test_reads_logs_with_the_first_uint8_flags_layout(tmp_path: Path) -> None:
    """A log written before ImuRaw.flags became uint16 still reads (flags as uint16)."""
    from mcap.writer import Writer

    old_def = MSGDEFS["trotlab_msgs/msg/ImuRaw"].replace("uint16 flags ", "uint8 flags  ")
    assert old_def != MSGDEFS["trotlab_msgs/msg/ImuRaw"]
    n = 5
    t_ns = np.arange(1, n + 1) * 20_000_000
    imu_rec = imu_layout("imu").empty(n, t_ns)
    imu_rec["orientation"][:, 3] = 1.0
    imu_rec["orientation_covariance"][:, 0] = -1.0
    imu_rec["linear_acceleration"] = [0.0, 0.0, 9.81]
    raw_rec = raw_layout("imu", "u1").empty(n, t_ns)
    raw_rec["t_s"] = t_ns * 1e-9
    raw_rec["counter"] = np.arange(n)
    raw_rec["flags"] = [1, 8, 16, 64, 127]
    raw_rec["has_counts"] = 1
    path = tmp_path / "old.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="old trotlab")
        s_imu = w.register_schema(
            "sensor_msgs/msg/Imu", "ros2msg", MSGDEFS["sensor_msgs/msg/Imu"].encode()
        )
        s_raw = w.register_schema("trotlab_msgs/msg/ImuRaw", "ros2msg", old_def.encode())
        c_imu = w.register_channel("/imu/data_raw", "cdr", s_imu)
        c_raw = w.register_channel("/imu/raw", "cdr", s_raw)
        for i in range(n):
            lt = int(t_ns[i])
            w.add_message(c_imu, lt, imu_rec[i : i + 1].tobytes(), lt, i)
            w.add_message(c_raw, lt, raw_rec[i : i + 1].tobytes(), lt, i)
        w.finish()
    log = read_log(path)
    assert log.raw is not None and log.raw.flags is not None
    assert log.raw.flags.dtype == np.uint16
    np.testing.assert_array_equal(log.raw.flags, [1, 8, 16, 64, 127])


def test_large_messages_get_their_own_valid_chunks(tmp_path: Path) -> None:
    """Truth blocks above the chunk size are one-message chunks that mcap validates (CRCs)."""
    from mcap.stream_reader import StreamReader

    imu, raw, mocap, truth = _series(n_imu=60, n_mocap=300, n_truth=3000)
    path = write_log(tmp_path / "big.mcap", imu=imu, raw=raw, mocap=mocap, truth=truth)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {c.id: c.topic for c in summary.channels.values()}
        counts: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert summary.statistics.message_count == sum(counts.values())
        assert summary.statistics.chunk_count == len(summary.chunk_indexes)
        for cid, n in summary.statistics.channel_message_counts.items():
            assert counts[topics[cid]] == n
        truth_id = {k for k, t in topics.items() if t == "/truth/block"}
        solo = [ci for ci in summary.chunk_indexes if set(ci.message_index_offsets) == truth_id]
        assert len(solo) == 3 and all(ci.compression == "" for ci in solo)  # 3 × 1000 rows
    with open(path, "rb") as f:  # front to back, CRCs checked, channel before its messages
        seen: set[int] = set()
        for rec in StreamReader(f, validate_crcs=True).records:
            if type(rec).__name__ == "Channel":
                seen.add(rec.id)
            elif type(rec).__name__ == "Message":
                assert rec.channel_id in seen
    streamed = read_log(path, all_channels=True)
    indexed = read_log(path)
    _assert_bitwise(truth, indexed.truth)
    _assert_bitwise(indexed.truth, streamed.truth)
    _assert_bitwise(indexed.mocap, streamed.mocap)


def test_series_block_bytes_equal_mcap_ros2() -> None:
    """The cached SeriesBlock head + raw float64 rows = the reference CDR encoder's bytes."""
    from estimation.logio._encode import series_block_head as _series_block_head

    spec = (("t_s", 1, "f8"), ("p_wb_m", 3, "f8"), ("contacts", 2, "b1"))
    rows = np.random.default_rng(8).normal(size=(7, 6))
    stamp = 1_234_567_890_123
    ours = _series_block_head(stamp, "world", "truth", spec, 7, rows.size) + rows.tobytes()
    encoder = serialize_dynamic(
        "trotlab_msgs/msg/SeriesBlock", MSGDEFS["trotlab_msgs/msg/SeriesBlock"]
    )["trotlab_msgs/msg/SeriesBlock"]
    ref = encoder(
        {
            "header": {"stamp": {"sec": 1234, "nanosec": 567_890_123}, "frame_id": "world"},
            "series": "truth",
            "columns": [c for c, _, _ in spec],
            "widths": [w for _, w, _ in spec],
            "dtypes": [d for _, _, d in spec],
            "rows": 7,
            "data": rows.ravel().tolist(),
        }
    )
    assert ours == bytes(ref)


def test_metadata_json_keeps_the_earlier_bytes_and_carries_a_crc() -> None:
    """The writer's metadata JSON is ``estimation.serialization.dumps_json``: for plain
    metadata the same text the writer produced before (``json.dumps`` with sorted keys and
    numpy values as numbers), NaN as null; the record holds that text's CRC-32, and a
    changed byte is seen."""
    from estimation.logio._metadata import decode_metadata, encode_metadata

    def earlier(value: object) -> str:  # the writer's former fast path, for plain values
        def default(v: object) -> object:
            return v.tolist() if isinstance(v, np.ndarray | np.generic) else str(v)

        return json.dumps(value, sort_keys=True, allow_nan=False, default=default)

    plain = {"a": np.arange(3), "b": np.float32(1.5), "c": {"d": (1, 2)}, "p": Path("x")}
    record = encode_metadata("trotlab.run", plain)
    assert record["json"] == earlier(plain)
    assert decode_metadata("trotlab.run", record) == (
        {"a": [0, 1, 2], "b": 1.5, "c": {"d": [1, 2]}, "p": "x"},
        None,
    )
    odd = encode_metadata(
        "trotlab.run", {"nan": float("nan"), "s": {3}, "arr": np.array([1.0, np.inf])}
    )
    assert json.loads(odd["json"]) == {"arr": [1.0, None], "nan": None, "s": [3]}
    flipped = dict(record, json=record["json"].replace("1.5", "1.6"))
    assert decode_metadata("trotlab.run", flipped) == (None, "CRC mismatch")
    assert decode_metadata("trotlab.ruo", record) == (None, "CRC mismatch")  # name covered
    assert decode_metadata("trotlab.x", {"json": "[1, 2]"}) == ([1, 2], None)  # before the CRC
    assert decode_metadata("trotlab.x", {"jsoo": "[1]"}) == (None, "not a trotlab metadata map")
    assert decode_metadata("theirs", {"k": "v"}) == ({"k": "v"}, None)  # a foreign writer's map


def test_torn_tail_keeps_raw_counts_and_flags(tmp_path: Path) -> None:
    """An unclosed live log often ends with an IMU message whose raw record (written with the
    next sample) never made it to disk; the reader must keep the raw counts, flags and exact
    times of every earlier sample instead of dropping them all."""
    imu, raw, _, _ = _series(n_imu=200)
    w = LogWriter(tmp_path / "torn.mcap", live=True)
    for i in range(len(imu)):
        w.write_imu(
            imu.t_s[i],
            imu.gyro_rad_s[i],
            imu.accel_mps2[i],
            valid=bool(imu.valid[i]),
            saturated=bool(imu.saturated[i]),
        )
        w.write_raw(
            imu.t_s[i], int(raw.counter[i]), raw.accel_counts[i], raw.gyro_counts[i],
            flags=int(raw.flags[i]),
        )  # fmt: skip
    w._pending_raw = None  # the last raw record is lost, as after SIGKILL at a chunk boundary
    w.close()
    log = read_log(tmp_path / "torn.mcap")
    m = len(imu) - 1
    assert len(log.imu) == m and log.raw is not None and len(log.raw) == m
    np.testing.assert_array_equal(log.imu.t_s, imu.t_s[:m])  # exact float64 times
    np.testing.assert_array_equal(log.imu.saturated, imu.saturated[:m])
    np.testing.assert_array_equal(log.imu.valid, imu.valid[:m])
    np.testing.assert_array_equal(log.raw.flags, raw.flags[:m])
    np.testing.assert_array_equal(log.raw.gyro_counts, raw.gyro_counts[:m])


def test_joint_commands_are_standard_joint_states(tmp_path: Path) -> None:
    """``/control/joint_commands``: every servo frame's commanded positions as
    ``sensor_msgs/JointState``, byte-identical to mcap-ros2-support's encoder and decoded by
    its decoder to the commands of ``/control/block``."""
    from estimation.logio._layouts import joint_state_layout
    from estimation.types import ControlSeries

    names = ("FL_hip", "FR_hip", "RL_knee")
    rec = joint_state_layout("base_link", names).empty(1, np.array([1_700_000_123_000_456_789]))
    rec["position"] = [1.0, -2.0, 3.5]
    encoder = serialize_dynamic(
        "sensor_msgs/msg/JointState", MSGDEFS["sensor_msgs/msg/JointState"]
    )["sensor_msgs/msg/JointState"]
    stamp = {"sec": 1_700_000_123, "nanosec": 456_789}
    message = {"header": {"stamp": stamp, "frame_id": "base_link"}, "name": list(names),
               "position": [1.0, -2.0, 3.5], "velocity": [], "effort": []}  # fmt: skip
    assert encoder(message) == rec.tobytes()
    t = np.arange(5) * 0.01
    control = ControlSeries(
        t, np.arange(15.0).reshape(5, 3), np.zeros((5, 4)), np.ones((5, 4)), names
    )
    path = write_log(tmp_path / "c.mcap", control=control)
    decoded = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, msg, ros in reader.iter_decoded_messages(topics=["/control/joint_commands"]):
            decoded.append((msg.log_time, list(ros.name), list(ros.position)))
    assert [d[1] for d in decoded] == [list(names)] * 5
    np.testing.assert_array_equal([d[2] for d in decoded], control.command_rad)
    assert [d[0] for d in decoded] == [int(round(x * 1e9)) for x in t]
