#!/usr/bin/env python3
"""Where the cycles of the timed updates go.

usage: HARNESS_PROFILE=prof.txt harness FIRMWARE.elf EXPECTED.txt; profile.py FIRMWARE.elf prof.txt [UPDATES]

UPDATES: how many updates the profile holds (64; 64 - K with HARNESS_PROFILE_FROM=K).

Reads the harness's per-address profile (cycles and executions while PB5 is
high), maps addresses to functions with avr-nm, and prints per update: the
calls of each float routine (entries of avr-libc's __addsf3, __mulsf3, ...)
and the cycles by group, exclusive (a routine's own instructions only, so
the arithmetic inside sin/exp counts as arithmetic).
"""
import bisect
import re
import subprocess
import sys

elf, prof = sys.argv[1], sys.argv[2]
syms = []
for line in subprocess.run(["avr-nm", "-n", elf], capture_output=True, text=True, check=True).stdout.splitlines():
    p = line.split()
    if len(p) == 3 and p[1] in "tTwW":
        syms.append((int(p[0], 16), p[2]))
syms.sort()
addrs = [a for a, _ in syms]
entry = {a: n for a, n in syms}

rows = [tuple(int(v, 16) if i == 0 else int(v) for i, v in enumerate(l.split())) for l in open(prof)]
total = sum(c for _, c, _ in rows)

def group(name):
    if re.match(r"^__(add|sub|mul|div)sf3|^__fp_(split|round|zero|szero|mpack|nan|inf|pscA|pscB|norm)", name):
        return "float + - * / (avr-libc)"
    if re.match(r"^__(eq|ne|lt|le|gt|ge|unord|cmp)sf2|^__fp_cmp|^f(max|min)", name):
        return "float compare, min/max"
    if re.match(r"^(sin|cos|asin|acos|exp|sqrt|sqrtf|ldexp|modff?|frexp)$|^__fp_(sinus|rempio2|powser|powsodd|arccos|trunc|mintl|split1)", name):
        return "sin cos asin exp sqrt (own code)"
    if "mem" in name:
        return "memcpy / memset"
    if "compiler_builtins" in name or name.startswith("__"):
        return "other runtime (compiler-builtins)"
    return "controller code (loads, stores, branches)"

by_group, calls = {}, {}
updates = None
for a, c, h in rows:
    i = bisect.bisect_right(addrs, a) - 1
    name = syms[i][1] if i >= 0 else "?"
    by_group[group(name)] = by_group.get(group(name), 0) + c
    if a in entry and not entry[a].startswith("_R"):
        calls[entry[a]] = h
# Updates timed: entries of the controller's update window are not marked;
# use the number given by the harness (pulses), passed as argv[3] or 64.
updates = int(sys.argv[3]) if len(sys.argv) > 3 else 64
print(f"cycles per update: {total / updates:.0f}")
for g, c in sorted(by_group.items(), key=lambda x: -x[1]):
    print(f"  {c / updates:8.0f}  {100 * c / total:5.1f} %  {g}")
interesting = ["__addsf3", "__subsf3", "__mulsf3", "__divsf3", "sin", "cos", "asin", "exp", "sqrt", "sqrtf",
               "__truncdfsf2", "memcpy", "memset"]
print("calls per update: " + ", ".join(f"{n} {calls[n] / updates:.0f}" for n in interesting if n in calls))
