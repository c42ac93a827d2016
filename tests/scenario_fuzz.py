"""A mutation fuzzer of scenario files, through the ``formation validate`` path.

Each mutant is a built-in scenario file changed by one to three mutations: numbers and
words replaced by awkward values (0, -1, 1e-300, 1e300, huge integers, YAML 1.1 forms,
lists, mappings, ...), lines deleted, duplicated, swapped, re-indented or truncated,
characters inserted (control characters too), and YAML's own traps (alias bombs,
recursive aliases, deep nesting, huge keys, tags, several documents, oversized text),
or a key of the parsed file set to an awkward value, deleted, or a list item repeated.
Mutant k is drawn from ``numpy.random.default_rng([seed, k])``: a failure is replayed
by its number.

Every mutant must be either accepted by :func:`formation_control.scenario.problems` (and
then built by ``load``) or rejected with problems that each format to one line naming
the file, with a line number (except a file that cannot be read at all). Never an
exception, never more than ``TIME_LIMIT`` s of CPU time, never more than ``MEMORY_LIMIT`` bytes
above the worker's baseline (an address-space limit: a larger allocation fails). A
sample of the accepted mutants is simulated for ``TICKS`` ticks: every wheel command
must be finite.

Run from the command line for a larger campaign (``make fuzz``)::

    python tests/scenario_fuzz.py --mutants 100000 --jobs 2
"""

from __future__ import annotations

import argparse
import functools
import multiprocessing
import os
import re
import resource
import signal
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

TIME_LIMIT = 10.0  # s of CPU time per mutant (the worker's; wall time varies with load)
MEMORY_LIMIT = 1 << 30  # bytes above the worker's baseline address space
TICKS = 3  # ticks simulated for each sampled accepted mutant
MAX_LINE = 500  # characters of one error line
CLI_EVERY = 20  # every so many mutants also go through the formation command

AWKWARD = [
    "0", "-1", "1e-300", "1e300", "1.0e9", "1e-9", "-0.0", ".inf", "-.inf", ".nan",
    "1" + "0" * 40, "4" * 4301, "9223372036854775808", "100000", "1000000000", "2.5",
    "yes", "off", "010", "0x3", "1:20", "~", "null", "''", "[]", "{}", "[1, 2]",
    "[[0, 0]]", "{a: 1}", "'x'", "true", "3", "0.001", "300", "1e5", "'0.1'",
    "[300, 300]", "[1e5, -1e5]", "2001-01-01", "!!float 1", "*nothing", "&anchor 1",
    "x" * 5000, "\"\\x07\"", "random", "sonar", "explicit", "circle", "wall", "robot",
]  # fmt: skip

_NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
_WORD = re.compile(r"(?<=[:\[{,]\s)[A-Za-z_][A-Za-z_0-9]*|(?<=type: )[a-z_]+")


SEED_CHARS = 10_000
"""Built-ins longer than this are not mutated: the generated ``crossing`` scenes (one
line per formation; 100 and 2,500 formations) would make each mutant cost up to seconds,
and their lines are the same few keys over and over."""


def seeds() -> list[tuple[str, str]]:
    """(name, text) of every built-in scenario of at most :data:`SEED_CHARS` characters."""
    from formation_control.scenario import builtin_names, builtin_text

    texts = [(n, builtin_text(n)) for n in builtin_names()]
    return [(n, text) for n, text in texts if len(text) <= SEED_CHARS]


# ---------------------------------------------------------------------------- mutations


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True) or ["\n"]


def _replace_match(text: str, pattern: re.Pattern[str], rng: np.random.Generator) -> str:
    found = list(pattern.finditer(text))
    if not found:
        return text
    m = found[int(rng.integers(len(found)))]
    return text[: m.start()] + str(rng.choice(AWKWARD)) + text[m.end() :]


