"""Mutation testing of the C firmware: plants one source mutation at a time in firmware/src
(an operator swapped, a comparison's boundary moved, a constant changed, a statement
deleted, a condition negated), rebuilds the cmocka tests and runs them, and reports how many
mutants the tests killed, with every survivor.

    .venv/bin/python scripts/mutate_c.py                      # every firmware file
    .venv/bin/python scripts/mutate_c.py --files prec_lag.c --since main
    .venv/bin/python scripts/mutate_c.py --pytest "tests/test_precision.py -x -q"

A mutant counts as killed when a test binary fails (or runs past --timeout); one that does
not compile is not counted. --since REV limits the mutants to lines changed since that git
revision; --pytest also rebuilds the Python extension and runs that pytest selection against
the mutants the cmocka tests left alive (slow). --tests runs only the named test binaries
(a quick look while writing a test; a survivor there may still die in another one).

Proven equivalent mutants are listed in scripts/mutate_c_equivalents.txt (--equivalents), one
a line: `file.c | code before | code after | why it cannot change behaviour`, the code as the
SURVIVED line prints it; `file.c@2` when the same line of code is in the file more than once
(the second one; an entry without it for such a line is refused). They are not run, and the kill rate is killed / (mutants - equivalents). Exit status 0 if the kill rate is
at least --min (90 %). Not part of scripts/test.sh: a full run takes an hour on two cores.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "firmware" / "src"
TESTS = ROOT / "firmware" / "tests"
CFLAGS = ["-std=c99", "-O0", "-w", f"-I{ROOT / 'firmware/include'}", f"-I{SRC}"]


@dataclass(frozen=True)
class Mutant:
    file: Path
    line: int  # 1-based
    rule: str
    before: str
    after: str
    nth: int = 1  # the line's text is the nth of its kind in the file (equivalents name it)

    def label(self) -> str:
        where = f"{self.file.name}:{self.line}" + (f" ({self.file.name}@{self.nth})" if self.nth > 1 else "")
        return f"{where} [{self.rule}] {self.before.strip()}  ->  {self.after.strip()}"


# (name, pattern, replacement): each match in a line gives one mutant
SWAPS = [
    ("rel", r"(?<![<>=!])<(?![<=])", "<="),
    ("rel", r"(?<![<>=!])<=", "<"),
    ("rel", r"(?<![<>=!\-])>(?![>=])", ">="),
    ("rel", r"(?<![<>=!])>=", ">"),
    ("eq", r"==", "!="),
    ("eq", r"!=", "=="),
    ("logic", r"&&", "||"),
    ("logic", r"\|\|", "&&"),
    ("arith", r"(?<=[\w\)\]]) \+ (?=[\w\(])", " - "),
    ("arith", r"(?<=[\w\)\]]) - (?=[\w\(])", " + "),
    ("arith", r"(?<=[\w\)\]]) \* (?=[\w\(])", " / "),
    ("arith", r"(?<=[\w\)\]]) / (?=[\w\(])", " * "),
    ("assign", r"\+=", "-="),
    ("assign", r"-=", "+="),
    ("incr", r"\+\+", "--"),
]
FLOAT = re.compile(r"(?<![\w.])(\d+\.\d*(?:e[-+]?\d+)?)f\b")
UINT = re.compile(r"(?<![\w.])(\d+)u\b")
STATEMENT = re.compile(r"^\s*(?:[\w\->.\[\]]+\s*(?:[-+*/|&]?=|\+\+|--)|\*?\w+\s*\(|\+\+|--)[^;{}]*;\s*(?:/\*.*\*/)?$")
IF = re.compile(r"\b(if|while) \((.*)\)( \{)?$")


def code_part(line: str) -> str:
    """The line up to a comment (mutations stay out of comments)."""
    return line.split("/*")[0].split("//")[0]


def line_mutants(file: Path, k: int, line: str, nth: int) -> Iterator[Mutant]:
    """The mutants of one line of code (its comment kept)."""
    code = code_part(line)
    rest = line[len(code) :]
    for name, pat, rep in SWAPS:
        for m in re.finditer(pat, code):
            yield Mutant(file, k, name, line, code[: m.start()] + rep + code[m.end() :] + rest, nth)
    for m in FLOAT.finditer(code):
        v = float(m.group(1))
        new = "1.0" if v == 0.0 else repr(v * 1.5)
        yield Mutant(file, k, "const", line, code[: m.start()] + new + "f" + code[m.end() :] + rest, nth)
    for m in UINT.finditer(code):
        v = int(m.group(1))
        yield Mutant(file, k, "const", line, code[: m.start()] + f"{v + 1}u" + code[m.end() :] + rest, nth)
    if STATEMENT.match(code) and not re.match(r"^\s*(return|const|static|float|int|uint|egrfw_\w+_t)\b", code):
        yield Mutant(file, k, "delete", line, re.sub(r"\S.*", ";", line, count=1), nth)
    m = IF.search(code.rstrip())
    if m:
        neg = f"{m.group(1)} (!({m.group(2)})){m.group(3) or ''}"
        yield Mutant(file, k, "negate", line, code[: m.start()] + neg + rest, nth)


def mutants_of(file: Path, lines_only: set[int] | None) -> Iterator[Mutant]:
    in_comment = False
    seen: dict[str, int] = {}
    for k, line in enumerate(file.read_text().splitlines(), 1):
        nth = seen[line.strip()] = seen.get(line.strip(), 0) + 1
        stripped = line.strip()
        starts = in_comment
        if "/*" in line and "*/" not in line.split("/*", 1)[1]:
            in_comment = True
        if "*/" in line:
            in_comment = False
        if starts or stripped.startswith(("#", "*", "/*", "//")) or not stripped:
            continue
        if lines_only is None or k in lines_only:
            yield from line_mutants(file, k, line, nth)


def changed_lines(file: Path, rev: str) -> set[int]:
    """Lines of file added or changed since rev."""
    diff = subprocess.run(
        ["git", "diff", "-U0", rev, "--", str(file)], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    out: set[int] = set()
    for m in re.finditer(r"^@@ -\d+(?:,\d+)? \+(\d+)(?:,(\d+))? @@", diff, re.M):
        start, n = int(m.group(1)), int(m.group(2) or 1)
        out.update(range(start, start + n))
    return out


class Build:
    """Objects of every firmware source and test; a mutant recompiles one and relinks."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.fw = {src: out / f"fw_{src.stem}.o" for src in sorted(SRC.glob("*.c"))}
        self.tests = {t: out / f"t_{t.stem}.o" for t in sorted(TESTS.glob("test_*.c"))}
        for src, obj in [*self.fw.items(), *self.tests.items()]:
            self.compile(src, obj)

    def compile(self, src: Path, obj: Path, text: str | None = None) -> bool:
        if text is None:
            cmd = ["cc", *CFLAGS, "-c", str(src), "-o", str(obj)]
            return subprocess.run(cmd, capture_output=True).returncode == 0
        cmd = ["cc", *CFLAGS, "-x", "c", "-c", "-", "-o", str(obj)]
        return subprocess.run(cmd, input=text.encode(), capture_output=True, cwd=src.parent).returncode == 0

    def archive(self) -> None:
        """The archive of the firmware objects, once per mutant."""
        lib = self.out / "libegrfw.a"
        lib.unlink(missing_ok=True)
        subprocess.run(["ar", "rcs", str(lib), *map(str, self.fw.values())], check=True, capture_output=True)

    def link(self, test: Path) -> Path:
        """Links against the archive of the firmware objects, as CMake does: a test that compiles
        a source into itself (test_ctrl_no_etb.c) takes its own definitions, not the archive's."""
        exe = self.out / test.stem
        lib = self.out / "libegrfw.a"
        cmd = ["cc", str(self.tests[test]), str(lib), "-lcmocka", "-lm", "-o", str(exe)]
        subprocess.run(cmd, check=True, capture_output=True)
        return exe

    def order(self, file: Path, only: set[str] | None = None) -> list[Path]:
        """The tests (or the named ones), the mutated file's own first (most mutants die there,
        the rest need not link)."""
        own = TESTS / f"test_{file.stem}.c"
        tests = [t for t in self.tests if only is None or t.name in only or t.stem in only]
        return sorted(tests, key=lambda t: (t != own, t.name))

    def survives(self, file: Path, timeout: float, only: set[str] | None = None) -> bool:
        """True if every test binary passes."""
        env = {**os.environ, "CMOCKA_MESSAGE_OUTPUT": "stdout"}
        self.archive()
        for test in self.order(file, only):
            exe = self.link(test)
            try:
                r = subprocess.run([str(exe)], capture_output=True, timeout=timeout, env=env)
            except subprocess.TimeoutExpired:
                return False
            if r.returncode != 0:
                return False
        return True


