#!/usr/bin/env python3
"""Summarises old_vs_new lines ("old KEY VALUE ...", "new KEY VALUE ...") from
stdin: per column the median of each build and the median of the ratios
new/old of the rounds taken in pairs (round i of new against round i of old,
which ran next to each other, so host noise largely cancels)."""
import statistics
import sys

runs = {"old": [], "new": []}
for line in sys.stdin:
    words = line.split()
    if len(words) < 3 or words[0] not in runs:
        continue
    runs[words[0]].append({words[i]: float(words[i + 1]) for i in range(1, len(words) - 1, 2)})
pairs = min(len(runs["old"]), len(runs["new"]))
if pairs == 0:
    sys.exit("summarize.py: no old/new lines on stdin")
print(f"| column | old (median) | new (median) | new/old, median of {pairs} pairs |")
print("| --- | ---: | ---: | ---: |")
for key in runs["old"][0]:
    old = [r[key] for r in runs["old"][:pairs]]
    new = [r[key] for r in runs["new"][:pairs]]
    ratio = statistics.median(n / o for n, o in zip(new, old))
    print(f"| {key} | {statistics.median(old):.4g} | {statistics.median(new):.4g} | {ratio:.3f} |")
