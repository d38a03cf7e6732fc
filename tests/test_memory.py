"""Bounded memory with unchanged numbers (issue 14): the streamed simulation, the block-wise
truth writer, the chunk-by-chunk reader, ``estimate``'s truth copy and ``evaluate``'s partial
truth give the bytes and numbers of the whole-array paths; the structures that bound memory
hold one block at a time. (Peak memory itself is measured by ``trotlab bench memory``.)"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from estimation.evaluation import (
    TRUTH_FIELDS,
    EvaluationOptions,
    evaluate_log,
    truth_fields_at_mount,
)
from estimation.evaluation.log import evaluation_document
from estimation.logio import LogWriter, read_log, read_truth_blocks, write_log
from estimation.logio import topics as T
from estimation.serialization import dumps_json
from estimation.spectral import welch_psd
from estimation.types import TruthSeries
from sim.scenarios import get_scenario, make_request, run_scenario, stream_trot
from sim.sensors import simulate_sensors, simulate_streamed_sensors, write_run_log
from sim.truth import gradient_rows, truth_from_rows
from trotlab.cli import main

SEED, DURATION_S = 3, 2.5


def _stream(block_rows: int = 700, seed: int = SEED, duration_s: float = DURATION_S):
    spec = get_scenario("cheetah_run")
    return stream_trot(make_request(spec, seed, duration_s, None), block_rows=block_rows)


@pytest.fixture(scope="module")
def batch():
    return run_scenario("cheetah_run", seed=SEED, duration_s=DURATION_S)


@pytest.fixture(scope="module")
def streamed():
    result = _stream()
    yield result
    result.spool.close()


def _fields(truth) -> dict[str, np.ndarray]:
    return {k: v for k, v in vars(truth).items() if isinstance(v, np.ndarray)}


# ----------------------------------------------------------------------------- simulation
def test_streamed_run_has_the_batch_truth_and_summary(batch, streamed) -> None:
    """The spool spans several blocks (700 rows, not a whole number of them in 2.5 s) and
    still holds the same rows; the summary is the same to the last bit."""
    spool = streamed.spool
    assert len(spool) == len(batch.truth) and len(spool) > 3 * spool.block_rows
    rows = np.concatenate([b.copy() for b in spool.raw_blocks()])
    whole = truth_from_rows(streamed.world, rows)
    for name, value in _fields(batch.truth).items():
        np.testing.assert_array_equal(getattr(whole, name), value, err_msg=name)
    assert json.dumps(streamed.summary, sort_keys=True) == json.dumps(batch.summary, sort_keys=True)


def test_spool_columns_and_rows_equal_the_truth(batch, streamed) -> None:
    cols = streamed.spool.columns("q_ws", "imu_gyro_s_rad_s")
    np.testing.assert_array_equal(cols.t_s, batch.truth.t_s)
    np.testing.assert_array_equal(cols.q_ws, batch.truth.q_ws)
    np.testing.assert_array_equal(cols.imu_gyro_s_rad_s, batch.truth.imu_gyro_s_rad_s)
    rows = np.array([len(batch.truth) - 1, 0, 1500, 701, 699, 700])
    got = streamed.spool.rows_of("p_wb_m")
    np.testing.assert_array_equal(got[rows], batch.truth.p_wb_m[rows])
    np.testing.assert_array_equal(got[0], batch.truth.p_wb_m[0])
    with pytest.raises(IndexError):
        got[np.array([len(batch.truth)])]


def test_spool_holds_one_block_in_memory(streamed) -> None:
    """Structure, not RSS: the rows in memory are one block; the rest is in the file."""
    spool = streamed.spool
    assert spool.rows.shape == (spool.block_rows, streamed.world.nsensordata)
    assert spool.count == 0 and spool.total == len(spool)
    sizes = {len(b) for b in spool.raw_blocks()}
    assert max(sizes) == spool.block_rows


def test_streamed_log_bytes_equal_the_batch_log(batch, streamed, tmp_path: Path) -> None:
    """Same seed, same bytes: the streamed path writes the file the whole-array path writes."""
    a = write_run_log(tmp_path / "batch.mcap", batch, simulate_sensors(batch))
    b = write_run_log(tmp_path / "streamed.mcap", streamed, simulate_streamed_sensors(streamed))
    assert a.read_bytes() == b.read_bytes()


def test_streamed_rigid_run_has_the_batch_summary_and_log(tmp_path: Path) -> None:
    """The rigid mount (no ``mount_*`` truth) streams to the batch numbers and bytes too."""
    spec = get_scenario("cheetah_run")
    request = make_request(spec, SEED, 1.6, None, "rigid")
    batch = spec.run(request)
    result = stream_trot(request, block_rows=500)
    try:
        assert result.summary == batch.summary and result.summary["model_variant"] == "rigid"
        assert batch.truth.mount_q_ws is None
        a = write_run_log(tmp_path / "batch.mcap", batch, simulate_sensors(batch))
        b = write_run_log(tmp_path / "streamed.mcap", result, simulate_streamed_sensors(result))
    finally:
        result.spool.close()
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("uniform", [True, False])
def test_gradient_rows_of_blocks_are_numpys_gradient_of_the_whole(uniform: bool) -> None:
    """Blocks with their neighbour rows give np.gradient of the whole series bit for bit,
    also where a block's own steps are all equal and the series' are not (float clock
    times within one binade) and the reverse."""
    rng = np.random.default_rng(7)
    n = 2400
    if uniform:
        t = np.arange(n) * 0.25
    else:
        t = np.empty(n)
        t[0] = 0.9
        for k in range(1, n):
            t[k] = t[k - 1] + 0.001  # steps change at the binades 1 s and 2 s
    x = rng.standard_normal((n, 3))
    whole = np.gradient(x, t, axis=0)
    steps = np.diff(t)
    flag = bool(np.all(steps == steps[0]))
    assert flag is uniform
    for size in (1, 2, 7, 300, 1000, n):
        parts, i0 = [], 0
        while i0 < n:
            i1 = min(n, i0 + size)
            lo, hi = max(0, i0 - 1), min(n, i1 + 1)
            parts.append(gradient_rows(x[lo:hi], t[lo:hi], flag, lo < i0, hi > i1))
            i0 = i1
        np.testing.assert_array_equal(np.concatenate(parts), whole, err_msg=str(size))


def test_simulate_twice_same_seed_same_bytes(tmp_path: Path, capsys) -> None:
    outs = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    for out in outs:
        assert (
            main(["simulate", "cheetah_run", "--seed", "5", "--duration", "1.5", "-o", str(out)])
            == 0
        )
    capsys.readouterr()
    assert outs[0].read_bytes() == outs[1].read_bytes()


def test_welch_psd_is_scipys_welch_bit_for_bit() -> None:
    rng = np.random.default_rng(4)
    cases = [(20000, 400, 3200, 50_000), (5000, 4000, None, 10_000), (3001, 64, 100, 2_000)]
    for n, nper, nfft, budget in [*cases, (800, 800, 1600, 16 * 2**20)]:
        x = rng.standard_normal(n) + 0.2
        f0, p0 = signal.welch(x, fs=1000.0, nperseg=nper, nfft=nfft)
        f1, p1 = welch_psd(x, 1000.0, nper, nfft, max_bytes=budget)
        np.testing.assert_array_equal(f1, f0)
        np.testing.assert_array_equal(p1, p0)
    with pytest.raises(ValueError):
        welch_psd(np.zeros(10), 1.0, 64)


# ------------------------------------------------------------------------------- writer
def _blocks(truth: TruthSeries, sizes: list[int]) -> list[TruthSeries]:
    out, i0 = [], 0
    for k in sizes:
        out.append(
            dataclasses.replace(truth, **{n: v[i0 : i0 + k] for n, v in _fields(truth).items()})
        )
        i0 += k
    return out


def test_truth_blocks_write_the_bytes_of_the_whole_truth(batch, tmp_path: Path) -> None:
    truth = batch.truth
    n = len(truth)
    sizes = [333, 1000, 1, 998] + [n - 2332]
    a = write_log(tmp_path / "whole.mcap", truth=truth, metadata={"versions": {}})
    parts = _blocks(truth, sizes)
    b = write_log(
        tmp_path / "blocks.mcap", truth_blocks=lambda: iter(parts), metadata={"versions": {}}
    )
    assert a.read_bytes() == b.read_bytes()


def test_truth_blocks_are_written_as_they_come(batch, tmp_path: Path) -> None:
    """The writer consumes the blocks one at a time: when block k is asked for, the rows of
    the blocks before it (minus fewer than one message's worth) are already in the file."""
    truth = batch.truth
    parts = _blocks(truth, [500] * (len(truth) // 500))
    seen: list[tuple[int, int]] = []
    with LogWriter(tmp_path / "lazy.mcap", metadata={"versions": {}}) as w:

        def gen():
            for k, p in enumerate(parts):
                seen.append((k, w.message_counts.get(T.TRUTH_BLOCK, 0)))
                yield p

        w.write_truth_blocks(gen)
    first_pass = seen[: len(parts)]
    for k, written in first_pass:
        assert written == (k * 500) // w.truth_block_rows  # every whole message so far
    assert len(seen) == 2 * len(parts)  # the second pass (/truth/odom) reads them again


# ------------------------------------------------------------------------------- reader
def test_partial_truth_and_truth_blocks_equal_the_full_read(cheetah_log: Path) -> None:
    full = read_log(cheetah_log)
    part = read_log(cheetah_log, truth_fields=("q_ws",))
    np.testing.assert_array_equal(part.truth.t_s, full.truth.t_s)
    np.testing.assert_array_equal(part.truth.q_ws, full.truth.q_ws)
    assert part.truth.q_wb is None and part.truth.joint_pos_rad is None
    assert repr(part.channels) == repr(full.channels)  # (NaN rates of the viewer copies)
    blocks = list(read_truth_blocks(cheetah_log, full.truth.joint_names))
    assert len(blocks) == full.channels[T.TRUTH_BLOCK].count
    for name, value in _fields(full.truth).items():
        joined = np.concatenate([getattr(b, name) for b in blocks])
        np.testing.assert_array_equal(joined, value, err_msg=name)


def test_reader_keeps_no_block_payloads(cheetah_log: Path, monkeypatch) -> None:
    """Structure: the SeriesBlock channels are decoded as their chunks are read; only the
    first payload (for its frame) stays."""
    import estimation.logio.reader as reader

    kept = {}
    original = reader._channel_data

    def spy(facts, payloads, blocks):
        out = original(facts, payloads, blocks)
        kept.update({c.topic: len(c.data) for c in out.values()})
        return out

    monkeypatch.setattr(reader, "_channel_data", spy)
    log = read_log(cheetah_log)
    assert kept[T.TRUTH_BLOCK] == 1 and kept[T.MOCAP_MARKERS] == 1
    assert log.channels[T.TRUTH_BLOCK].count > 1 and len(log.truth) > 1000


def test_evaluate_on_the_partial_truth_scores_the_same(
    cheetah_log: Path, tmp_path: Path, capsys
) -> None:
    """``evaluate`` reads only :data:`TRUTH_FIELDS` and no MoCap; the scores are those of the
    whole log."""
    est = tmp_path / "est.mcap"
    assert main(["estimate", str(cheetah_log), "-o", str(est), "--filter", "ekf,gyro,legged"]) == 0
    opts = EvaluationOptions()

    def doc(log) -> dict:
        return json.loads(dumps_json(evaluation_document(evaluate_log(log, opts))))

    full = doc(read_log(est))
    assert doc(read_log(est, truth_fields=TRUTH_FIELDS)) == full
    # At the mount (a Velcro board): the board's own acceleration and velocity are not read.
    at_mount = read_log(est, truth_fields=truth_fields_at_mount)
    assert at_mount.truth.mount_q_ws is not None and at_mount.truth.imu_v_w_mps is None
    assert at_mount.truth.imu_specific_force_s_mps2 is None
    assert doc(at_mount) == full
    assert truth_fields_at_mount({"t_s", "q_ws", "q_wb"}) == TRUTH_FIELDS  # rigid: the board
    capsys.readouterr()
    assert main(["evaluate", str(est), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["estimates"] == full["estimates"] and cli["reference"] == full["reference"]


# ----------------------------------------------------------------------------- estimate
def test_streaming_estimate_equals_the_whole_log_path(
    cheetah_log: Path, tmp_path: Path, capsys
) -> None:
    """``estimate`` copies the truth block by block; its output is the file the whole-array
    path (read everything, write everything) gives."""
    out = tmp_path / "streamed.mcap"
    assert main(["estimate", str(cheetah_log), "-o", str(out), "--filter", "ekf,legged"]) == 0
    capsys.readouterr()
    from trotlab.commands.estimate import parse_filters, run_estimators

    log = read_log(cheetah_log)
    assert log.control is not None  # the controller's channel is copied too
    new, infos = run_estimators(log, parse_filters("ekf,legged"), "broad", str(cheetah_log))
    meta = dict(log.run)
    meta["estimates"] = {**dict(meta.get("estimates", {})), **infos}
    ref = write_log(tmp_path / "whole.mcap", imu=log.imu, raw=log.raw, mocap=log.mocap,
                    truth=log.truth, control=log.control, estimates=new,
                    metadata=meta)  # fmt: skip
    assert out.read_bytes() == ref.read_bytes()


# ------------------------------------------------------------- bounded temporaries (wave 3)
def _block_message(rows: np.ndarray, flags: np.ndarray) -> bytes:
    from estimation.logio._encode import series_block_head

    spec = (("t_s", 1, "f8"), ("x", 3, "f8"), ("n", 1, "i4"), ("ok", 1, "b1"))
    data = np.concatenate([rows, flags[:, None]], axis=1)
    head = series_block_head(0, "world", "test", spec, len(data), data.size)
    return head + np.ascontiguousarray(data, "<f8").tobytes()


@pytest.mark.parametrize("messages", [0, 3, 40])
def test_block_columns_fill_one_array_per_column(messages: int) -> None:
    """Rows decoded into per-column arrays (sized from the message count, grown by doubling
    without one or when a message is longer than the first) equal the concatenation."""
    from estimation.logio._decode_series import BlockColumns

    rng = np.random.default_rng(2)
    sizes = [5, 5, 5, 9, 1, 0, 5]
    parts = [rng.integers(-3, 4, size=(m, 5)).astype(float) for m in sizes]
    flags = [rng.integers(0, 2, size=m).astype(float) for m in sizes]
    acc = BlockColumns("/test", None, messages)
    for rows, f in zip(parts, flags, strict=True):
        acc.add(_block_message(rows, f))
    whole, ok = np.concatenate(parts), np.concatenate(flags)
    cols = acc.columns()
    np.testing.assert_array_equal(cols["t_s"], whole[:, :1])
    np.testing.assert_array_equal(cols["x"], whole[:, 1:4])
    assert cols["n"].dtype == np.int32 and cols["ok"].dtype == np.bool_
    np.testing.assert_array_equal(cols["n"][:, 0], whole[:, 4].astype(np.int32))
    np.testing.assert_array_equal(cols["ok"][:, 0], ok != 0.0)
    kept = BlockColumns("/test", frozenset({"x"}), messages)
    for rows, f in zip(parts, flags, strict=True):
        kept.add(_block_message(rows, f))
    assert set(kept.columns()) == {"t_s", "x"}


def test_spooled_field_reads_only_the_blocks_it_needs(batch, streamed, monkeypatch) -> None:
    spool = streamed.spool
    reads: list[int] = []
    real = spool.read_rows

    def counted(start: int, count: int):
        reads.append(start // spool.block_rows)
        return real(start, count)

    monkeypatch.setattr(spool, "read_rows", counted)
    rows = np.array([1405, 1399, 1400, 2])
    np.testing.assert_array_equal(spool.rows_of("q_wb")[rows], batch.truth.q_wb[rows])
    assert sorted(reads) == [0, 1, 2]  # blocks of 700 rows: 2 → 0, 1399 → 1, 1400/1405 → 2


def _lin(t: np.ndarray, tk: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t, tk, x[:, i]) for i in range(x.shape[1])], 1)


def test_truth_reference_equals_the_whole_series_interpolation(batch) -> None:
    """Interpolating in the rows around the sample times only gives the numbers of the
    whole physics-rate series, bit for bit (board and mount, log mounting, times outside)."""
    from estimation.alignment import slerp
    from estimation.conventions import GRAVITY_W, quat_mul, quat_rotate_inverse
    from estimation.evaluation import truth_reference

    tr = batch.truth
    t = np.concatenate([[-0.3], np.arange(0.0, DURATION_S + 0.2, 0.02) + 0.0037, [tr.t_s[-1]]])
    q_bs = np.array([0.70, 0.01, -0.02, 0.71])
    q_bs /= np.linalg.norm(q_bs)
    for at, q_pt, f_pt, v_pt in (
        ("mount", tr.mount_q_ws, tr.mount_specific_force_s_mps2, tr.mount_v_w_mps),
        ("board", tr.q_ws, tr.imu_specific_force_s_mps2, tr.imu_v_w_mps),
    ):
        got = truth_reference(tr, t, delay_s=0.011, q_bs=q_bs, at=at)
        tq = t - 0.011
        tc = np.clip(tq, tr.t_s[0], tr.t_s[-1])
        a = f_pt + quat_rotate_inverse(q_pt, GRAVITY_W)
        np.testing.assert_array_equal(got.q_ws, slerp(tr.t_s, quat_mul(tr.q_wb, q_bs), tc))
        np.testing.assert_array_equal(got.accel_s_mps2, _lin(tq, tr.t_s, a))
        v_s = quat_rotate_inverse(slerp(tr.t_s, q_pt, tc), _lin(tq, tr.t_s, v_pt))
        np.testing.assert_array_equal(got.v_s_mps, v_s)


def test_blockwise_rates_and_columnwise_lowpass_are_the_whole_array_numbers(
    batch, monkeypatch
) -> None:
    import estimation.alignment.resample as resample
    from estimation.signal import butter_lowpass

    tr = batch.truth
    whole = resample.body_rates_from_quat(tr.t_s, tr.q_ws)
    monkeypatch.setattr(resample, "_RATE_BLOCK_ROWS", 333)
    np.testing.assert_array_equal(resample.body_rates_from_quat(tr.t_s, tr.q_ws), whole)
    sos = signal.butter(4, 18.0, fs=1000.0, output="sos")
    x = tr.imu_specific_force_s_mps2
    ref = signal.sosfiltfilt(sos, x, axis=0, padlen=15)  # butter_lowpass: 3 (2 sections + 1)
    np.testing.assert_array_equal(butter_lowpass(x, 1000.0, 18.0, 4), ref)


def test_mocap_written_in_parts_gives_the_same_bytes(batch, tmp_path: Path, monkeypatch) -> None:
    """``write_mocap_series`` encodes a few frames at a time: the same file as in one go."""
    import estimation.logio.writer as writer

    mocap = simulate_sensors(batch).mocap.mocap
    paths = [tmp_path / "whole.mcap", tmp_path / "parts.mcap"]
    for path, frames in zip(paths, (10**9, 300), strict=True):
        monkeypatch.setattr(writer, "_MOCAP_PART_FRAMES", frames)
        write_log(path, mocap=mocap, metadata={"seed": SEED})
    assert len(mocap) > 2 * 250 and paths[0].read_bytes() == paths[1].read_bytes()


def test_spooled_field_as_an_array_is_the_whole_column(batch, streamed) -> None:
    """A spooled field is made whole only where an expression needs it (the IMU chain's
    ``column @ rotation``): the same array, and the same product."""
    field = streamed.spool.rows_of("imu_gyro_s_rad_s")
    np.testing.assert_array_equal(np.asarray(field), batch.truth.imu_gyro_s_rad_s)
    r = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(field @ r, batch.truth.imu_gyro_s_rad_s @ r)
    np.testing.assert_array_equal(field[3:9], batch.truth.imu_gyro_s_rad_s[3:9])
