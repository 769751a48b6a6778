"""bench/inprocess.py runs in its smoke mode, prints both factors and finds the files equal."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.bench
def test_inprocess_bench_smoke() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "inprocess.py"), "--smoke"],
                          capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    pty = re.search(r"pty lockstep: +[\d.]+ x real time \(mean ([\d.]+) x\)", out)
    local = re.search(r"in-process lockstep: +[\d.]+ x real time \(mean ([\d.]+) x\)", out)
    assert pty is not None and local is not None, out
    assert float(pty[1]) > 0.0 and float(local[1]) > 0.0  # figures, not bars
    assert "truth files and tick logs byte-identical across the 2 runs" in out
    assert re.search(r"load average [\d.]+ at the start", out)
