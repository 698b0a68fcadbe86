#!/usr/bin/env python3
"""Static check that no panic is reachable from the controller update.

usage: panic_check.py FIRMWARE.elf [OBJDUMP]

Disassembles the ELF (avr-objdump -d), builds the call graph from every
call, rcall, jmp and rjmp whose target lies in another function, and
follows it from the update windows (the functions whose mangled name holds
`5timed`: build the firmware with the feature `isolate-update` so that
`timed` is not inlined). Fails if a symbol naming `panic` (core::panicking::*,
rust_begin_unwind) is reachable, or if a reachable function makes an
indirect call (icall/ijmp), which the graph cannot follow. Also lists the
panic symbols present in the image at all, and which functions call them.
"""
import re
import subprocess
import sys

elf = sys.argv[1]
objdump = sys.argv[2] if len(sys.argv) > 2 else "avr-objdump"
text = subprocess.run([objdump, "-d", elf], capture_output=True, text=True, check=True).stdout

head = re.compile(r"^([0-9a-f]+) <(.+)>:$")
target = re.compile(r"\b(r?call|r?jmp)\b.*<([^>+]+)(\+0x[0-9a-f]+)?>")
indirect = re.compile(r"\b(e?icall|e?ijmp)\b")
calls, indirect_in, current = {}, set(), None
for line in text.splitlines():
    m = head.match(line)
    if m:
        current = m.group(2)
        calls.setdefault(current, set())
        continue
    if current is None:
        continue
    t = target.search(line)
    if t and t.group(2) != current:
        calls[current].add(t.group(2))
    if indirect.search(line):
        indirect_in.add(current)

def short(name):
    """Readable enough form of a v0-mangled Rust name: its identifiers joined by ::."""
    if not name.startswith("_R"):
        return name
    name = re.sub(r"Cs[0-9A-Za-z]+_", "C", name)  # crate disambiguators
    out, i = [], 0
    while i < len(name):
        m = re.match(r"([1-9][0-9]*)_?([A-Za-z_][A-Za-z0-9_]*)", name[i:])
        if m and len(m.group(2)) >= int(m.group(1)) >= 3 and (i == 0 or not name[i - 1].isdigit()):
            out.append(m.group(2)[: int(m.group(1))])
            i += len(m.group(1)) + int(m.group(1)) + (1 if m.group(0)[len(m.group(1))] == "_" else 0)
        else:
            i += 1
    return "::".join(out) or name


def is_panic(name):
    return "panic" in name or name == "rust_begin_unwind"

present = sorted(n for n in calls if is_panic(n))
callers = sorted({f for f, cs in calls.items() if not is_panic(f) and any(is_panic(c) for c in cs)})
print(
    f"panic symbols in the image: {len(present)}"
    + (f" (called from: {', '.join(short(c) for c in callers)})" if callers else "")
)

roots = [n for n in calls if "5timed" in n]
if not roots:
    print("panic_check: no update window (`timed`) in the image: build with --features isolate-update")
    sys.exit(1)
bad = 0
for root in roots:
    seen, stack, parent = {root}, [root], {root: None}
    while stack:
        f = stack.pop()
        for c in calls.get(f, ()):
            if c not in seen:
                seen.add(c)
                parent[c] = f
                stack.append(c)
    panics = [n for n in seen if is_panic(n)]
    indirect_hit = sorted(seen & indirect_in)
    label = short(root)
    if panics or indirect_hit:
        bad = 1
        for p in panics:
            chain, n = [], p
            while n:
                chain.append(n)
                n = parent[n]
            print(f"FAIL: {label}: panic reachable: {' <- '.join(short(c) for c in chain)}")
        for f in indirect_hit:
            print(f"FAIL: {label}: indirect call in {short(f)}: cannot follow")
    else:
        print(f"update path {label}: no panic reachable ({len(seen)} functions followed, no indirect calls)")
sys.exit(bad)
