"""Medians of bench/user_build/run.sh's rounds and the user / -march ratios.

Reads lines "BUILD VARIANT NAME VALUE" (BUILD: user or march; VARIANT:
header or compiled) and "BUILD VARIANT # ..." comments; prints a Markdown
table, and the largest relative difference of the ARAP energies between the
builds (the results' agreement across ISAs).
"""
import statistics
import sys
from collections import defaultdict

values = defaultdict(list)
isa = {}
for line in sys.stdin:
    parts = line.split()
    if len(parts) < 3:
        continue
    build, variant = parts[0], parts[1]
    if parts[2] == "#":
        if len(parts) > 4 and parts[3] == "isa":
            isa[(build, variant)] = parts[4]
        continue
    if len(parts) == 4:
        values[(build, variant, parts[2])].append(float(parts[3]))

names = []
for (_, _, name) in values:
    if name not in names:
        names.append(name)
print("kernels ran on: " + ", ".join(f"{b} {v}: {i}" for (b, v), i in sorted(isa.items())))
print()
print("| figure | -march header-only | user header-only | ratio | -march compiled | user compiled | ratio |")
print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
worst = {}
for name in names:
    if name.endswith("_energy"):
        continue
    row = [name]
    for variant in ("header", "compiled"):
        m = values.get(("march", variant, name))
        u = values.get(("user", variant, name))
        if not m or not u:
            row += ["", "", ""]
            continue
        mm, uu = statistics.median(m), statistics.median(u)
        row += [f"{mm:.4g}", f"{uu:.4g}", f"{uu / mm:.3f}"]
        worst[(name, variant)] = uu / mm
    print("| " + " | ".join(row) + " |")
for name in names:
    if not name.endswith("_energy"):
        continue
    all_e = [e for (b, v, n), es in values.items() if n == name for e in es]
    ref = all_e[0]
    print(f"\n{name}: largest relative difference between builds and runs {max(abs(e - ref) / abs(ref) for e in all_e):.2e}")
if worst:
    (name, variant), r = max(worst.items(), key=lambda kv: kv[1])
    print(f"\nlargest user / -march ratio: {r:.3f} ({name}, {variant})")
