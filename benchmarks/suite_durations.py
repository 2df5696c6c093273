"""Where the test suite's time goes: the per-test durations of one pytest run, summed per file.

Run the suite with every duration reported, then give this script its output:

    python -m pytest tests -n 2 -q -p no:cacheprovider --durations=0 > suite.out
    python benchmarks/suite_durations.py suite.out [--top 10]

Prints the slowest tests (setup, call and teardown added up) and a table of the files by their
summed time, with each file's share of the total. Under xdist the sum is worker time (about twice
the wall time on 2 workers); on a shared machine every figure is inflated alike, so the ranking
is what to read.
"""
from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict

LINE = re.compile(r"^\s*([\d.]+)s\s+(setup|call|teardown)\s+(\S+?\.py)(::\S.*)?$")


def parse(lines) -> dict[str, float]:
    """Test id → seconds (its setup, call and teardown summed), from pytest's --durations table."""
    per_test: dict[str, float] = defaultdict(float)
    for ln in lines:
        m = LINE.match(ln)
        if m:
            per_test[m.group(3) + (m.group(4) or "")] += float(m.group(1))
    return per_test


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("output", help="a file holding pytest's output with --durations=0 ('-' for stdin)")
    p.add_argument("--top", type=int, default=10, help="how many tests and files to list (default 10)")
    args = p.parse_args(argv)
    fh = sys.stdin if args.output == "-" else open(args.output, encoding="utf-8", errors="replace")
    per_test = parse(fh)
    if not per_test:
        print("no durations found: run pytest with --durations=0", file=sys.stderr)
        return 2
    total = sum(per_test.values())
    per_file: dict[str, float] = defaultdict(float)
    for test, s in per_test.items():
        per_file[test.split("::")[0]] += s
    print(f"{len(per_test)} tests, {total:.1f} s summed\n\nslowest tests")
    for test, s in sorted(per_test.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{s:9.1f} s  {100 * s / total:5.1f} %  {test}")
    print("\nslowest files")
    for f, s in sorted(per_file.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"{s:9.1f} s  {100 * s / total:5.1f} %  {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
