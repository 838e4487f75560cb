"""The summary of a run: ``results.json`` (every figure, with provenance) and
``results.md`` (the same as a table to read)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

from hybrid.output.provenance import git_commit, package_version, to_json


def write_run_results(out_dir: str | os.PathLike, summary: Mapping[str, Any],
                      extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Write ``results.json`` and ``results.md`` into ``out_dir`` and return the results.

    ``summary`` holds the run's ``case``, ``status``, ``time``, ``steps``,
    ``wall_seconds``, ``parameters`` and ``final_diagnostics``; ``extra`` adds the case's
    ``report`` figures or an ``instability`` record."""
    out = Path(out_dir)
    results = {**summary, "version": package_version(), "git_commit": git_commit()}
    results.update(extra or {})
    (out / "results.json").write_text(to_json(results, indent=2) + "\n")
    rows: list[tuple[str, Any]] = [("status", results.get("status")),
                                   ("time", results.get("time")),
                                   ("steps", results.get("steps")),
                                   ("wall seconds", f"{results.get('wall_seconds', 0.0):.3f}")]
    rows += [(f"parameter {k}", v) for k, v in results.get("parameters", {}).items()]
    rows += [(f"final {k}", v) for k, v in results.get("final_diagnostics", {}).items()]
    rows += [(f"report {k}", v) for k, v in results.get("report", {}).items()]
    lines = [f"# {results.get('case')}", "", "| quantity | value |", "|---|---|"]
    lines += [f"| {name} | {value:.6g} |" if isinstance(value, float) else
              f"| {name} | {value} |" for name, value in rows]
    (out / "results.md").write_text("\n".join(lines) + "\n")
    return results
