"""Strict YAML reading of scenario files: YAML 1.2 core scalars in decimal, no aliases
or tags, bounded size, depth, values, keys and digits; one located line per refusal."""

from __future__ import annotations

import time

import pytest

from formation_control.cli.main import main
from formation_control.scenario import dump_scenario, load_builtin, load_scenario, problems
from formation_control.scenario.yamlread import (
    MAX_BYTES,
    MAX_DEPTH,
    MAX_KEY_CHARS,
    MAX_VALUES,
    compose,
)

HEAD = "robots: {count: 3}\nformation: {type: triangle}\n"
LEADER = "leader: {type: waypoints, waypoints: [[0, 0], [5, 0]], speed: %s}\n"


def _value(text: str) -> object:
    return compose(f"v: {text}\n", None)[0]["v"]


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("1e-3", 1e-3),
        ("1.0e9", 1.0e9),
        ("1E+2", 100.0),
        (".5", 0.5),
        ("-2.", -2.0),
        ("12", 12),
        ("-0", 0),
        ("true", True),
        ("False", False),
        ("~", None),
        ("null", None),
        ("", None),
        # YAML 1.1 forms are strings: no guess
        ("1:20", "1:20"),
        ("010", "010"),
        ("0x3", "0x3"),
        ("0o7", "0o7"),
        ("yes", "yes"),
        ("off", "off"),
        ("2001-01-01", "2001-01-01"),
        ("'12'", "12"),
        ('"true"', "true"),
    ],
)
def test_core_scalars(text, value) -> None:
    got = _value(text)
    assert got == value and type(got) is type(value)


def test_keys_are_strings() -> None:
    assert compose("1: a\ntrue: b\nnull: c\n", None)[0] == {"1": "a", "true": "b", "null": "c"}


@pytest.mark.parametrize(
    ("speed", "message"),
    [
        ("1:20", "expected a number, got '1:20' (numbers are read in decimal only: no octal, "
         "hex or base-60 forms)"),
        ("0x3", "expected a number, got '0x3' (numbers are read in decimal only: no octal, "
         "hex or base-60 forms)"),
        ("010", "expected a number, got '010' (numbers are read in decimal only: no octal, "
         "hex or base-60 forms)"),
        (".nan", "expected a finite number, got nan"),
        ("1e400", "expected a finite number, got inf"),
        ("1" + "0" * 4300, "expected an integer of at most 30 digits, got one of 4301"),
        ("!!float 1", "expected a plain value, got the tag !!float (tags are not read)"),
    ],
)  # fmt: skip
def test_numbers_that_are_not_read(speed, message) -> None:
    (p,) = problems(HEAD + LEADER % speed)
    assert p.format() == f"line 3: leader.speed: {message}"


def test_small_and_large_floats_are_numbers() -> None:
    assert problems(HEAD + LEADER % "1e-1") == []
    scenario = load_scenario(HEAD + LEADER % "1.0e-1")
    assert scenario.leader.speed == 0.1


def test_off_is_not_false() -> None:
    (p,) = problems(HEAD + LEADER.replace("speed: %s", "speed: 0.1, stop_at_end: off") % ())
    assert p.format() == (
        "line 3: leader.stop_at_end: expected true or false, got 'off' (only true and false "
        "are booleans)"
    )


def test_aliases_are_refused_before_they_expand() -> None:
    bomb = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for k in range(1, 9):
        prev = "a" if k == 1 else f"b{k - 1}"
        bomb.append(f"b{k}: &b{k} [" + ", ".join([f"*{prev}"] * 10) + "]")
    start = time.perf_counter()
    (p,) = problems("\n".join(bomb) + "\n")
    assert time.perf_counter() - start < 1.0
    assert p.format() == (
        "line 2: b1.0: expected a value, got the alias *a (aliases are not read: write the "
        "value out)"
    )
    (p,) = problems("a: &x [1, *x]\n")  # recursive
    assert p.format().startswith("line 1: a.1: expected a value, got the alias *x")


def test_nesting_is_bounded() -> None:
    deep = "a: " + "[" * (MAX_DEPTH + 5) + "]" * (MAX_DEPTH + 5) + "\n"
    (p,) = problems(deep)
    assert p.format() == (
        f"line 1: a{'.0' * (MAX_DEPTH - 1)}: expected at most {MAX_DEPTH} levels of nesting, "
        "got more"
    )
    (p,) = problems("a: " + "[" * 5000 + "]" * 5000 + "\n")  # libyaml's own bound or ours
    assert p.line == 1 and "nesting" in p.message


def test_values_are_bounded() -> None:
    text = "a: [" + ", ".join(["0"] * (MAX_VALUES + 1)) + "]\n"
    assert len(text) < MAX_BYTES
    (p,) = problems(text)
    assert p.message == f"expected at most {MAX_VALUES} values in a file, got more"
    assert p.line == 1


def test_size_is_bounded_without_reading_it_all(tmp_path, capsys) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("a: 1\n" + "#" * MAX_BYTES + "\n")
    (p,) = problems(big)
    assert p.format() == f"{big}: expected a file of at most 1 MiB, got a larger one"
    start = time.perf_counter()
    assert main(["validate", "/dev/zero"]) == 2
    assert time.perf_counter() - start < 2.0
    err = capsys.readouterr().err
    assert err == (
        "formation: error: /dev/zero: expected a file of at most 1 MiB, got a larger one\n"
    )


def test_control_character_one_line_with_line_and_column(tmp_path, capsys) -> None:
    path = tmp_path / "ctl.yaml"
    path.write_text(HEAD + "description: a\x07b\n" + LEADER % "0.1")
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err == (
        f"formation: error: {path}:3: expected printable text, got the control character "
        "U+0007 (column 15)\n"
    )


def test_not_utf8_names_the_line(tmp_path) -> None:
    path = tmp_path / "latin.yaml"
    path.write_bytes(b"robots: {count: 3}\ndescription: caf\xe9\n")
    (p,) = problems(path)
    assert p.format() == f"{path}:2: cannot read the file: not UTF-8 text (byte 0xe9)"


def test_huge_keys_are_shortened(tmp_path, capsys) -> None:
    path = tmp_path / "keys.yaml"
    long_key = "k" * 60
    path.write_text(HEAD + LEADER % "0.1" + f"{long_key}: 1\n")
    assert main(["validate", str(path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    short = "k" * 37 + "..."
    assert line.startswith(f"formation: error: {path}:4: {short}: unknown key '{short}'")
    assert len(line) < 400
    path.write_text(HEAD + "? " + "k" * 100_000 + "\n: 1\n")
    assert main(["validate", str(path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == (
        f"formation: error: {path}:3: {short}: expected a key of at most {MAX_KEY_CHARS} "
        "characters, got one of 100000"
    )


def test_long_values_are_shortened() -> None:
    (p,) = problems(HEAD + LEADER % ("x" * 10_000))
    assert p.format() == f"line 3: leader.speed: expected a number, got '{'x' * 57}...'"


def test_one_document() -> None:
    (p,) = problems(HEAD + LEADER % "0.1" + "---\nseed: 1\n")
    assert p.format() == "line 4: expected one YAML document, got a second one"


def test_complex_keys_are_refused() -> None:
    (p,) = problems("{[1]: 2}\n")
    assert p.format() == "line 1: expected a key, got a list as a key"


def test_dump_reads_back_the_same() -> None:
    scenario = load_builtin("entity")[0]
    odd = scenario.model_copy(update={"name": "1e3", "description": "010"})
    again = load_scenario(dump_scenario(odd))
    assert again == odd
    assert again.name == "1e3" and again.description == "010"
