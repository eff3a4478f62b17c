"""Where a result came from: the package version, the git commit, the versions of Python and of
the libraries that shape a number (numpy, scipy, numba, pinocchio, MuJoCo) and the resolved
config's hash, recorded in every output (``plan.json``, ``metrics.json``, case, fault and sweep
rows). ``uv.lock`` fixes those versions for the stored results; a result whose versions differ
from the lock's was made elsewhere.

Pure standard library: the versions are read from the installed distributions' metadata, so
planning still never imports MuJoCo.
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from .config import SCHEMA_VERSION, Config, config_to_dict

__all__ = ["provenance", "config_hash", "VERSIONED"]

#: provenance field -> distribution: the libraries whose version shapes a stored number
VERSIONED = {
    "numpy_version": "numpy",
    "scipy_version": "scipy",
    "numba_version": "numba",
    "pin_version": "pin",
    "mujoco_version": "mujoco",
}


def config_hash(cfg: Config) -> str:
    """SHA-256 (hex) of the resolved config's canonical JSON (sorted keys): two runs with the
    same hash ran the same settings."""
    text = json.dumps(config_to_dict(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@functools.cache
def _git_commit() -> str | None:
    """The commit of the source tree this package runs from (``+dirty`` with local changes);
    ``None`` for an installed wheel or without git."""
    here = Path(__file__).resolve().parent
    try:
        top = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "--show-toplevel"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
        if not top or not (here.is_relative_to(Path(top))):
            return None
        sha = subprocess.run(
            ["git", "-C", top, "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", top, "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return sha + ("+dirty" if dirty else "") if sha else None


@functools.cache
def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def provenance(cfg: Config | None = None) -> dict[str, Any]:
    """The provenance record: ``antislip_version``, ``git_commit`` (``None`` when unknown),
    ``python_version``, the versions in :data:`VERSIONED` (``None`` when not installed),
    ``schema_version`` and, with a config, ``config_sha256``."""
    from . import __version__

    out: dict[str, Any] = {
        "antislip_version": __version__,
        "git_commit": _git_commit(),
        "python_version": platform.python_version(),
        **{field: _version(dist) for field, dist in VERSIONED.items()},
        "schema_version": SCHEMA_VERSION,
    }
    if cfg is not None:
        out["config_sha256"] = config_hash(cfg)
    return out
