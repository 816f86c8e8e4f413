"""Commit a mutation run: every mutant's fate, each survivor's diff, and the docs' score table.

    mutmut run                                       # the modules of [tool.mutmut]
    python experiments/mutation/record.py --docs docs/testing.md [--merge] [--modules M ...]
    python experiments/mutation/record.py --docs docs/testing.md --docs-only

Run from the checkout's root after ``mutmut run`` (it reads mutmut's results in ``mutants/``).
Writes ``results.txt`` (one ``name: status`` line per mutant, sorted) and ``survivors.diff``
(each mutant that was not killed, as a diff) next to this script; ``--docs`` writes the score
table into the page's generated block, ``--docs-only`` from the committed ``results.txt``
without reading ``mutants/`` (a test checks the committed page against the committed files).

``explained.toml`` gives every survivor a one-line reason: ``[[equivalent]]`` groups (the mutant
behaves as the code does wherever the code can run, so no test can kill it) and ``[[open]]``
groups (a real difference no test checks yet). Equivalent mutants are listed, never counted
as killed; the score is killed of the mutants a selected test covers.
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.txt"
SURVIVORS = HERE / "survivors.diff"
EXPLAINED = HERE / "explained.toml"
DOCS_WHO = "python experiments/mutation/record.py --docs"

#: mutmut's statuses, by what they count as: a test failed (killed, timed out, crashed), no
#: test noticed (survived, suspicious: a test run whose result mutmut doubts), no selected test
#: reaches the mutated function, or not run at all.
KILLED = {"killed", "timeout", "segfault", "caught by type check"}
SURVIVED = {"survived", "suspicious"}
NO_TESTS = {"no tests"}
#: mutmut's names: ``module.x_function__mutmut_N``, ``module.xǁClassǁmethod__mutmut_N``
_NAME = re.compile(
    r"^(?P<module>.+?)\.(?:x_(?P<function>.+)|xǁ(?P<cls>[^ǁ]+)ǁ(?P<method>.+))__mutmut_(?P<n>\d+)$"
)


def read_results(path: Path = RESULTS) -> dict[str, str]:
    """``name -> status`` of a committed results file."""
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            name, status = line.strip().rsplit(": ", 1)
            out[name] = status
    return out


def read_explained(path: Path = EXPLAINED) -> dict[str, dict[str, str]]:
    """``{"equivalent": {name: reason}, "open": {name: reason}}``."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    out: dict[str, dict[str, str]] = {"equivalent": {}, "open": {}}
    for kind in out:
        for group in data.get(kind, []):
            for name in group["mutants"]:
                if name in out["equivalent"] or name in out["open"]:
                    raise ValueError(f"{path}: {name} is explained twice")
                out[kind][name] = group["reason"]
    return out


def check_explained(results: dict[str, str], explained: dict[str, dict[str, str]]) -> list[str]:
    """What is wrong between the results and the reasons: a survivor without a reason, a reason
    for a mutant that was killed (or is not in the run). Empty when they agree."""
    problems = []
    given = {**explained["equivalent"], **explained["open"]}
    for name, status in sorted(results.items()):
        if status in SURVIVED and name not in given:
            problems.append(f"{name}: survived, and has no reason in {EXPLAINED.name}")
    for name in sorted(given):
        if results.get(name) not in SURVIVED:
            problems.append(f"{name}: has a reason but is {results.get(name, 'not in the run')}")
    return problems


def _function(m: re.Match[str]) -> str:
    return m.group("function") or f"{m.group('cls')}.{m.group('method')}"


def module_of(name: str) -> str:
    m = _NAME.match(name)
    return m.group("module") if m else name


def short(name: str) -> str:
    """``marsbullet.core.paths.x__probe__mutmut_10`` -> ``core.paths._probe #10``."""
    m = _NAME.match(name)
    if not m:
        return name
    module = m.group("module").removeprefix("marsbullet.")
    return f"{module}.{_function(m)} #{m.group('n')}"


def _pct(part: int, whole: int) -> str:
    return f"{100 * part / whole:.1f} %" if whole else "—"


