"""PlatformIO pre-build script: the MAVLink C headers from the dialect XML, as the CMake build
makes them (scripts/gen_mcu_dialect.py --check --c-out), into .pio/generated/mavlink."""

import os
import subprocess
from pathlib import Path

Import("env")  # noqa: F821  (PlatformIO's SCons global)

FIRMWARE = Path(env.subst("$PROJECT_DIR"))  # noqa: F821
ROOT = FIRMWARE.parent
OUT = FIRMWARE / ".pio" / "generated" / "mavlink"
VENV_PYTHON = ROOT / ".venv" / "bin" / "python"
PYTHON = os.environ.get("REEFGLIDER_PYTHON") or (
    str(VENV_PYTHON) if VENV_PYTHON.exists() else "python3")

subprocess.run([PYTHON, str(ROOT / "scripts" / "gen_mcu_dialect.py"), "--check", "--c-out",
                str(OUT)], check=True, stdout=subprocess.DEVNULL)
