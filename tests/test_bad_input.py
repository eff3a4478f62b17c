"""Every bad input, answered in one line: a property test over every config key and the CLI.

Each example runs ``antislip.cli.main`` in-process with one bad value (by ``--set`` or in a
config file) or one bad argument, and asserts exit code 2, exactly one line on stderr naming the
key, and nothing left in ``--out``. New keys join automatically (they are read from the config
dataclasses), so later issues keep this passing as they add keys.
"""

from __future__ import annotations

import dataclasses
import math
import os
import typing
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip.cli import main
from antislip.config import Config


def _leaves(cls: type, prefix: str = "") -> list[tuple[str, dataclasses.Field]]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out += _leaves(hints[f.name], f"{prefix}{f.name}.")
        else:
            out.append((f"{prefix}{f.name}", f))
    return out


LEAVES = _leaves(Config)
KEYS = [k for k, _ in LEAVES]
FIELDS = dict(LEAVES)

#: Words YAML reads as booleans or null, which would be valid for some keys.
_WORDS = st.text(alphabet="abcdgkmqrz", min_size=1, max_size=6).map(lambda s: "q" + s)
_NUMBER_RULES = {"positive", "nonneg", "fraction01", "fraction_open", "number"}


def _bad_number(f: dataclasses.Field, integer: bool = False) -> st.SearchStrategy:
    rule, lo, hi = f.metadata["rule"], f.metadata.get("lo"), f.metadata.get("hi")
    bad = [_WORDS, st.just(True), st.lists(st.integers(0, 3), min_size=1, max_size=3)]
    bad.append(st.sampled_from([math.nan, math.inf, -math.inf]))
    if rule in ("positive", "positive_int"):
        bad.append(st.floats(-1e6, 0.0) if not integer else st.integers(-(10**6), 0))
    if rule in ("nonneg", "nonneg_int"):
        bad.append(st.floats(-1e6, -1e-9) if not integer else st.integers(-(10**6), -1))
    if rule == "fraction01":
        bad.append(st.one_of(st.floats(1.0001, 1e6), st.floats(-1e6, -1e-6)))
    if rule == "fraction_open":
        bad.append(st.one_of(st.floats(1.0, 1e6), st.floats(-1e6, 0.0)))
    if hi is not None:
        bad.append(
            st.integers(int(hi) + 1, int(hi) * 100 + 2)
            if integer
            else st.floats(hi * 1.001 + 1e-9, hi * 1e12 + 1.0)
        )
    if lo is not None and lo > 0 and not integer:
        bad.append(st.floats(lo * 1e-6, lo * 0.999))
    if lo is not None and lo < 0 and not integer:  # a signed number below its bound
        bad.append(st.floats(lo * 1e12 - 1.0, lo * 1.001))
    if integer:
        bad.append(st.floats(0.1, 0.9))  # not a whole number
    return st.one_of(bad)


