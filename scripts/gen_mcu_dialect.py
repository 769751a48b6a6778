"""Regenerate the MCU link dialect from autopilot/protocol/dialect/reefglider_mcu.xml.

The XML includes minimal.xml (HEARTBEAT and the MAV_* enums the link uses: all of common.xml
made the generated module 1.8 MB, compiled again at every start where no byte-code cache is
written). mavgen resolves includes next to the including file, so the script puts the dialect
XML beside the pymavlink definitions it may include in a temporary directory and runs
pymavlink's mavgen there, MAVLink 2 only.

Usage:
    python scripts/gen_mcu_dialect.py                # rewrite the committed Python module
    python scripts/gen_mcu_dialect.py --check        # exit 1 if the committed module is stale
    python scripts/gen_mcu_dialect.py --c-out DIR    # also write the firmware's C headers to DIR
    python scripts/gen_mcu_dialect.py --wireshark F  # also write a Wireshark Lua dissector to F
"""

from __future__ import annotations

import argparse
import filecmp
import shutil
import sys
import tempfile
from pathlib import Path

import pymavlink
from pymavlink.generator import mavgen, mavparse

ROOT = Path(__file__).resolve().parents[1]
DIALECT_DIR = ROOT / "autopilot" / "protocol" / "dialect"
DIALECT_XML = DIALECT_DIR / "reefglider_mcu.xml"
DIALECT_PY = DIALECT_DIR / "reefglider_mcu.py"
PYMAVLINK_XML_DIR = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"
INCLUDED_XML = ("common.xml", "standard.xml", "minimal.xml")


def _stage_definitions(workdir: Path) -> Path:
    """Copy the dialect XML and the pymavlink definitions it includes into workdir.

    Returns:
        The path of the staged dialect XML.
    """
    for name in INCLUDED_XML:
        shutil.copyfile(PYMAVLINK_XML_DIR / name, workdir / name)
    staged = workdir / DIALECT_XML.name
    shutil.copyfile(DIALECT_XML, staged)
    return staged


def _generate(xml: Path, output: Path, language: str) -> None:
    """Run mavgen on xml for one language; raises SystemExit if mavgen reports failure."""
    opts = mavgen.Opts(
        str(output),
        wire_protocol=mavparse.PROTOCOL_2_0,
        language=language,
        validate=True,
        strict_units=True,
    )
    if not mavgen.mavgen(opts, [str(xml)]):
        raise SystemExit(f"mavgen failed for {xml} ({language})")


def main(argv: list[str] | None = None) -> int:
    """Regenerate the dialect; see the module docstring for the options.

    Returns:
        0 on success, 1 when --check finds the committed module stale.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare only, write nothing")
    parser.add_argument("--c-out", type=Path, help="also write the C headers to this directory")
    parser.add_argument("--wireshark", type=Path, help="also write a Wireshark dissector (.lua)")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        staged = _stage_definitions(workdir)
        generated = workdir / DIALECT_PY.name
        _generate(staged, generated, "Python3")
        if args.check:
            if not DIALECT_PY.exists() or not filecmp.cmp(generated, DIALECT_PY, shallow=False):
                print(f"{DIALECT_PY.relative_to(ROOT)} is stale: run scripts/gen_mcu_dialect.py")
                return 1
            print(f"{DIALECT_PY.relative_to(ROOT)} is up to date")
        else:
            shutil.copyfile(generated, DIALECT_PY)
            print(f"wrote {DIALECT_PY.relative_to(ROOT)}")
        if args.c_out is not None:
            args.c_out.mkdir(parents=True, exist_ok=True)
            _generate(staged, args.c_out, "C")
            print(f"wrote C headers to {args.c_out}")
        if args.wireshark is not None:
            args.wireshark.parent.mkdir(parents=True, exist_ok=True)
            _generate(staged, args.wireshark, "WLua")
            print(f"wrote Wireshark dissector {args.wireshark}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
