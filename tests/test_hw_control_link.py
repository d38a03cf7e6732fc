"""The controller → recorder link (hardware.control_link): the datagram format, the receiver's
checks and counters, and ``trotlab record --control-port`` with a fake sender."""

from __future__ import annotations

import math
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from estimation.errors import InputError
from estimation.legged.description import load_robot_description
from estimation.logio import read_log
from hardware.control_link import (
    HEADER,
    ControlReceiver,
    decode_frame,
    encode_frame,
    frames_to_series,
)
from trotlab.cli import main

_DESC = load_robot_description()
_SERVOS = tuple(_DESC.servo_order)
_J, _L = len(_SERVOS), len(_DESC.leg_names)


def _frame(k: int, stamp_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct values per frame: commands, phase in [0, 2π), amplitude."""
    cmd = 0.01 * k + 0.1 * np.arange(_J)
    phase = np.mod(0.3 * k + np.arange(_L) * math.pi / 2, 2 * math.pi)
    amp = np.full(_L, min(1.0, 0.01 * k))
    return cmd, phase, amp


def test_frame_round_trip_is_exact() -> None:
    cmd, phase, amp = _frame(7, 123)
    data = encode_frame(7, 123_456_789, cmd, phase, amp)
    assert len(data) == HEADER.size + 8 * (_J + 2 * _L) == 148
    f = decode_frame(data, _J, _L)
    assert (f.sequence, f.stamp_ns) == (7, 123_456_789)
    np.testing.assert_array_equal(f.command_rad, cmd)
    np.testing.assert_array_equal(f.phase_rad, phase)
    np.testing.assert_array_equal(f.amplitude, amp)


def _put(data: bytes, at: int, value: bytes) -> bytes:
    """``data`` with ``value`` written over its bytes from ``at``."""
    return data[:at] + value + data[at + len(value) :]


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: b"XXXX" + d[4:], "magic"),
        (lambda d: d[:-8], "bytes"),
        (lambda d: _put(d, HEADER.size - 4, (7).to_bytes(2, "little")), "servos"),
        (lambda d: _put(d, HEADER.size, np.float64(np.nan).tobytes()), "finite"),
        (lambda d: _put(d, HEADER.size + 8 * _J, np.float64(7.0).tobytes()), r"\[0, 2π\)"),
    ],
)  # fmt: skip
def test_a_bad_datagram_is_refused_with_its_reason(mutate, match: str) -> None:
    data = encode_frame(1, 10, *_frame(1, 10))
    with pytest.raises(ValueError, match=match) as exc:
        decode_frame(mutate(data), _J, _L)
    assert "\n" not in str(exc.value)


def _send(sock: socket.socket, addr, data: bytes) -> None:
    sock.sendto(data, addr)


def test_receiver_keeps_frames_in_order_and_counts_the_rest() -> None:
    rx = ControlReceiver(_SERVOS, _L)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        addr = rx.address
        assert rx.poll() == []  # nothing waiting: returns at once
        for k, stamp in ((0, 1000), (1, 2000), (4, 5000), (3, 4000), (5, 5000)):
            _send(tx, addr, encode_frame(k, stamp, *_frame(k, stamp)))
        _send(tx, addr, b"hello")
        _send(tx, addr, encode_frame(6, 6000, *_frame(6, 6000)))
        deadline = time.monotonic() + 2.0
        frames = []
        while len(frames) < 4 and time.monotonic() < deadline:
            frames += rx.poll()
            time.sleep(0.005)
        frames += rx.poll()
        assert [f.sequence for f in frames] == [0, 1, 4, 6]
        s = rx.stats
        # 3 is older than 4 (reordered), 5 repeats 4's stamp; 2 and 3 were lost before 4.
        assert (s.received, s.kept, s.malformed, s.out_of_order, s.lost) == (7, 4, 1, 2, 3)
        assert "magic" in s.last_error
        series = frames_to_series(frames, 1000, _SERVOS)
        np.testing.assert_allclose(series.t_s, [0.0, 1e-6, 4e-6, 5e-6])
        np.testing.assert_array_equal(series.command_rad[2], _frame(4, 5000)[0])
    finally:
        tx.close()
        rx.close()


def test_a_port_in_use_is_an_input_error_naming_the_option() -> None:
    first = ControlReceiver(_SERVOS, _L)
    try:
        with pytest.raises(InputError, match="--control-port") as exc:
            ControlReceiver(_SERVOS, _L, port=first.address[1])
        assert "\n" not in str(exc.value)
    finally:
        first.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_record_logs_the_controller_frames_a_fake_sender_sends(tmp_path: Path) -> None:
    """``trotlab record --fake --control-port``: a sender thread plays a controller at 100 Hz
    (host monotonic stamps, now and then a malformed datagram); the log's /control/block holds every
    frame sent during the recording, exactly, on the IMU's clock."""
    port = _free_port()
    out = tmp_path / "rec.mcap"
    sent: dict[int, tuple[int, np.ndarray]] = {}
    stop = threading.Event()

    def controller() -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            k = 0
            while not stop.is_set():
                stamp = time.monotonic_ns()
                cmd, phase, amp = _frame(k, stamp)
                sent[k] = (stamp, cmd)
                tx.sendto(encode_frame(k, stamp, cmd, phase, amp), ("127.0.0.1", port))
                if k % 50 == 25:  # some before the port is bound, most after
                    tx.sendto(b"not a frame", ("127.0.0.1", port))
                k += 1
                time.sleep(0.01)

    thread = threading.Thread(target=controller, daemon=True)
    thread.start()
    try:
        argv = ["record", "--fake", "--duration", "1.0", "--control-port", str(port)]
        assert main([*argv, "-o", str(out), "--quiet"]) == 0
    finally:
        stop.set()
        thread.join(2.0)
    log = read_log(out)
    c = log.control
    assert c is not None and c.servo_names == _SERVOS
    assert len(c) >= 40  # 1 s at 100 Hz, less what a loaded machine's scheduling costs
    assert np.all(np.diff(c.t_s) > 0) and c.t_s[0] >= 0.0
    t0_ns = log.metadata["trotlab.run"]["t0_monotonic_ns"]
    by_stamp = {stamp: cmd for stamp, cmd in sent.values()}
    for t, cmd in zip(c.t_s, c.command_rad, strict=True):
        stamp = t0_ns + round(t * 1e9)
        near = min(by_stamp, key=lambda s: abs(s - stamp))
        assert abs(near - stamp) < 1000  # ns: the float64 seconds of the log
        np.testing.assert_array_equal(cmd, by_stamp[near])
    # The frames fall inside the IMU's span: the same clock.
    assert c.t_s[-1] <= log.imu.t_s[-1] + 0.05
    stats = log.metadata["trotlab.hardware"]["control"]
    assert stats["malformed"] >= 1 and stats["kept"] == len(c) + stats["before_start"]
    assert log.metadata["trotlab.run"]["control_link"]["udp"] == f"127.0.0.1:{port}"
    # The recording is input enough for the legged filter.
    est = tmp_path / "est.mcap"
    assert main(["estimate", str(out), "-o", str(est), "--filter", "legged"]) == 0
    assert read_log(est).estimates["legged"].v_w_mps is not None


def test_record_control_port_is_refused_with_fast(tmp_path: Path, capsys) -> None:
    argv = ["record", "--fake", "--fast", "--control-port", "0", "-o", str(tmp_path / "a.mcap")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--control-port" in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())