def bad_value(key: str) -> st.SearchStrategy:
    """Values that break ``key``'s own rule (whatever the other keys hold)."""
    f = FIELDS[key]
    rule = f.metadata["rule"]
    hi = f.metadata.get("hi")
    if rule in _NUMBER_RULES:
        return _bad_number(f)
    if rule in ("positive_int", "nonneg_int"):
        return _bad_number(f, integer=True)
    if rule == "cycle":
        return st.one_of(_WORDS, st.floats(-10, 0), st.floats(10.001, 1e12), st.just(math.nan))
    if rule == "choice":
        return st.one_of(_WORDS, st.integers(), st.just([1]))
    if rule == "bool":
        return st.one_of(st.integers(), _WORDS, st.floats(0.1, 9))
    if rule == "bool_auto":  # true, false or "auto"
        return st.one_of(st.integers(), _WORDS, st.floats(0.1, 9))  # _WORDS are never "auto"
    if rule == "schema":
        return st.one_of(st.integers(2, 99), _WORDS, st.just(0.5))
    if rule == "path":  # not a string, or a file that is not there
        return st.one_of(st.integers(), st.lists(_WORDS, min_size=1, max_size=2), _WORDS)
    if rule == "name":  # not a name, or a name with no description to look it up in
        return st.one_of(st.integers(), st.just("bad name!"), _WORDS)
    if rule == "joint_angles":  # not a mapping, not angles, or no description
        return st.one_of(
            st.integers(),
            _WORDS,
            st.dictionaries(_WORDS, _WORDS, min_size=1, max_size=2),
            st.dictionaries(_WORDS, st.floats(-1, 1), min_size=1, max_size=2),
            st.dictionaries(_WORDS, st.floats(7, 1e6), min_size=1, max_size=2),
        )
    num = st.floats(-1.0, 1.0)
    if rule in ("vec3", "inertia"):
        wrong_len = st.lists(num, min_size=0, max_size=6).filter(lambda v: len(v) != 3)
        opts = [wrong_len, _WORDS, st.lists(_WORDS, min_size=3, max_size=3)]
        if hi is not None:
            opts.append(st.tuples(st.floats(hi * 1.01, hi * 1e9), num, num).map(list))
        if rule == "inertia":
            opts.append(st.tuples(st.floats(-5, 0), st.floats(0.1, 1), st.floats(0.1, 1)).map(list))
        return st.one_of(opts)
    if rule in ("range", "pair_nonneg"):
        opts = [st.lists(num, min_size=0, max_size=5).filter(lambda v: len(v) != 2), _WORDS]
        if rule == "range":
            opts.append(st.floats(-3, 3).map(lambda a: [a, a - 0.5]))  # lower >= upper
            opts.append(st.tuples(st.floats(-1, 1), st.floats(7, 1e6)).map(list))
        else:
            opts.append(st.tuples(st.floats(-5, -0.01), st.floats(0, 1)).map(list))
        return st.one_of(opts)
    if rule == "polygon":
        square = [[0.1, 0.05], [0.1, -0.05], [-0.1, -0.05], [-0.1, 0.05]]  # clockwise
        return st.one_of(
            st.just(square),
            st.lists(st.tuples(num, num).map(list), min_size=0, max_size=2),
            st.just([[0, 0], [5, 0], [0, 5]]),
            _WORDS,
        )
    raise AssertionError(f"no bad-value strategy for rule {rule!r} of {key}")


#: Commands with their own arguments; every one loads the config first.
COMMANDS = {
    "config": [],
    "limits": ["--json"],
    "plan": ["--out", "{out}", "--no-plots"],
    "simulate": ["--out", "{out}", "--quiet"],
    "cases": ["--out", "{out}", "--quiet"],
    "faults": ["--out", "{out}", "--quiet"],
    "fastest": ["--out", "{out}", "--quiet"],
    "model": ["--out", "{out}/robot.xml"],
}


def _run(argv: list[str], out: Path, capsys) -> tuple[int, str]:
    capsys.readouterr()
    rc = main([a.replace("{out}", str(out)) for a in argv])
    return rc, capsys.readouterr().err


def _assert_one_line(rc: int, err: str, needle: str, out: Path) -> None:
    assert rc == 2, err
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("antislip: "), err
    assert needle in err, (needle, err)
    assert not out.exists() or not any(out.rglob("*")), "a refused run left files"


