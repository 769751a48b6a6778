"""Regenerate the golden run's files under tests/golden/data/, only on purpose.

The golden run (tests/golden/run.py) pins the control core's behaviour: its tick log, truth and
messages must stay byte-identical through refactoring. Run this only when a change is MEANT to
alter the flight (a new controller, a fixed bug), and say so in the commit message.

    PYTHONPATH=. python scripts/regen_golden.py          # compare and report, change nothing
    PYTHONPATH=. python scripts/regen_golden.py --write  # keep the new files

Exit status: 0 when the files are identical (or were written), 1 when they differ and were not.
"""

from __future__ import annotations

import argparse
import gzip
import sys

from tests.golden.run import DATA_DIR, FILE_NAMES, first_difference, golden_path, golden_run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true",
                        help="replace the kept files with this run's (a meant change of behaviour)")
    args = parser.parse_args(argv)
    flown = golden_run().named()
    changed = []
    for name in FILE_NAMES:
        path = golden_path(name)
        kept = gzip.decompress(path.read_bytes()) if path.exists() else None
        if kept == flown[name]:
            print(f"{name}: identical")
            continue
        changed.append(name)
        print(f"{name}: missing" if kept is None else first_difference(name, kept, flown[name]))
    if not changed:
        return 0
    if not args.write:
        print("the golden files differ; rerun with --write if the change of behaviour is meant")
        return 1
    DATA_DIR.mkdir(parents=True, exist_ok=True)
    for name in changed:
        golden_path(name).write_bytes(gzip.compress(flown[name], mtime=0))
        print(f"REGENERATED {golden_path(name)}: the golden run's behaviour changed on purpose; "
              "say why in the commit message")
    return 0


if __name__ == "__main__":
    sys.exit(main())