def pytest_survives(mutant: Mutant, selection: str) -> bool:
    """Rebuilds the extension with the mutant in place and runs the pytest selection."""
    original = mutant.file.read_text()
    lines = original.splitlines(keepends=True)
    lines[mutant.line - 1] = mutant.after + "\n"
    try:
        mutant.file.write_text("".join(lines))
        b = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-build-isolation", "-e", str(ROOT)],
                           capture_output=True)  # fmt: skip
        if b.returncode != 0:
            return False
        r = subprocess.run([sys.executable, "-m", "pytest", *shlex.split(selection)], cwd=ROOT, capture_output=True)
        return r.returncode == 0
    finally:
        mutant.file.write_text(original)


def read_equivalents(path: Path) -> dict[tuple[str, str, str], str]:
    """(file[@n], code before, code after) -> the reason the mutant is equivalent."""
    out: dict[tuple[str, str, str], str] = {}
    if not path.is_file():
        return out
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        parts = [p.strip() for p in line.split(" | ")]
        if len(parts) != 4 or not all(parts):
            raise SystemExit(f"{path}:{k}: expected 'file.c | before | after | reason'")
        out[(parts[0], parts[1], parts[2])] = parts[3]
    return out


def normal(key: tuple[str, str, str]) -> tuple[str, str, str]:
    """file.c means file.c@1."""
    return key if "@" in key[0] else (f"{key[0]}@1", key[1], key[2])


