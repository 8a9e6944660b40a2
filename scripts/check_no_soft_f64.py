"""No software double precision reachable from a function of an ARM ELF.

The Cortex-M4F's FPU is single precision: any f64 operation becomes a call
into the soft-float library (__aeabi_dadd, __aeabi_dmul, __aeabi_f2d, ...).
This walks the static call graph of the disassembly (``arm-none-eabi-objdump
-d``: every ``bl``/``b``/``b.w``/``cbz`` ... to a symbol) from the root
function and fails when a soft-f64 routine is reachable, printing one call
chain to it.

Usage: python3 scripts/check_no_soft_f64.py ELF [ROOT_SUBSTRING | --all]
  ROOT_SUBSTRING (default ``10Controller4step``) selects the root by its
  mangled name; exactly one function must match. ``--all``: no soft-f64
  routine anywhere in the ELF (the firmware, whose fat LTO inlines the step).
Exit status: 0 clean, 1 soft f64 reachable, 2 bad usage / root not found.
Indirect calls (``blx rN``) cannot be followed; their count is printed.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections import deque

# __aeabi_dadd/dsub/dmul/ddiv/dcmp*/d2f/d2iz/..., __aeabi_f2d/i2d/ui2d/l2d/ul2d,
# and the libgcc names of the same (__adddf3, __extendsfdf2, __ltdf2, ...).
SOFT_F64 = re.compile(r"^(__aeabi_(d[a-z0-9]+|[a-z0-9]*2d)|__\w+df[23]|__extendsfdf2|__truncdfsf2|__float\w*df|__fix\w*df\w*)$")
FUNC = re.compile(r"^([0-9a-f]+) <(.+)>:$")
BRANCH = re.compile(
    r"^\s*[0-9a-f]+:\s+(?:bl|blx|b|b\.w|b\.n|b[a-z]{2}(?:\.w|\.n)?|cbn?z)\s+(?:r\d+,\s*)?[0-9a-f]+ <([^>+]+)(?:\+0x[0-9a-f]+)?>"
)
INDIRECT = re.compile(r"^\s*[0-9a-f]+:\s+blx\s+r\d+")


def call_graph(elf: str) -> tuple[dict[str, set[str]], dict[str, int]]:
    """Callees and indirect-call counts of every function in `elf`."""
    out = subprocess.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf], check=True, capture_output=True, text=True).stdout
    graph: dict[str, set[str]] = {}
    indirect: dict[str, int] = {}
    current = None
    for line in out.splitlines():
        m = FUNC.match(line)
        if m:
            current = m.group(2)
            graph.setdefault(current, set())
            continue
        if current is None:
            continue
        b = BRANCH.match(line)
        if b and b.group(1) != current:
            graph[current].add(b.group(1))
        elif INDIRECT.match(line):
            indirect[current] = indirect.get(current, 0) + 1
    return graph, indirect


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    elf = argv[1]
    root_key = argv[2] if len(argv) == 3 else "10Controller4step"
    graph, indirect = call_graph(elf)
    if root_key == "--all":
        bad = sorted(f for f in graph if SOFT_F64.match(f))
        print(f"check_no_soft_f64: {len(graph)} functions in {elf}, soft-f64 routines: {len(bad)} {bad[:8]}")
        return 1 if bad else 0
    roots = [f for f in graph if root_key in f]
    if len(roots) != 1:
        print(f"check_no_soft_f64: {len(roots)} functions in {elf} match {root_key!r}: {roots[:5]}", file=sys.stderr)
        return 2
    root = roots[0]
    parent: dict[str, str | None] = {root: None}
    queue = deque([root])
    while queue:
        f = queue.popleft()
        for g in sorted(graph.get(f, ())):
            if g not in parent:
                parent[g] = f
                queue.append(g)
    bad = sorted(f for f in parent if SOFT_F64.match(f))
    n_indirect = sum(indirect.get(f, 0) for f in parent)
    print(
        f"check_no_soft_f64: {len(parent)} functions reachable from {root_key} in {elf} "
        f"({n_indirect} indirect calls not followed), soft-f64 routines reachable: {len(bad)}"
    )
    for f in bad:
        chain = [f]
        while (p := parent[chain[-1]]) is not None:
            chain.append(p)
        print("  FAIL " + " <- ".join(reversed(chain)), file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
