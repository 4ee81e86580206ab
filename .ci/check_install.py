"""CI: the installed package holds only what its wheel installed (run after `reset` and `reproduce`).

Every file under the install's package folders must be in the distribution's RECORD: a file the package
wrote there at run time (numba's .nbi/.nbc caches were) is left behind by `pip uninstall` and by
`pip install -e .`, and the left-over folder then shadows an editable install as a namespace package.
"""

from __future__ import annotations

import importlib.metadata as md
import sys
from pathlib import Path


def main() -> int:
    dist = md.distribution("dlrhit-gym")
    files = dist.files or []
    recorded = {Path(dist.locate_file(f)).resolve() for f in files}
    if not any(str(f).startswith("dlrhit_gym/") for f in files):
        print("dlrhit-gym is not installed from a wheel (an editable install records no package files)")
        return 1
    root = Path(dist.locate_file("dlrhit_gym")).resolve()
    extra = sorted(p for p in root.rglob("*") if p.is_file() and p.resolve() not in recorded)
    for p in extra:
        print(f"not in the wheel's RECORD: {p}")
    print(f"{'ok  ' if not extra else 'FAIL'} {len(extra)} files under {root} outside the wheel's RECORD")
    return 1 if extra else 0


if __name__ == "__main__":
    sys.exit(main())
