"""Speed-up of the standing-wave SPH-FV case against the commit where the optimisation started.

A ``git worktree`` of ``--start`` (default ``195d51f``) is checked out in a temporary
directory (removed afterwards) and the same timing driver runs with ``PYTHONPATH`` set to
each tree in turn, start first, then the current tree (the working tree of this
repository), back to back in one run: it builds ``standing-wave-fv`` through
``hybrid.cases.registry`` at ``--resolution`` and steps it to ``--t-end`` with
``dt = min(stable_dt, t_end - t)``. Each tree runs once untimed (numba compiles into that
tree's cache), then ``--repeats`` timed runs alternate between the trees; the best is kept.

``results.json``: ``speedup_vs_start`` (start wall over current wall, stepping only),
``start_wall_s``, ``current_wall_s``, ``start_kinetic_energy``, ``current_kinetic_energy``
(E_k at t_end, which should agree closely), ``kinetic_energy_relative_difference``, the
build times and steps; ``speedup.md`` / ``speedup.csv`` (the two side by side),
``speedup.png``. Timings on a shared 2-core machine are noisy.

    python validation/bench_speedup.py --out out/bench_speedup
    python validation/bench_speedup.py --quick --out out/bench_speedup_quick
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

DRIVER = r"""
import json, os, sys, time
# both trees under one OpenMP wait policy, so the ratio is the code's
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import hybrid
from hybrid.cases.registry import get_case
resolution, t_end = int(sys.argv[1]), float(sys.argv[2])
start = time.perf_counter()
model = get_case("standing-wave-fv").build_model({"resolution": resolution})
build = time.perf_counter() - start
# E_k sampled every 0.05 outside the timed stepping, for the accuracy of each tree
times, energies = [float(model.time)], [float(model.diagnostics()["kinetic_energy"])]
wall = 0.0
next_sample = 0.05
while model.time < t_end - 1e-12:
    start = time.perf_counter()
    model.step(min(model.stable_dt(), t_end - model.time))
    wall += time.perf_counter() - start
    if model.time >= next_sample - 1e-12 or model.time >= t_end - 1e-12:
        times.append(float(model.time))
        energies.append(float(model.diagnostics()["kinetic_energy"]))
        next_sample += 0.05
import numba
print(json.dumps({"wall_s": wall, "build_s": build, "steps": int(model.step_count),
                  "time": float(model.time), "times": times, "energies": energies,
                  "kinetic_energy": float(model.diagnostics()["kinetic_energy"]),
                  "package": os.path.dirname(hybrid.__file__),
                  "threads": int(numba.get_num_threads())}))
