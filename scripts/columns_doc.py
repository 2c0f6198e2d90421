"""Write docs/columns.md, the documented table of metrics.csv's columns, from the registry
cellshrink/io/columns.py (``python scripts/columns_doc.py``; ``--check`` only says whether it is
current, exit status 1 if not). tests/io/test_columns.py fails while the file is stale."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cellshrink.io.columns import DOC_PATH, columns_markdown  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that the file is current")
    args = parser.parse_args()
    path = ROOT / DOC_PATH
    text = columns_markdown()
    current = path.is_file() and path.read_text(encoding="utf-8") == text
    if args.check:
        print(f"{DOC_PATH}: {'current' if current else 'stale'}")
        return 0 if current else 1
    if not current:
        path.write_text(text, encoding="utf-8")
    print(f"{'wrote' if not current else 'unchanged:'} {DOC_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
