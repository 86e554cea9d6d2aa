#!/usr/bin/env python3
"""Worst-case stack of the STM32F4 image from GCC's call graphs.

    tools/stack-stm32f4.py --limit BYTES FILE.o ...

Each FILE.o has its FILE.ci beside it: every source of the image
(firmware/core, proto, app, ports/stm32f4) compiled with -fstack-usage
-fcallgraph-info=su and the image's flags. For each entry point the deepest
call chain is summed from the functions' own frames. An indirect call (the
app calling its port's function pointers, the bisection calling its
predicate) counts as the deepest of the functions it may reach: those whose
address the calling function or its caller takes (an R_ARM_ABS32 / MOVW /
MOVT relocation in its code: the caller that passes a predicate to the
bisection), those whose address is stored in data (outside the vector
table), and the port's functions that the app calls through pb_port_t
(--port-functions, stored there by pb_stm_can_port at boot). Functions outside these files (libgcc, newlib's memcpy/sqrtf,
...) have no frame here: --extern-allowance bytes cover them, once.

The stack holds, at worst: the main context (Reset_Handler -> main), an
exception frame with FP state (26 words + alignment: 108 bytes), the
deepest planning handler (PendSV, the lowest priority), another frame, the
deepest CAN-priority handler, another frame, the tick (TIM2, the highest),
one more frame for a fault, and the allowance. The
check fails if that exceeds --limit (the linker script's PB_STACK_SIZE), if
any frame is dynamic or unbounded, or if there is recursion.
"""
import argparse
import re
import subprocess
import sys

FRAME = 108  # exception entry with FP context: 8 + 18 words, + 4 alignment

NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
SIZE = re.compile(r'\\n(\d+) bytes \(([^)]*)\)')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=lambda v: int(v, 0), required=True)
    ap.add_argument("--readelf", default="arm-none-eabi-readelf")
    ap.add_argument("--port-functions", default="stm_send,stm_recv,pb_stm_now_us")
    ap.add_argument("--extern-allowance", type=int, default=256)
    ap.add_argument("--tick-forbids", default="",
                    help="comma-separated functions TIM2_IRQHandler must not reach "
                         "(issue 13: the tick never plans)")
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()

    size, kind, edges = {}, {}, {}
    taken_by, global_taken = {}, set(a.port_functions.split(","))
    for obj in a.files:
        rel = subprocess.run([a.readelf, "-rW", obj], check=True, capture_output=True, text=True).stdout
        section = ""
        for line in rel.splitlines():
            m = re.match(r"Relocation section '([^']+)'", line)
            if m:
                section = m.group(1)
                continue
            f = line.split()
            if len(f) >= 5 and re.match(r"R_ARM_(ABS32|THM_MOVW_ABS_NC|THM_MOVT_ABS)$", f[2]) \
                    and section != ".rel.isr_vector":
                name = f[4][len(".text."):] if f[4].startswith(".text.") else f[4]
                if section.startswith(".rel.text."):
                    taken_by.setdefault(section[len(".rel.text."):], set()).add(name)
                else:
                    global_taken.add(name)
        path = obj[:-2] + ".ci" if obj.endswith(".o") else obj
        with open(path) as f:
            for line in f:
                m = NODE.search(line)
                if m:
                    s = SIZE.search(m.group(2))
                    if s:
                        size[m.group(1)] = int(s.group(1))
                        kind[m.group(1)] = s.group(2)
                    continue
                m = EDGE.search(line)
                if m:
                    edges.setdefault(m.group(1), set()).add(m.group(2))

    def short(t):
        return t.rsplit(":", 1)[-1]

    by_name = {}
    for t in size:
        by_name.setdefault(short(t), []).append(t)

    def resolve(t, avail):
        """An edge target: a node of its own, or a global defined elsewhere."""
        if t in size:
            return [t]
        if t == "__indirect_call":
            out = []
            for n in sorted(avail | global_taken):
                out += by_name.get(n, [])
            return out
        return by_name.get(short(t), [])  # external (libc, libgcc): none

    problems = [f"{short(t)}: {k} frame" for t, k in kind.items() if k != "static"]
    memo = {}

    def deepest(t, path, avail):
        if t in path:
            problems.append("recursion: " + " -> ".join(short(p) for p in path + (t,)))
            return 0, [t]
        own = frozenset(taken_by.get(short(t), ()))
        if (t, avail) in memo:
            return memo[(t, avail)]
        best, chain = 0, []
        for c in sorted(edges.get(t, ())):
            for r in resolve(c, avail | own):
                d, ch = deepest(r, path + (t,), own)
                if d > best:
                    best, chain = d, ch
        memo[(t, avail)] = (size.get(t, 0) + best, [t] + chain)
        return memo[(t, avail)]

    def root(name):
        ts = by_name.get(name)
        if not ts:
            problems.append(f"entry point {name} not found")
            return 0, []
        return deepest(ts[0], (), frozenset())

    def reach(name):
        """Every function name reachable from entry point name (as deepest)."""
        seen, todo = set(), [(t, frozenset()) for t in by_name.get(name, [])[:1]]
        while todo:
            t, avail = todo.pop()
            if t in seen:
                continue
            seen.add(t)
            own = frozenset(taken_by.get(short(t), ()))
            for c in sorted(edges.get(t, ())):
                for r in resolve(c, avail | own):
                    todo.append((r, own))
        return {short(t) for t in seen}

    if a.tick_forbids:
        got = reach("TIM2_IRQHandler")
        want = [n for n in a.tick_forbids.split(",") if n]
        bad = sorted(g for g in got for n in want if g == n or g.startswith(n + "."))
        if bad:
            problems.append("the tick (TIM2_IRQHandler) reaches " + ", ".join(bad))
        else:
            print(f"stack: the tick (TIM2_IRQHandler, {len(got)} functions) reaches none of "
                  + ", ".join(want))

    print("stack: called through pointers: " + " ".join(sorted(
        n for n in global_taken.union(*taken_by.values()) if n in by_name)))
    # Issue 13: PendSV (planning) is the lowest priority, the CAN handlers
    # preempt it, TIM2 (the tick) preempts them all: each level nests.
    groups = [("main context", ["Reset_Handler"]), ("planning", ["PendSV_Handler"]),
              ("CAN priority", ["CAN1_RX0_IRQHandler", "CAN1_SCE_IRQHandler"]),
              ("tick priority", ["TIM2_IRQHandler"])]
    total = 0
    for i, (label, names) in enumerate(groups):
        d, ch = max((root(n) for n in names), key=lambda x: x[0])
        if i:
            total += FRAME
        total += d
        print(f"stack: {label:13s} {d:5d} B  {' -> '.join(short(c) for c in ch)}")
    total += FRAME + a.extern_allowance
    print(f"stack: worst case {total} B ({len(groups)} exception frames of {FRAME} B with FP state, "
          f"{a.extern_allowance} B for library code) of {a.limit} B reserved")
    for p in sorted(set(problems)):
        print("stack: FAIL:", p)
    if problems or total > a.limit:
        if total > a.limit:
            print(f"stack: FAIL: {total} B > {a.limit} B (PB_STACK_SIZE in the linker script)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