def equivalent_key(m: Mutant) -> tuple[str, str, str]:
    return (f"{m.file.name}@{m.nth}", m.before.strip(), m.after.strip())


def check_unique(todo: list[Mutant], equivalents: dict[tuple[str, str, str], str]) -> None:
    """An entry without @n must name a line of code that is in its file once."""
    repeated = {(m.file.name, m.before.strip()) for m in todo if m.nth > 1}
    for name, before, _ in equivalents:
        if "@" not in name and (name, before) in repeated:
            raise SystemExit(f"{name}: '{before}' is in the file more than once: say which ({name}@1, @2 ...)")


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--files", nargs="*", default=None, help="firmware/src file names (default: all)")
    ap.add_argument("--since", default=None, help="only lines changed since this git revision")
    ap.add_argument(
        "--rules", default=None, help="comma-separated rules (rel,eq,logic,arith,assign,incr,const,delete,negate)"
    )
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per test binary (a hang kills the mutant)")
    ap.add_argument("--pytest", default=None, help="also run this pytest selection against the cmocka survivors")
    ap.add_argument("--tests", nargs="*", default=None, help="only these test files or names (quick look)")
    ap.add_argument("--equivalents", type=Path, default=ROOT / "scripts" / "mutate_c_equivalents.txt",
                    help="the list of proven equivalent mutants")  # fmt: skip
    ap.add_argument("--min", type=float, default=90.0, help="the kill rate, %%, below which the exit status is 1")
    return ap.parse_args()


def collect(files: list[Path], since: str | None, rules: set[str] | None) -> list[Mutant]:
    """Every mutant of the files (of their lines changed since `since`, of these rules)."""
    todo = []
    for f in files:
        only = changed_lines(f, since) if since else None
        todo += [m for m in mutants_of(f, only) if rules is None or m.rule in rules]
    return todo


