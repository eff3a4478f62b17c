"""Where a result came from: the package version, the git commit, MuJoCo's version and the
resolved config's hash, recorded in every output (``plan.json``, ``metrics.json``, case, fault
and sweep rows).

Pure standard library: MuJoCo's version is read from the installed distribution's metadata, so
planning still never imports MuJoCo.
"""

from __future__ import annotations

import functools
import hashlib
import json
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from .config import SCHEMA_VERSION, Config, config_to_dict

__all__ = ["provenance", "config_hash"]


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
    ``mujoco_version`` (``None`` when not installed), ``schema_version`` and, with a config,
    ``config_sha256``."""
    from . import __version__

    out: dict[str, Any] = {
        "antislip_version": __version__,
        "git_commit": _git_commit(),
        "mujoco_version": _version("mujoco"),
        "schema_version": SCHEMA_VERSION,
    }
    if cfg is not None:
        out["config_sha256"] = config_hash(cfg)
    return out
