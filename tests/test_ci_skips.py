"""Under CI a test that would skip fails (``tests/conftest.py``), so a missing system package
(a GL backend, a browser) cannot pass unseen; elsewhere a skip stays a skip."""

from pathlib import Path

import pytest

CONFTEST = (Path(__file__).parent / "conftest.py").read_text()
INNER = """
import pytest

pytest.importorskip("{missing}")  # only in the module that skips whole


def test_skips():
    pytest.skip("no GL backend")
"""


@pytest.mark.parametrize(("ci", "failed"), [("1", True), ("true", True), ("", False), ("0", False)])
def test_a_skip_fails_only_under_ci(pytester, monkeypatch, ci, failed):
    monkeypatch.setenv("CI", ci)
    pytester.makeconftest(CONFTEST)
    pytester.makepyfile(
        test_runtime=INNER.replace('pytest.importorskip("{missing}")', ""),
        test_collect=INNER.format(missing="antislip_no_such_module"),
    )
    res = pytester.runpytest_subprocess(
        "-p", "no:cacheprovider", "-p", "no:xdist", "--continue-on-collection-errors"
    )
    if failed:
        res.assert_outcomes(failed=1, errors=1)
        res.stdout.fnmatch_lines(["*skipped under CI*no GL backend*"])
    else:
        res.assert_outcomes(skipped=2)
