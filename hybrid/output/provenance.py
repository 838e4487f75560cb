"""Where a file came from: package version, git commit, JSON encoding of parameters."""
from __future__ import annotations

import functools
import json
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np


def package_version() -> str:
    from hybrid._version import __version__

    return __version__


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """Commit of the source tree the package is imported from, ``+dirty`` when it has
    uncommitted changes; ``"unknown"`` outside a git checkout. Cached from the module's
    import on."""
    source_dir = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=source_dir, capture_output=True, text=True,
            timeout=5, check=True).stdout.strip()
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=source_dir,
            capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if status else "") if commit else "unknown"


# asked once at import, so a file names the commit its run started from, not one made while
# it ran (git_commit caches its first answer)
git_commit()


def _to_jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _to_jsonable(value.tolist())
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        # JSON has no inf/nan; keep them readable and reversible.
        if math.isnan(number):
            return "nan"
        if math.isinf(number):
            return "inf" if number > 0 else "-inf"
        return number
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, (str, int, bool)):
        return value
    return repr(value)


def to_json(value: Any, **kwargs: Any) -> str:
    """JSON text of parameters or results (numpy scalars and arrays converted, non-finite
    floats written as strings)."""
    return json.dumps(_to_jsonable(value), **kwargs)
