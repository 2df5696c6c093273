"""Graph partitioning of a plate grid's elements against contiguous blocks of the element order.

    python benchmarks/parallel_partition.py [--sizes 64 256] [--ranks 2 4 8] [--json out.json]

For each plate (n × n elements), number of ranks, element order (the grid's row-major order, and a
pseudo-random permutation of it: a numbering without structure, like a mesh generator's) and
method (``contiguous``: today's blocks of the element order; ``ptscotch``: PT-Scotch through PETSc's
MatPartitioning, the only graph partitioner in the Debian PETSc 3.18), a fresh
``mpiexec -n R`` partitions the element graph (elements adjacent when they share a node) and
prints the edge cut (graph edges between ranks, and their share of all edges), the load balance
(largest part / mean part) and the largest rank's interface elements (its elements with a
neighbour elsewhere: the halo work). The reference for the cut is the ideal: p strips of a square
n × n grid cut 3n − 2 edges per strip boundary (sharing a node), so (p − 1)(3n − 2) in all; p
square blocks cut about 2(√p − 1)(3n − 2).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from parallel_memory import _env  # noqa: E402


def child(n: int, seed: int | None, method: str) -> None:
    from ancfgen.runtime.engines.petsc.engine import petsc
    from ancfgen.runtime.engines.petsc.partition import Order, partition, stats
    comm = petsc().COMM_WORLD
    order = Order(n, n, seed)
    k, part = partition(comm, order, method)
    st = stats(comm, order, k, part)
    if comm.getRank() == 0:
        print("RESULT " + json.dumps(st), flush=True)


def run(n: int, ranks: int, seed: int | None, method: str) -> dict:
    cmd = ["mpiexec", "-n", str(ranks), sys.executable, os.path.abspath(__file__), "--child", str(n),
           "none" if seed is None else str(seed), method]
    p = subprocess.run(cmd, env=_env(), capture_output=True, text=True)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"{' '.join(cmd)} failed:\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--ranks", type=int, nargs="+", default=[2, 4, 8])
    ap.add_argument("--json")
    ap.add_argument("--child", nargs=3)
    a = ap.parse_args()
    if a.child:
        child(int(a.child[0]), None if a.child[1] == "none" else int(a.child[1]), a.child[2])
        return
    rows = []
    print("| plate | ranks | element order | method | edge cut | cut / edges | balance | interface elements (max rank) | cut / strips' |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for n in a.sizes:
        for r in a.ranks:
            strips = (r - 1) * (3 * n - 2)
            for seed, name in ((None, "grid"), (1, "random")):
                for method in ("contiguous", "ptscotch"):
                    st = run(n, r, seed, method)
                    rows.append(dict(n=n, ranks=r, order=name, method=method, **st))
                    print(f"| {n}² | {r} | {name} | {method} | {st['cut']:,} | {st['cut_fraction']:.3f} | "
                          f"{st['balance']:.3f} | {st['interface_max']:,} | {st['cut'] / strips:.2f} |", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
