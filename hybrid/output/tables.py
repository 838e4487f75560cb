"""Result files of validation and benchmark scripts: results.json, markdown and CSV tables."""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from hybrid.output.provenance import git_commit, package_version, to_json


def write_results(out_dir: str | os.PathLike, results: Mapping[str, Any],
                  command: str | None = None) -> Path:
    """``out_dir/results.json``: the figures under their names, plus provenance."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    payload = dict(results)
    payload.setdefault("_provenance", {"version": package_version(), "commit": git_commit(),
                                       "command": command})
    path = out / "results.json"
    path.write_text(to_json(payload, indent=2) + "\n")
    return path


def read_results(out_dir: str | os.PathLike) -> dict[str, Any]:
    return json.loads((Path(out_dir) / "results.json").read_text())


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_table(out_dir: str | os.PathLike, name: str, rows: Sequence[Mapping[str, Any]],
                title: str | None = None) -> tuple[Path, Path]:
    """``name.md`` (a markdown table) and ``name.csv`` with the same rows."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    columns: list[str] = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    md = out / f"{name}.md"
    lines = [f"## {title}", ""] if title else []
    lines.append("| " + " | ".join(columns) + " |")
    lines.append("|" + "---|" * len(columns))
    for row in rows:
        lines.append("| " + " | ".join(_cell(row.get(c, "")) for c in columns) + " |")
    md.write_text("\n".join(lines) + "\n")
    path_csv = out / f"{name}.csv"
    with path_csv.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({c: row.get(c, "") for c in columns})
    return md, path_csv


def write_quantities(run_dir: str | os.PathLike, title: str,
                     quantities: Mapping[str, float]) -> Path:
    """``run_dir/report.md``: a title and a table of a case report's quantities."""
    lines = ["| quantity | value |", "|---|---|"]
    lines += [f"| {key} | {value:.6g} |" for key, value in quantities.items()]
    path = Path(run_dir) / "report.md"
    path.write_text(f"# {title}\n\n" + "\n".join(lines) + "\n")
    return path