def _line_op(text: str, rng: np.random.Generator) -> str:
    lines = _lines(text)
    k = int(rng.integers(len(lines)))
    op = int(rng.integers(6))
    if op == 0:
        del lines[k]
    elif op == 1:
        lines.insert(k, lines[k] * int(rng.choice([1, 2, 50, 400])))
    elif op == 2:
        j = int(rng.integers(len(lines)))
        lines[k], lines[j] = lines[j], lines[k]
    elif op == 3:
        lines[k] = " " * int(rng.integers(1, 5)) + lines[k]
    elif op == 4:
        lines[k] = lines[k].lstrip()
    else:
        return "".join(lines)[: int(rng.integers(len(text) + 1))]
    return "".join(lines)


def _char_op(text: str, rng: np.random.Generator) -> str:
    at = int(rng.integers(len(text) + 1))
    chars = ["\x00", "\x07", "\x1b", "\t", "\r", ":", "-", "[", "{", "}", "]", "'", '"',
             "&", "*", "!", "#", "|", ">", "%", "@", "`", "\u00e9", "\ufeff", "\n"]  # fmt: skip
    if rng.random() < 0.3 and text:
        return text[:at] + text[at + 1 :]
    return text[:at] + str(rng.choice(chars)) + text[at:]


def _yaml_trap(text: str, rng: np.random.Generator) -> str:
    kind = int(rng.integers(9))
    if kind == 0:  # an alias bomb of 10^6 nodes
        bomb = ["bomb0: &b0 [x, x, x, x, x, x, x, x, x, x]"]
        for k in range(1, 6):
            bomb.append(f"bomb{k}: &b{k} [" + ", ".join([f"*b{k - 1}"] * 10) + "]")
        return "\n".join(bomb) + "\n" + text
    if kind == 1:  # a recursive alias
        return "loop: &loop [*loop]\n" + text
    if kind == 2:  # deep nesting
        depth = int(rng.choice([40, 1000, 100_000]))
        return text + "deep: " + "[" * depth + "]" * depth + "\n"
    if kind == 3:  # a huge key
        return text + "k" * int(rng.choice([200, 100_000])) + ": 1\n"
    if kind == 4:  # a tag
        return _replace_match(text, _NUMBER, rng).replace(": ", ": !!python/object:os.system ", 1)
    if kind == 5:  # several documents
        return text + "---\n" + text
    if kind == 6:  # oversized
        return text + "#" * (1 << 20) + "\n"
    if kind == 7:  # anchors and aliases within the file
        return text.replace("robots:", "robots: &r", 1) + "again: *r\n"
    return text + "x: " + "1" * int(rng.choice([31, 4301, 100_000])) + "\n"


@functools.cache
def _dumper() -> type:
    """:class:`~formation_control.scenario.yamlread.CoreDumper`'s rules on libyaml's
    emitter (PyYAML's own, in Python, took half of a campaign's time); CoreDumper
    itself where PyYAML was built without libyaml."""
    import yaml

    from formation_control.scenario.yamlread import CoreDumper

    if not yaml.__with_libyaml__:
        return CoreDumper
    return type(
        "CoreCDumper",
        (yaml.CSafeDumper,),
        {
            "yaml_implicit_resolvers": CoreDumper.yaml_implicit_resolvers,
            "ignore_aliases": CoreDumper.ignore_aliases,
        },
    )


def _data_op(text: str, rng: np.random.Generator) -> str:
    """A change to the parsed file: a value set, a key deleted or a list item repeated."""
    import yaml

    from formation_control.scenario.yamlread import compose

    data = compose(text, None)[0]
    spots: list[tuple[Any, Any]] = []

    def walk(node: Any) -> None:
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, value in list(items):
            spots.append((node, key))
            if isinstance(value, dict | list):
                walk(value)

    walk(data)
    if not spots:
        return text
    node, key = spots[int(rng.integers(len(spots)))]
    op = int(rng.integers(4))
    if op == 0 and isinstance(node, dict):
        del node[key]
    elif op == 1 and isinstance(node, list):
        node.extend([node[key]] * int(rng.choice([10, 200, 3000])))
    else:
        value = compose(f"v: {rng.choice(AWKWARD)}\n", None)[0] if rng.random() < 0.9 else None
        node[key] = value["v"] if isinstance(value, dict) else None
    return str(yaml.dump(data, Dumper=_dumper(), sort_keys=False))


