"""``trotlab`` entry point: builds the argument parser from the command modules and maps
errors to exit codes. No estimation or simulation logic lives here."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import select
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from estimation.errors import InputError

from . import __version__

# Command modules under trotlab.commands, in the order they appear in --help.
_COMMAND_MODULES = (
    "demo",
    "simulate",
    "info",
    "estimate",
    "evaluate",
    "calibrate",
    "broad",
    "record",
    "reproduce",
    "render",
    "sweep",
    "tune",
    "closed_loop",
)
# Modules that contribute `trotlab bench TARGET` sub-commands.
_BENCH_MODULES = (
    "bench_sim",
    "bench_log",
    "bench_ekf",
    "bench_legged",
    "bench_record",
    "bench_sweep",
    "bench_memory",
)

EXIT_INPUT_ERROR = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a killed pipe writer
EXIT_TERMINATED = 143  # 128 + SIGTERM


def _input_error(message: str, command: str = "") -> None:
    """Print one ``trotlab: error:`` line (naming the sub-command, if any) and exit 2."""
    where = f"{command}: " if command else ""
    sys.stderr.write(f"trotlab: error: {where}{' '.join(message.split())}\n")
    raise SystemExit(EXIT_INPUT_ERROR)


class _Parser(argparse.ArgumentParser):
    """argparse parser whose errors are one line and exit with code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        _input_error(message, self.prog.removeprefix("trotlab").strip())

    def parse_args(self, args: Any = None, namespace: Any = None) -> argparse.Namespace:  # type: ignore[override]
        """As argparse's, but arguments left over are reported with the sub-command they
        were given to (argparse reports them from the top-level parser)."""
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            names = [getattr(ns, k, None) for k in ("command", "bench_target")]
            command = " ".join(n for n in names if n)
            hint = f" (see 'trotlab {command} --help')" if command else ""
            _input_error(f"unrecognized arguments: {' '.join(extra)}{hint}", command)
        return ns


class Terminated(SystemExit):
    """Raised by the SIGTERM handler: unwinds like Ctrl-C, so an output being written is
    ended as unfinished (its stop reason recorded) and an older one stays."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated(EXIT_TERMINATED)


@contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` while a command runs (main thread only; the
    previous handler comes back afterwards)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _load(name: str):
    full = f"trotlab.commands.{name}"
    if importlib.util.find_spec(full) is None:
        return None
    return importlib.import_module(full)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="trotlab",
        description="State-estimation testbed for the Cheetah-cub quadruped: simulate, record, "
        "estimate, evaluate and reproduce the 2012 BioRob report.",
    )
    parser.add_argument("--version", action="version", version=f"trotlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in _COMMAND_MODULES:
        module = _load(name)
        if module is not None:
            module.register(sub)
    bench = sub.add_parser("bench", help="benchmarks that print measured ratios as JSON")
    bench_sub = bench.add_subparsers(dest="bench_target", required=True, parser_class=_Parser)
    for name in _BENCH_MODULES:
        module = _load(name)
        if module is not None:
            module.register_bench(bench_sub)
    return parser


def _stdout_gone() -> bool:
    """True if stdout's reader has gone away (a pipe whose read end is closed).

    Tells a ``trotlab ... | head`` from a broken pipe inside a command (e.g. a video encoder
    that died), which must not be silenced.
    """
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # stdout replaced by an object (tests)
        return True
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (AttributeError, OSError, ValueError):  # stdout replaced (tests) or already closed
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``trotlab`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit code.

    Exit codes: the handler's (0 on success), 2 for bad input (:class:`InputError` or an
    argparse error, one ``trotlab: error:`` line on stderr), 130 on Ctrl-C, 143 on SIGTERM
    (both unwind: an output being written stays as ``.partial``, an older one untouched),
    141 when the reader of stdout went away (``trotlab ... --json | head``), quietly.
    """
    try:
        with _sigterm_unwinds():
            parser = build_parser()
            args = parser.parse_args(argv)
            code = args.func(args)
            sys.stdout.flush()  # a closed pipe shows up here, not in the interpreter's exit
    except InputError as exc:
        sys.stderr.write(f"trotlab: error: {exc}\n")
        return EXIT_INPUT_ERROR
    except KeyboardInterrupt:
        sys.stderr.write("trotlab: interrupted\n")
        return EXIT_INTERRUPTED
    except Terminated:
        sys.stderr.write("trotlab: terminated\n")
        return EXIT_TERMINATED
    except BrokenPipeError:
        if not _stdout_gone():
            raise
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    return int(code or 0)


if __name__ == "__main__":
    raise SystemExit(main())
