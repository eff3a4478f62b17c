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
