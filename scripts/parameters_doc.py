"""Write docs/parameters.md from the parameter declarations (cellshrink/parameters_doc.py).

    python scripts/parameters_doc.py           # rewrite docs/parameters.md
    python scripts/parameters_doc.py --check   # exit 1 if docs/parameters.md is not current
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's package, not an installed one

from cellshrink.parameters_doc import render  # noqa: E402

TARGET = ROOT / "docs" / "parameters.md"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/parameters.md is not current")
    args = parser.parse_args()
    text = render()
    current = TARGET.read_text(encoding="utf-8") if TARGET.exists() else None
    if args.check:
        if current != text:
            print(f"{TARGET.relative_to(ROOT)} is not current; run: python scripts/parameters_doc.py", file=sys.stderr)
            return 1
        print(f"{TARGET.relative_to(ROOT)} is current")
        return 0
    if current == text:
        print(f"{TARGET.relative_to(ROOT)} unchanged")
    else:
        TARGET.write_text(text, encoding="utf-8")
        print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