@settings(
    max_examples=500,
    deadline=None,
    derandomize=bool(os.environ.get("CI")),  # CI draws the same 500; elsewhere new ones
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_a_bad_value_of_any_key_is_one_line_exit_2(data, tmp_path, capsys):
    key = data.draw(st.sampled_from(KEYS), label="key")
    value = data.draw(bad_value(key), label="value")
    cmd = data.draw(st.sampled_from(sorted(COMMANDS)), label="command")
    out = tmp_path / f"out{data.draw(st.integers(0, 10**9))}"
    argv = [cmd, *COMMANDS[cmd]]
    if data.draw(st.booleans(), label="in a file"):
        node: dict = {}
        *parents, leaf = key.split(".")
        cur = node
        for p in parents:
            cur = cur.setdefault(p, {})
        cur[leaf] = value
        cfg_file = tmp_path / f"bad{abs(hash((key, repr(value))))}.yaml"
        cfg_file.write_text(yaml.safe_dump(node))
        argv += ["--config", str(cfg_file)]
    else:
        text = yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("\n...")
        argv += ["--set", f"{key}={text}"]
    rc, err = _run(argv, out, capsys)
    _assert_one_line(rc, err, key, out)


def _deterministic_bad(key: str) -> list:
    """Two bad values per key: a word (no rule accepts an arbitrary word) and a number out of
    the key's range or kind."""
    f = FIELDS[key]
    hi, rule = f.metadata.get("hi"), f.metadata["rule"]
    if rule == "joint_angles":
        return ["qzz", {"qzz": 0.1}]
    if rule in ("vec3", "inertia", "range", "pair_nonneg", "polygon"):
        return ["qzz", [1.0e9] * {"vec3": 3, "inertia": 3, "polygon": 1}.get(rule, 2)]
    if hi is not None:
        return ["qzz", hi * 10 + 1]
    return ["qzz", -1]


@pytest.mark.parametrize(
    "key, value", [(k, v) for k in KEYS for v in _deterministic_bad(k)], ids=str
)
def test_every_key_rejects_a_bad_value(key, value, tmp_path, capsys):
    """Each key at least twice (the property test samples them at random)."""
    out = tmp_path / "out"
    text = yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("\n...")
    rc, err = _run(["plan", "--out", "{out}", "--set", f"{key}={text}"], out, capsys)
    _assert_one_line(rc, err, key, out)


BAD_ARGS = [
    (["plan", "--out", "{out}", "--case", "9"], "--case"),
    (["plan", "--out", "{out}", "--case", "x"], "--case"),
    (["plan", "--out", "{out}", "--set", "gait.steps"], "--set"),
    (["plan", "--out", "{out}", "--set", "gait.nokey=1"], "gait.nokey"),
    (["plan", "--out", "{out}", "--set", "nothing.at.all=1"], "nothing.at.all"),
    (["plan", "--out", "{out}", "--config", "/nonexistent/cfg.yaml"], "--config"),
    (["plan", "--out", "{out}", "--config", "{tmp}"], "--config"),
    (["plan", "--out", "{out}", "--config", "{binary}"], "--config"),
    (["plan", "--out", "{out}", "--config", "{broken}"], "--config"),
    (["plan", "--out", "{out}", "--config", "{listfile}"], "--config"),
    (["plan", "--out", "{file}"], "--out"),
    (["plan", "--out", "{file}/below"], "--out"),
    (["model", "--out", "{tmp}"], "--out"),
    (["cases", "--out", "{out}", "--control", "closed"], "--control"),
    (["cases", "--out", "{out}", "--workers", "0"], "--workers"),
    (["faults", "--out", "{out}", "--strides", "0"], "--strides"),
    (["faults", "--out", "{out}", "--workers", "-1"], "--workers"),
    (["plan", "--out", "{out}", "--set", "gait.steps=100000"], "gait.steps"),
    (["plan", "--out", "{out}", "--set", "gait.cycle=10", "--set", "gait.steps=200"], "gait.steps"),
    (["plan", "--out", "{out}", "--set", "planner.dt=0.002"], "planner.dt"),
    (["plan", "--out", "{out}", "--set", "ground.mu_design=0.9"], "ground.mu_design"),
    (["plan", "--out", "{out}", "--set", "planner.q_e=1e12"], "planner.r"),
    (["plan", "--out", "{out}", "--set", "fastest.joint_velocity_max=3"], "moved to"),
]


@pytest.mark.parametrize("argv, needle", BAD_ARGS)
def test_bad_arguments_and_files_are_one_line_exit_2(argv, needle, tmp_path, capsys):
    files = {
        "{tmp}": tmp_path,
        "{file}": tmp_path / "a-file",
        "{binary}": tmp_path / "cfg.bin",
        "{broken}": tmp_path / "broken.yaml",
        "{listfile}": tmp_path / "list.yaml",
    }
    files["{file}"].write_text("x")
    files["{binary}"].write_bytes(bytes(range(256)) * 4)
    files["{broken}"].write_text("gait: {steps: [1,\n")
    files["{listfile}"].write_text("- 1\n- 2\n")
    for k, v in files.items():
        argv = [a.replace(k, str(v)) for a in argv]
    out = tmp_path / "out"
    before = sorted(tmp_path.rglob("*"))
    rc, err = _run(argv, out, capsys)
    _assert_one_line(rc, err, needle, out)
    assert sorted(tmp_path.rglob("*")) == before, "a refused run left files"