def docs_block(
    results: dict[str, str] | None = None, explained: dict[str, dict[str, str]] | None = None
) -> str:
    """The score table and the survivors' reasons, as Markdown."""
    results = read_results() if results is None else results
    explained = read_explained() if explained is None else explained
    equivalent = explained["equivalent"]
    rows = []
    total: Counter[str] = Counter()
    for module in sorted({module_of(n) for n in results}):
        c: Counter[str] = Counter()
        for name, status in results.items():
            if module_of(name) != module:
                continue
            c["mutants"] += 1
            if status in KILLED:
                c["killed"] += 1
            elif status in SURVIVED:
                c["equivalent" if name in equivalent else "open"] += 1
            elif status in NO_TESTS:
                c["no tests"] += 1
            else:
                c["not run"] += 1
        total.update(c)
        rows.append((module.removeprefix("marsbullet."), c))
    rows.append(("all", total))
    lines = [
        "| module | mutants | killed | survived: equivalent | survived: open | no covering test "
        "| not run | killed of covered | killed of covered, equivalent left out |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for module, c in rows:
        covered = c["killed"] + c["equivalent"] + c["open"]
        name = f"**{module}**" if module == "all" else module
        lines.append(
            f"| {name} | {c['mutants']} | {c['killed']} | {c['equivalent']} | {c['open']} "
            f"| {c['no tests']} | {c['not run']} | {_pct(c['killed'], covered)} "
            f"| {_pct(c['killed'], covered - c['equivalent'])} |"
        )
    for kind, title in (("equivalent", "Equivalent"), ("open", "Open (not killed yet)")):
        by_reason: dict[str, list[str]] = {}
        for name, reason in explained[kind].items():
            if results.get(name) in SURVIVED:
                by_reason.setdefault(reason, []).append(name)
        if not by_reason:
            continue
        n = sum(len(v) for v in by_reason.values())
        lines += ["", f"{title}, {n}:", ""]
        for reason, names in by_reason.items():
            shown = ", ".join(f"`{short(x)}`" for x in sorted(names, key=_order))
            lines.append(f"* {reason} ({len(names)}: {shown})")
    return "\n".join(lines)


def _order(name: str) -> tuple[str, int]:
    m = _NAME.match(name)
    return (name, 0) if not m else (f"{m.group('module')}.{_function(m)}", int(m.group("n")))


def merged(committed: dict[str, str], new: dict[str, str]) -> dict[str, str]:
    """``new`` results over the committed ones, module by module: a module this run mutated
    takes only this run's mutants; the others keep their committed results (a run of some
    modules at a time, each module's results from one run)."""
    ran = {module_of(n) for n in new}
    kept = {n: s for n, s in committed.items() if module_of(n) not in ran}
    return {**kept, **new}


def only_modules(results: dict[str, str], modules: list[str] | None) -> dict[str, str]:
    """The results of ``modules`` (dotted names; a package takes its submodules), all if None:
    a run can be committed module by module, the rest of it kept for later."""
    if not modules:
        return results
    return {
        n: s
        for n, s in results.items()
        if any(module_of(n) == m or module_of(n).startswith(m + ".") for m in modules)
    }


def record(merge: bool = False, modules: list[str] | None = None) -> dict[str, str]:
    """Read mutmut's results from ``mutants/`` and write ``results.txt`` and ``survivors.diff``
    (``merge``: over the committed files, :func:`merged`; ``modules``: those only,
    :func:`only_modules`)."""
    # mutmut >= 3.3 keeps these in its command module (later versions re-export them there)
    from mutmut.__main__ import (
        SourceFileMutationData,
        get_diff_for_mutant,
        status_by_exit_code,
        walk_mutatable_files,
    )

    from marsbullet.core.paths import atomic_write

    results: dict[str, str] = {}
    paths: dict[str, Path] = {}
    for path in walk_mutatable_files():
        data = SourceFileMutationData(path=path)
        data.load()
        for name, code in data.exit_code_by_key.items():
            results[name] = status_by_exit_code[code]
            paths[name] = path
    results = only_modules(results, modules)
    if not results:
        raise SystemExit("no mutation results here: run `mutmut run` in this folder first")
    old_diffs = {}
    if merge:
        ran = {module_of(n) for n in results}
        old_diffs = {n: d for n, d in read_diffs().items() if module_of(n) not in ran}
        results = merged(read_results(), results)
    names = sorted(results, key=_order)
    atomic_write(RESULTS, "".join(f"{n}: {results[n]}\n" for n in names).encode())
    diffs = [
        old_diffs[n]
        if n in old_diffs
        else f"# {n}: {results[n]}\n{get_diff_for_mutant(n, path=paths[n])}\n"
        for n in names
        if results[n] in SURVIVED
    ]
    atomic_write(SURVIVORS, "".join(diffs).encode())
    return results


def read_diffs(path: Path = SURVIVORS) -> dict[str, str]:
    """Survivor name -> its ``# name: status`` block of the committed ``survivors.diff``."""
    out: dict[str, str] = {}
    if not path.exists():
        return out
    for block in re.split(r"(?m)^(?=# \S+: )", path.read_text()):
        if block.startswith("# "):
            out[block[2:].split(":", 1)[0]] = block
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--docs", help="page whose generated block gets the score table")
    parser.add_argument(
        "--docs-only", action="store_true", help="from the committed results.txt, no mutants/"
    )
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the committed results of the modules this run did not mutate",
    )
    parser.add_argument(
        "--modules",
        nargs="+",
        metavar="MODULE",
        help="record these modules of the run only (dotted, e.g. marsbullet.brain.gridgraph)",
    )
    args = parser.parse_args(argv)
    from marsbullet.core.docblocks import read_page, write_block
    from marsbullet.core.errors import InputError

    try:
        if args.docs:
            read_page(args.docs, DOCS_WHO)  # before any work: the page has the block
        results = read_results() if args.docs_only else record(args.merge, args.modules)
        problems = check_explained(results, read_explained())
        for line in problems:
            print(f"unexplained: {line}", file=sys.stderr)
        if args.docs:
            write_block(args.docs, DOCS_WHO, docs_block(results))
    except InputError as exc:
        print(exc, file=sys.stderr)
        return 2
    counts = Counter(results.values())
    print(", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
