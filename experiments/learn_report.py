#!/usr/bin/env python3
"""Learning across runs (docs/experiments.md section 10): per setting and agent,
own and reference violations and path per run, run 3 / run 1 with a 95 % interval
(paired by seed), path against the no-learning baseline and arrivals.

    python3 experiments/learn_report.py LEARN.csv [NOLEARN.csv]

LEARN.csv: a sweep with `runs = 3` (columns `run`, `seed`, the swept keys); NOLEARN.csv:
the same scenario without learning (mode single or pe), matched by seed. Groups are the
swept columns (every column before `seed`). Intervals: Student t on the seeds' paired
differences; the ratio's interval is the difference's divided by the run-1 mean.
"""
import csv, math, sys
from collections import defaultdict

T975 = {9: 2.262, 19: 2.093, 29: 2.045, 39: 2.023, 49: 2.010, 99: 1.984}


def t975(df):
    return T975.get(df) or (1.96 + 2.5 / max(df, 1))


def mean_ci(xs):
    n = len(xs)
    m = sum(xs) / n
    if n < 2:
        return m, float("nan")
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    return m, t975(n - 1) * sd / math.sqrt(n)


def rows(path):
    with open(path) as f:
        r = csv.DictReader(f)
        cols = r.fieldnames
        return cols, list(r)


def main():
    cols, learn = rows(sys.argv[1])
    base = {}
    if len(sys.argv) > 2:
        _, nl = rows(sys.argv[2])
        base = {r["seed"]: r for r in nl}
    group_cols = cols[1:cols.index("seed")]
    agents = [a for a in ("rover", "evader", "pursuer") if a + ".violations" in cols]
    groups = defaultdict(lambda: defaultdict(dict))
    for r in learn:
        g = tuple(r[c] for c in group_cols)
        groups[g][r["seed"]][int(r["run"])] = r
    print("| " + " | ".join(group_cols) + " | agent | own v. run 1 / 2 / 3 | run 3 / run 1 (95 %) "
          "| ref. v. run 1 / 3 | path no-learn / run 1 / 3 | run 3 path / no-learn | reached run 1 / 2 / 3 (no-learn) |")
    print("|" + "---|" * (len(group_cols) + 7))
    for g, seeds in sorted(groups.items()):
        seeds = {s: v for s, v in seeds.items() if all(k in v for k in (1, 2, 3))}
        for a in agents:
            if not any(seeds[s][1].get(a + ".violations") for s in seeds):
                continue
            own = {k: [float(seeds[s][k][a + ".violations"]) for s in seeds] for k in (1, 2, 3)}
            ref = {k: [float(seeds[s][k][a + ".reference_violations"]) for s in seeds] for k in (1, 3)}
            path = {k: [float(seeds[s][k][a + ".path_length"]) for s in seeds] for k in (1, 3)}
            reach = {k: [seeds[s][k][a + ".reached"] == "true" for s in seeds] for k in (1, 2, 3)}
            m1 = sum(own[1]) / len(own[1])
            d, ci = mean_ci([x3 - x1 for x1, x3 in zip(own[1], own[3])])
            ratio = f"{(m1 + d) / m1:.2f} ± {ci / m1:.2f}" if m1 else "-"
            bl = [float(base[s][a + ".path_length"]) for s in seeds if s in base]
            blr = [base[s][a + ".reached"] == "true" for s in seeds if s in base]
            bpath = f"{sum(bl) / len(bl):.0f}" if bl else "-"
            pr = f"{(sum(path[3]) / len(path[3])) / (sum(bl) / len(bl)):.3f}" if bl else "-"
            rr = " / ".join(f"{100 * sum(reach[k]) / len(reach[k]):.0f}" for k in (1, 2, 3))
            if blr:
                rr += f" ({100 * sum(blr) / len(blr):.0f}) %"
            ms = lambda xs: sum(xs) / len(xs)
            print(f"| {' | '.join(g)} | {a} | {ms(own[1]):.1f} / {ms(own[2]):.1f} / {ms(own[3]):.1f} "
                  f"| {ratio} | {ms(ref[1]):.2f} / {ms(ref[3]):.2f} "
                  f"| {bpath} / {ms(path[1]):.0f} / {ms(path[3]):.0f} | {pr} | {rr} |")


main()
