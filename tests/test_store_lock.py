"""Two processes that fill one cache entry at once take turns (io.store.exclusive_lock),
so the default repertoire is built once, never by two writers into one partial store."""

import subprocess
import sys
from pathlib import Path

CHILD = """
import sys, time
from qcmotion.io.store import exclusive_lock
lock, log, tag = sys.argv[1:4]
with exclusive_lock(lock):
    with open(log, "a") as f:
        f.write(tag + " in\\n"); f.flush()
    time.sleep(0.4)
    with open(log, "a") as f:
        f.write(tag + " out\\n"); f.flush()
"""


def test_two_processes_take_turns(tmp_path: Path):
    lock, log = tmp_path / "sub" / "x.lock", tmp_path / "log.txt"
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(lock), str(log), tag])
             for tag in ("a", "b", "c")]
    assert all(p.wait(timeout=60) == 0 for p in procs)
    lines = log.read_text().split()
    pairs = [(lines[i], lines[i + 1], lines[i + 2], lines[i + 3])
             for i in range(0, len(lines), 4)]
    # each holder writes "in" and "out" with nobody else's line in between
    assert len(pairs) == 3
    assert all(a == c and b == "in" and d == "out" for a, b, c, d in pairs), lines
    assert sorted(p[0] for p in pairs) == ["a", "b", "c"]