def mutant(seed: int, k: int, bases: list[tuple[str, str]]) -> tuple[str, str]:
    """(base name, text) of mutant ``k`` of campaign ``seed``."""
    rng = np.random.default_rng([seed, k])
    name, text = bases[int(rng.integers(len(bases)))]
    for _ in range(int(rng.choice([1, 1, 2, 3]))):
        r = rng.random()
        try:
            if r < 0.30:
                text = _replace_match(text, _NUMBER, rng)
            elif r < 0.45:
                text = _replace_match(text, _WORD, rng)
            elif r < 0.60:
                text = _line_op(text, rng)
            elif r < 0.70:
                text = _char_op(text, rng)
            elif r < 0.78:
                text = _yaml_trap(text, rng)
            else:
                text = _data_op(text, rng)
        except Exception:  # a mutation that does not apply to this text: keep the text
            continue
    return name, text


# ------------------------------------------------------------------------------ checks


@dataclass
class Tally:
    """What a campaign saw: counts, failures and timings."""

    mutants: int = 0
    accepted: int = 0
    rejected: int = 0
    simulated: int = 0
    failures: list[tuple[int, str, str]] = field(default_factory=list)  # (k, class, detail)
    classes: Counter[str] = field(default_factory=Counter)
    slowest: float = 0.0
    slowest_k: int = -1
    seconds: float = 0.0

    def add(self, other: Tally) -> None:
        self.mutants += other.mutants
        self.accepted += other.accepted
        self.rejected += other.rejected
        self.simulated += other.simulated
        self.failures += other.failures
        self.classes.update(other.classes)
        if other.slowest > self.slowest:
            self.slowest, self.slowest_k = other.slowest, other.slowest_k
        self.seconds += other.seconds


class _Timeout(Exception):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Timeout


def _address_space() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


_STATE: dict[str, Any] = {}


def _start_worker(seed: int) -> None:
    """Warm a worker up (imports, compiled kernels), then bound its address space."""
    from formation_control.scenario import load_builtin
    from formation_control.sim.simulator import simulate

    _, setup, params, s = load_builtin("entity")
    simulate(replace(setup, duration=TICKS * params.dt), params, s)
    _STATE["seed"] = seed
    _STATE["bases"] = seeds()
    _STATE["dir"] = tempfile.mkdtemp(prefix="fuzz-")
    limit = _address_space() + MEMORY_LIMIT
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    signal.signal(signal.SIGPROF, _alarm)


def _check_one(k: int, path: Path, text: str, simulate_it: bool, tally: Tally) -> None:
    from formation_control.scenario import load, problems
    from formation_control.sim.simulator import simulate

    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    if k % CLI_EVERY == 0:  # the command: status 0 (a line a warning) or 2 (a line a problem)
        _check_cli(k, path, tally)
    found = problems(path)
    if found:
        tally.rejected += 1
        for p in found:
            line = p.format()
            unreadable = p.message.startswith(("cannot read", "expected a file of at most"))
            if p.file != str(path) or "\n" in line or len(line) > MAX_LINE:
                tally.classes["a problem not on one located line"] += 1
                tally.failures.append((k, "unlocated", line[:300]))
            elif p.line is None and not unreadable:
                tally.classes["a problem without a line"] += 1
                tally.failures.append((k, "no line", line[:300]))
        return
    tally.accepted += 1
    _, setup, params, seed = load(path)
    if simulate_it:
        short = replace(setup, duration=min(setup.duration, TICKS * params.dt))
        result = simulate(short, params, seed)
        tally.simulated += 1
        if not (np.all(np.isfinite(result.left)) and np.all(np.isfinite(result.right))):
            tally.classes["a wheel command not finite"] += 1
            tally.failures.append((k, "nan wheel", setup.name))


