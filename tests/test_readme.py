"""The README's Python example runs (runnable docs)."""

import re
from pathlib import Path


def test_readme_python_example_runs():
    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_every_result_file_the_readme_names_exists():
    root = Path(__file__).parents[1]
    text = (root / "README.md").read_text() + (root / "docs/results/README.md").read_text()
    paths = set(re.findall(r"docs/results/[\w./-]+\.(?:md|png|json|csv|py|sh|mp4)", text))
    assert paths
    missing = [p for p in sorted(paths) if not (root / p).exists()]
    assert not missing, missing


def test_every_command_the_readme_shows_exists():
    from antislip.cli import build_parser

    text = (Path(__file__).parents[1] / "README.md").read_text()
    used = set(re.findall(r"`antislip ([\w-]+)", text))
    sub = build_parser()._subparsers._group_actions[0].choices  # noqa: SLF001
    assert used and used <= set(sub), used - set(sub)


def test_ci_runs_the_readme_test_command_in_an_environment_of_its_own():
    """``.ci/run`` installs from the lock into a venv inside the clone and runs the README's
    test command there (pytest's exit 5, no test collected, fails it through ``set -e``)."""
    root = Path(__file__).parents[1]
    readme = (root / "README.md").read_text()
    ci = (root / ".ci" / "run").read_text()
    block = re.search(r"Tests, the command `.ci/run` calls.*?```bash\n(.*?)```", readme, re.S)
    assert block, "the README names no test command"
    command = block.group(1).strip()
    assert command.startswith("uv run "), command
    assert "set -euo pipefail" in ci
    assert "uv sync --locked" in ci.replace('"$uv"', "uv")
    assert 'UV_PROJECT_ENVIRONMENT="$PWD/.venv"' in ci
    # the same pytest call, in the CI environment (first on PATH there)
    assert command.removeprefix("uv run ") in ci.splitlines(), command
