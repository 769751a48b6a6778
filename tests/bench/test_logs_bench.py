"""bench/logs.py runs in its quick smoke mode and prints its figures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.bench
def test_logs_bench_smoke() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "logs.py"), "--smoke"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    for figure in ("bytes/tick", "MB/min", "us/tick", "x real time", "faster than DFReader"):
        assert figure in done.stdout, done.stdout