def plan(a: argparse.Namespace, files: list[Path]) -> tuple[list[Mutant], dict[str, list[int]], int]:
    """The mutants to run (the listed equivalents taken out and counted per file), with stale entries said."""
    rules = set(a.rules.split(",")) if a.rules else None
    todo = collect(files, a.since, rules)
    equivalents = read_equivalents(a.equivalents)
    check_unique(todo, equivalents)
    reasons = {normal(k): v for k, v in equivalents.items()}
    per_file: dict[str, list[int]] = {}
    for m in todo:
        per_file.setdefault(m.file.name, [0, 0, 0])[2] += equivalent_key(m) in reasons
    n_eq = sum(s[2] for s in per_file.values())
    print(f"{len(todo)} mutants in {len(files)} files, {n_eq} of them listed as equivalent (not run)")
    if a.since is None and rules is None:
        say_stale(reasons, {equivalent_key(m) for m in todo}, {f.name for f in files})
    return [m for m in todo if equivalent_key(m) not in reasons], per_file, n_eq


def say_stale(reasons: dict, keys: set, names: set[str]) -> None:
    """The listed equivalents of these files that match no mutant (the code changed under them)."""
    for key in sorted(set(reasons) - keys):
        if key[0].split("@")[0] in names:
            print(f"  stale equivalent (no such mutant): {' | '.join(key)}")


def run_mutant(b: Build, m: Mutant, a: argparse.Namespace, only: set[str] | None) -> bool | None:
    """True: the mutant survived; False: killed; None: it did not compile."""
    text = m.file.read_text().splitlines(keepends=True)
    text[m.line - 1] = m.after + "\n"
    obj = b.fw[m.file]
    if not b.compile(m.file, obj, "".join(text)):
        b.compile(m.file, obj)
        return None
    alive = b.survives(m.file, a.timeout, only)
    b.compile(m.file, obj)  # back to the original
    if alive and a.pytest:
        alive = pytest_survives(m, a.pytest)
    return alive


def run_all(
    todo: list[Mutant], per_file: dict[str, list[int]], a: argparse.Namespace, only: set[str] | None
) -> tuple[int, list[Mutant], int]:
    """Every mutant built and tested; the per-file counts updated. Returns (killed, survivors, stillborn)."""
    killed, survived, stillborn = 0, [], 0
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        b = Build(Path(d))
        for n, m in enumerate(todo, 1):
            alive = run_mutant(b, m, a, only)
            if alive is None:
                stillborn += 1
                continue
            stat = per_file[m.file.name]
            stat[1] += 1
            if alive:
                survived.append(m)
            else:
                killed += 1
                stat[0] += 1
            if n % 25 == 0:
                print(f"  {n}/{len(todo)} done, {killed} killed, {len(survived)} alive, {time.perf_counter() - t0:.0f} s",
                      flush=True)  # fmt: skip
    return killed, survived, stillborn


def main() -> int:
    a = parse_args()
    files = [SRC / f for f in a.files] if a.files else sorted(SRC.glob("*.c"))
    todo, per_file, n_eq = plan(a, files)
    only = set(a.tests) if a.tests else None
    killed, survived, stillborn = run_all(todo, per_file, a, only)
    total = killed + len(survived)
    rate = 100.0 * killed / total if total else 100.0
    for name, (k, t, e) in sorted(per_file.items()):
        pct = 100.0 * k / t if t else 100.0
        print(f"  {name:<22} {k:4d}/{t:<4d} killed  {pct:5.1f} %   ({e} equivalent not counted)")
    print(f"kill rate {rate:.1f} % ({killed} of {total}; {n_eq} equivalent; {stillborn} did not compile)"
          + (" -- only " + " ".join(sorted(only)) if only else ""))  # fmt: skip
    for m in survived:
        print("SURVIVED " + m.label())
    return 0 if rate >= a.min else 1


if __name__ == "__main__":
    sys.exit(main())
