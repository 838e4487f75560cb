"""No module of the package is too big to read through: at most 600 lines each."""
from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "hybrid"
MAX_LINES = 600


def test_no_module_over_600_lines():
    sizes = {path.relative_to(PACKAGE.parent).as_posix(): len(path.read_text().splitlines())
             for path in PACKAGE.rglob("*.py")}
    too_big = {name: n for name, n in sizes.items() if n > MAX_LINES}
    assert sizes and not too_big, f"modules over {MAX_LINES} lines: {too_big}"
