"""docs/tutorial.md runs: its Python blocks, in order, in one namespace, at a small size
(the resolution, the stop time and the run directory replaced)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"
SMALL = {"LAMBDA_OVER_DX": "25", "STOP_TIME": "0.1"}


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def small(block: str, run_dir: Path) -> str:
    replacements = dict(SMALL, RUN_DIR=f"Path({str(run_dir)!r})")
    for name, value in replacements.items():
        block, count = re.subn(rf"^{name} = .*$", f"{name} = {value}", block, flags=re.M)
        assert count <= 1, name
    return block


@pytest.mark.slow
def test_the_tutorial_runs(tmp_path, capsys):
    blocks = python_blocks(TUTORIAL.read_text())
    assert len(blocks) >= 5
    source = [small(block, tmp_path / "run") for block in blocks]
    # the size knobs exist, so the run below is the small one
    for name in (*SMALL, "RUN_DIR"):
        assert re.search(rf"^{name} = ", source[0], flags=re.M), name
    namespace: dict = {}
    for index, block in enumerate(source):
        exec(compile(block, f"{TUTORIAL.name}, block {index + 1}", "exec"), namespace)
    assert namespace["reason"] == "stop_time"
    assert namespace["sim"].time == pytest.approx(0.1)
    # the history's rows land on the output times; snapshots at 0 and past the stop none
    assert namespace["t"] == pytest.approx([0.0, 0.05, 0.1])
    assert [p.name for p in namespace["snapshots"]] == ["snap_00000.h5"]
    assert (tmp_path / "run" / "vtu" / "series.pvd").is_file()
    assert "open in ParaView" in capsys.readouterr().out


def test_the_blocks_are_found():
    text = "intro\n```python\nx = 1\n```\n\n```\nnot python\n```\n```python\ny = 2\n```\n"
    assert python_blocks(text) == ["x = 1\n", "y = 2\n"]
