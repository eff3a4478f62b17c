"""Atomic writes: the user's umask, no partial file on failure."""

import os

import pytest

from antislip.io import atomic_write, write_json


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_follow_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        path = write_json(tmp_path / "sub" / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == mode


def test_a_failed_write_leaves_nothing(tmp_path):
    def broken(p):
        p.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        atomic_write(tmp_path / "out.json", broken)
    assert list(tmp_path.iterdir()) == []


def test_a_write_that_fails_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    """A full disk at the end of a run: one line, exit 2, no file."""
    from antislip import io
    from antislip.cli import main

    def full(path, writer):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(io, "atomic_write", full)
    monkeypatch.setattr("antislip.planner.write_npz", lambda *a, **k: full(a[0], None))
    out = tmp_path / "plan"
    rc = main(["plan", "--out", str(out), "--no-plots", "--set", "gait.steps=1"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "No space left on device" in err
    assert not out.exists() or not any(out.iterdir())
