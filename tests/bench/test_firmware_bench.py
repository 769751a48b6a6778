"""bench/firmware_mcu.py runs in its smoke mode and prints both factors and their ratio."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.bench
def test_firmware_bench_smoke() -> None:
    done = subprocess.run([sys.executable, str(ROOT / "bench" / "firmware_mcu.py"), "--smoke"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    figure = re.search(r"emulator ([\d.]+)x, firmware ([\d.]+)x; firmware / emulator = "
                       r"([\d.]+) \(load average [\d.]+ [\d.]+ [\d.]+", done.stdout)
    assert figure is not None, done.stdout
    assert all(float(figure[i]) > 0.0 for i in (1, 2, 3))  # figures, never a timed bar