def _check_cli(k: int, path: Path, tally: Tally) -> None:
    import contextlib
    import io

    from formation_control.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["validate", str(path)])
    lines = err.getvalue().splitlines()
    good = all(x.startswith(f"formation: error: {path}") for x in lines)
    warned = all(x.startswith(f"formation: warning: {path}") for x in lines)  # or none
    if not ((status == 0 and warned) or (status == 2 and lines and good)):
        tally.classes["formation validate: not one line a problem"] += 1
        tally.failures.append((k, "cli", f"status {status}: {err.getvalue()[:300]}"))


def run_chunk(ks: list[int], sample_every: int) -> Tally:
    """Check mutants ``ks`` in this (warmed-up) worker."""
    tally = Tally()
    path = Path(_STATE["dir"]) / "mutant.yaml"
    for k in ks:
        _, text = mutant(_STATE["seed"], k, _STATE["bases"])
        tally.mutants += 1
        start = time.process_time()
        signal.setitimer(signal.ITIMER_PROF, TIME_LIMIT)  # CPU time of this process
        try:
            _check_one(k, path, text, k % sample_every == 0, tally)
        except BaseException as exc:  # noqa: BLE001 - every escape is a finding
            signal.setitimer(signal.ITIMER_PROF, 0)
            if isinstance(exc, _Timeout) or time.process_time() - start >= TIME_LIMIT:
                tally.classes[f"over {TIME_LIMIT:g} s"] += 1  # (a kernel interrupted by the
                tally.failures.append((k, "slow", type(exc).__name__))  # timer: SystemError)
            elif isinstance(exc, MemoryError):
                tally.classes["over 1 GB"] += 1
                tally.failures.append((k, "memory", ""))
            else:
                name = type(exc).__name__
                tally.classes[f"traceback ({name})"] += 1
                detail = str(exc).splitlines()[0][:300] if str(exc) else ""
                tally.failures.append((k, name, detail))
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
        spent = time.process_time() - start
        tally.seconds += spent
        if spent > tally.slowest:
            tally.slowest, tally.slowest_k = spent, k
    return tally


def campaign(mutants: int, seed: int = 0, jobs: int = 2, sample_every: int = 5) -> Tally:
    """Check mutants 0 .. mutants-1 of campaign ``seed`` in ``jobs`` worker processes."""
    chunk = 200
    parts = [list(range(a, min(a + chunk, mutants))) for a in range(0, mutants, chunk)]
    total = Tally()
    # fresh interpreters (spawn): a fork of a process with threads (a test run that has
    # started dask or Zenoh) can hang in a lock; and a worker that dies breaks the pool
    # with an error instead of leaving the campaign waiting for it
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        jobs, mp_context=ctx, initializer=_start_worker, initargs=(seed,)
    ) as ex:
        for part in ex.map(run_chunk, parts, [sample_every] * len(parts)):
            total.add(part)
    return total


def report(t: Tally, wall: float) -> str:
    lines = [
        f"{t.mutants} mutants in {wall:.0f} s ({t.seconds:.0f} s of worker CPU): "
        f"{t.accepted} accepted ({t.simulated} simulated {TICKS} ticks), {t.rejected} rejected "
        "with one-line errors, "
        f"{len(t.failures)} failures; slowest {t.slowest:.2f} s of CPU (mutant {t.slowest_k})",
    ]
    lines += [f"  {n:5d}  {c}" for c, n in t.classes.most_common()]
    lines += [f"  mutant {k}: {c}: {d}" for k, c, d in t.failures[:20]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mutants", type=int, default=100_000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--sample-every", type=int, default=5)
    p.add_argument("--show", type=int, default=None, help="print mutant K and stop")
    a = p.parse_args(argv)
    if a.show is not None:
        name, text = mutant(a.seed, a.show, seeds())
        print(f"# from {name}\n{text}")
        return 0
    start = time.perf_counter()
    t = campaign(a.mutants, a.seed, a.jobs, a.sample_every)
    print(report(t, time.perf_counter() - start))
    return 1 if t.failures else 0


if __name__ == "__main__":
    sys.exit(main())

__all__ = ["campaign", "main", "mutant", "report"]