"""


def _git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout.strip()


def run_driver(tree: Path, resolution: int, t_end: float) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1")
    completed = subprocess.run([sys.executable, "-c", DRIVER, str(resolution), str(t_end)],
                               cwd=tree, env=env, capture_output=True, text=True)
    if completed.returncode != 0:
        raise RuntimeError(f"the timing driver failed in {tree}:\n{completed.stderr[-3000:]}")
    result = json.loads(completed.stdout.strip().splitlines()[-1])
    if Path(result["package"]).resolve() != (tree / "hybrid").resolve():
        raise RuntimeError(f"the driver imported hybrid from {result['package']}, not from {tree}")
    return result


def _kinetic_energy_error(record: dict[str, Any]) -> float:
    """Relative L2 error (%) of E_k/E_k(0) against the linearised reference (Re = 500) over
    the run: a tree is only faster if it is not less accurate."""
    import numpy as np

    from hybrid.solutions.standing_wave import standing_wave_history

    times = np.asarray(record["times"])
    values = np.asarray(record["energies"]) / record["energies"][0]
    reference = standing_wave_history(500.0, times).kinetic_energy
    reference = reference / reference[0]
    return float(100.0 * np.sqrt(np.sum((values - reference) ** 2) / np.sum(reference ** 2)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench_speedup"))
    parser.add_argument("--start", default="195d51f", help="start commit (default 195d51f)")
    parser.add_argument("--resolution", type=int, default=None,
                        help="SPH particles per wavelength (default 50; quick 25)")
    parser.add_argument("--t-end", type=float, default=None,
                        help="simulated time (default 5.0, two periods; quick 1.0)")
    parser.add_argument("--repeats", type=int, default=2, help="timed runs per tree (best kept)")
    parser.add_argument("--quick", action="store_true", help="resolution 25 to t = 1")
    args = parser.parse_args(argv)
    resolution = args.resolution or (25 if args.quick else 50)
    t_end = args.t_end or (1.0 if args.quick else 5.0)
    repeats = 1 if args.quick else args.repeats
    if resolution < 25 or t_end <= 0 or repeats < 1:
        parser.error(f"need --resolution >= 25 (got {resolution}), --t-end > 0 (got {t_end}), "
                     f"--repeats >= 1 (got {repeats})")
    try:
        start_commit = _git("rev-parse", "--verify", f"{args.start}^{{commit}}")
    except subprocess.CalledProcessError:
        parser.error(f"--start = {args.start!r} is not a commit of {ROOT}")
    current_commit = _git("rev-parse", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no", "--", "hybrid"))

    scratch = Path(tempfile.mkdtemp(prefix="hybrid-speedup-"))
    worktree = scratch / "start"
    _git("worktree", "add", "--detach", str(worktree), start_commit)
    try:
        trees = {"start": worktree, "current": ROOT}
        runs: dict[str, list[dict[str, Any]]] = {"start": [], "current": []}
        for label, tree in trees.items():
            print(f"warm-up ({label}: numba cache)", flush=True)
            run_driver(tree, resolution, t_end)
        for _ in range(repeats):
            for label, tree in trees.items():
                runs[label].append(run_driver(tree, resolution, t_end))
                print(f"{label}: {runs[label][-1]['wall_s']:.2f} s, "
                      f"E_k {runs[label][-1]['kinetic_energy']:.8g}", flush=True)
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT,
                       capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
        subprocess.run(["git", "worktree", "prune"], cwd=ROOT, capture_output=True)

    best = {label: min(values, key=lambda r: r["wall_s"]) for label, values in runs.items()}
    start, current = best["start"], best["current"]
    for record in best.values():
        record["ke_error_percent"] = _kinetic_energy_error(record)
    results = {
        "speedup_vs_start": start["wall_s"] / current["wall_s"],
        "start_wall_s": start["wall_s"], "current_wall_s": current["wall_s"],
        "start_kinetic_energy": start["kinetic_energy"],
        "current_kinetic_energy": current["kinetic_energy"],
        "start_ke_error_percent": start["ke_error_percent"],
        "current_ke_error_percent": current["ke_error_percent"],
        "kinetic_energy_relative_difference":
            abs(current["kinetic_energy"] - start["kinetic_energy"]) / abs(start["kinetic_energy"]),
        "start_build_s": start["build_s"], "current_build_s": current["build_s"],
        "start_steps": start["steps"], "current_steps": current["steps"],
        "start_commit": start_commit, "current_commit": current_commit,
        "current_tree_has_uncommitted_changes": dirty,
        "resolution": resolution, "t_end": t_end, "repeats": repeats,
        "threads": current["threads"], "all_runs": runs, "quick": args.quick,
        "note": "stepping wall time, best of the timed runs; shared 2-core machine: noisy",
    }
    out = args.out
    from hybrid.output.tables import write_results, write_table

    write_results(out, results, " ".join(sys.argv))
    rows = [{"tree": label, "commit": (start_commit if label == "start" else current_commit)[:10]
             + ("+" if label == "current" and dirty else ""),
             "wall_s": best[label]["wall_s"], "build_s": best[label]["build_s"],
             "steps": best[label]["steps"], "kinetic_energy": best[label]["kinetic_energy"],
             "ke_error_percent": best[label]["ke_error_percent"],
             "speedup": start["wall_s"] / best[label]["wall_s"]} for label in ("start", "current")]
    write_table(out, "speedup", rows,
                title=f"standing-wave-fv, resolution {resolution}, t_end {t_end:g}: start vs current")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.bar([r["tree"] for r in rows], [r["wall_s"] for r in rows])
    ax.set_ylabel("stepping wall time [s]")
    ax.set_title(f"speed-up {results['speedup_vs_start']:.2f}x")
    fig.tight_layout()
    fig.savefig(out / "speedup.png", dpi=120)
    plt.close(fig)
    print(f"speedup_vs_start = {results['speedup_vs_start']:.3f} (start {start['wall_s']:.2f} s, "
          f"current {current['wall_s']:.2f} s; E_k {start['kinetic_energy']:.8g} vs "
          f"{current['kinetic_energy']:.8g}) -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
