"""Where a command's memory goes (issue 14): run ``trotlab ARGV`` in this process while a
thread samples RSS (/proc/self/statm) every 5 ms and prints the main thread's stack each time
RSS reaches a new maximum (by >= STEP_MB, default 20). Not project code.

    STEP_MB=25 python scratch/pipeline_rsswatch.py simulate cheetah_run --duration 1200 -o x.mcap
"""

from __future__ import annotations

import os
import sys
import threading
import time
import traceback

from trotlab.cli import main

STEP_MB = float(os.environ.get("STEP_MB", "20"))
PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 1e6


def watch(main_id: int, stop: threading.Event) -> None:
    best, t0 = 0.0, time.time()
    while not stop.is_set():
        r = rss_mb()
        if r > best + STEP_MB:
            best = r
            frame = sys._current_frames().get(main_id)
            stack = [
                f"{os.path.basename(f.filename)}:{f.lineno}:{f.name}"
                for f in traceback.extract_stack(frame)
            ][-9:]
            line = " <- ".join(reversed(stack))
            print(f"[{time.time() - t0:6.1f}s] rss {r:7.1f} MB  {line}", file=sys.stderr)
        time.sleep(0.005)
    print(f"final max seen {max(best, rss_mb()):.1f}", file=sys.stderr)


if __name__ == "__main__":
    done = threading.Event()
    th = threading.Thread(target=watch, args=(threading.get_ident(), done), daemon=True)
    th.start()
    try:
        code = main(sys.argv[1:])
    finally:
        done.set()
        th.join()
    sys.exit(code)
