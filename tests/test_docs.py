"""The documentation: its Python examples run, its command lines parse, and no file
tells the story of the project's development."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from formation_control.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
NOT_RUN = "<!-- not run:"  # a comment just before a block that needs what CI lacks (a cluster)
SYNOPSIS = re.compile(r"[\[\]{}|<>]|\.\.\.")  # a usage line, not an example


def _blocks(lang: str) -> list[tuple[str, str]]:
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for found in FENCE.finditer(text):
            before = text[: found.start()].rstrip().rsplit("\n", 1)[-1]
            if found.group(1) == lang and not before.startswith(NOT_RUN):
                out.append((page.relative_to(ROOT).as_posix(), found.group(2)))
    return out


PYTHON = _blocks("python")
SHELL = _blocks("sh")


def test_the_docs_have_examples() -> None:
    assert len(PYTHON) >= 4 and len(SHELL) >= 5


@pytest.mark.parametrize("page,code", PYTHON, ids=[f"{p}:{k}" for k, (p, _) in enumerate(PYTHON)])
def test_python_examples_run(page: str, code: str, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    exec(compile(code, page, "exec"), {"__name__": "__docs__"})


def _commands() -> list[tuple[str, list[str]]]:
    out = []
    for page, code in SHELL:
        for line in code.replace("\\\n", " ").splitlines():
            line = line.split("  #", 1)[0].strip()
            if line.startswith("formation ") and not SYNOPSIS.search(line):
                out.append((page, shlex.split(line)[1:]))
    return out


def test_command_lines_in_the_docs_parse() -> None:
    commands = _commands()
    assert len(commands) >= 5
    parser = build_parser()
    for page, argv in commands:
        try:
            parser.parse_args(argv)
        except SystemExit as stop:  # --version and --help exit 0
            if stop.code:
                pytest.fail(f"{page}: `formation {' '.join(argv)}` does not parse")


LONG = {"bench", "sweep", "launch", "control", "robot"}
"""Verbs whose doc examples run for minutes, or need other processes or a cluster: these are
parsed above and run scaled down in test_docs_long."""


QUICK = sorted({page for page, argv in _commands() if argv[0] not in LONG})


def test_the_docs_have_quick_examples() -> None:
    assert {"README.md", "docs/getting-started.md"} <= set(QUICK)


@pytest.mark.parametrize("page", QUICK)
def test_command_lines_in_the_docs_run(page: str, tmp_path, monkeypatch, capsys) -> None:
    # each page's quick examples, in the order a reader types them, in one folder
    monkeypatch.chdir(tmp_path)
    ran = 0
    for where, argv in _commands():
        if where != page or argv[0] in LONG:
            continue
        status = main([*argv, "--quiet"] if argv[0] in {"run", "reproduce"} else argv)
        assert status == 0, f"{page}: `formation {' '.join(argv)}` exited {status}"
        ran += 1
        if argv[0] == "run":
            assert (tmp_path / argv[argv.index("--out") + 1] / "summary.json").is_file()
    assert ran


HISTORY = re.compile(
    r"\b(this|that|previous|earlier|next|other|last)\s+(session|branch)(e?s)?\b"
    r"|\bsessions?\s+\d+|\bsession'[s]\b|\b(development|feature|git)\s+branch(es)?\b"
    r"|\bbranch(es)?\s+names?\b",
    re.I,
)
"""Words of the project's history: a session, this / a development branch."""


def _texts() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "Makefile", *(ROOT / "docs").rglob("*.md")]
    for folder in ("src", "tests", "benchmarks"):
        files += (ROOT / folder).rglob("*.py")
        files += (ROOT / folder).rglob("*.md")
        files += (ROOT / folder).rglob("*.yaml")
    here = Path(__file__).resolve()  # this file spells the words out to test the pattern
    return sorted(p for p in files if "__pycache__" not in p.parts and p.resolve() != here)


def test_no_file_tells_the_development_story() -> None:
    found = []
    for path in _texts():
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if HISTORY.search(line):
                found.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()[:80]}")
    assert not found, "\n".join(found)


def test_the_history_pattern_catches_what_it_should() -> None:
    assert HISTORY.search("measured in sess" + "ion 3")
    assert HISTORY.search("Before this branch the step was slower")
    assert HISTORY.search("names of development branches")
    assert not HISTORY.search("a branch-free cut at P")
    assert not HISTORY.search("compacted without a branch")
    assert HISTORY.search("Other sessions shared the machine")
    assert not HISTORY.search("undone so that they do not leak into the test session")
    assert not HISTORY.search("the Zenoh session configuration")
