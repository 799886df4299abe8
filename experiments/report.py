#!/usr/bin/env python3
"""Tables of docs/experiments.md from the sweep CSVs in this folder.

Run from the repository root after the sweeps (see docs/experiments.md):
    python3 experiments/report.py            # every table, markdown
    PEG=path/to/peg python3 experiments/report.py
Means and 95 % CIs come from `peg sweep FILE --summary --json --no-run`
(Student t; Wilson for rates). The extra columns computed here are paired
differences between runs of the same seed, the share of seeds whose
trajectory differs from a baseline setting, and subsets of seeds.
"""
import atexit, csv, json, math, os, shutil, subprocess, sys, tempfile
from collections import defaultdict

HERE = os.path.dirname(os.path.abspath(__file__))
PEG = os.environ.get("PEG", os.path.join(HERE, "..", "target", "release", "peg"))

CHARTS = tempfile.mkdtemp(prefix="peg-experiments-")
atexit.register(shutil.rmtree, CHARTS, True)

# Student t 0.975 quantiles for the paired differences (df -> t).
T975 = {29: 2.0452, 49: 2.0096, 99: 1.9842}


def summary(name, by=None):
    # --summary also draws a chart; it goes to a temporary folder, not beside the CSV.
    chart = os.path.join(CHARTS, name + ".png")
    cmd = [PEG, "sweep", os.path.join(HERE, name + ".toml"), "--out",
           os.path.join(HERE, name + ".csv"), "--summary", "--json", "--no-run", "--chart", chart]
    if by:
        cmd += ["--by", by]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def rows(name):
    with open(os.path.join(HERE, name + ".csv"), newline="") as f:
        return list(csv.DictReader(f))


def short(v):
    """`{ lethality = "low", penetrability = "high" }` -> `low` (the type-1 tables of experiment 3)."""
    if v.startswith('{ lethality = "') and v.endswith('", penetrability = "high" }'):
        return v[len('{ lethality = "'):-len('", penetrability = "high" }')]
    return v


def fmt_stat(g, col, digits=1):
    for s in g["stats"]:
        if s["column"] == col:
            if s["mean"] is None:
                return "-"
            if s["ci95"] is None or s["ci95"][0] is None:
                return f"{s['mean']:.{digits}f} (n={s['n']})"
            h = (s["ci95"][1] - s["ci95"][0]) / 2
            return f"{s['mean']:.{digits}f} ± {h:.{digits}f}"
    for r in g["rates"]:
        if r["column"] == col:
            lo, hi = r["ci95"]
            return f"{r['k']}/{r['n']} = {r['rate']:.2f} [{lo:.2f}, {hi:.2f}]"
    return "-"


def table(name, cols, by=None, digits=1, title=None):
    d = summary(name, by)
    heads = [b.replace("obstacles.type1", "type-1 lethality") for b in d["by"]] + ["n"] + [c[1] for c in cols]
    print(f"\n**{title or name}** (`{name}.toml`)\n")
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for g in d["groups"]:
        cells = [short(v) for v in g["values"]] + [str(g["n"])] + [fmt_stat(g, c[0], digits) for c in cols]
        print("| " + " | ".join(cells) + " |")


def mean_ci(xs):
    n = len(xs)
    m = sum(xs) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    return m, T975[n - 1] * sd / math.sqrt(n)


def learning_pairs(name, roles, seeds_max=None):
    """run k minus run 1 of the same seed and setting, and the plain means of a seed subset."""
    rs = rows(name)
    key = lambda r: (r["learning.violation_weight"], r["learning.map_weight"])
    by = defaultdict(dict)
    for r in rs:
        if seeds_max and int(r["seed"]) > seeds_max:
            continue
        by[(key(r), r["seed"])][int(r["run"])] = r
    settings = sorted({k for k, _ in by})
    label = f"seeds 1..{seeds_max}" if seeds_max else "all seeds"
    print(f"\n**{name}: run k − run 1, same seed ({label}), mean ± 95 % CI**\n")
    print("| violation_weight, map_weight | column | run 2 − run 1 | run 3 − run 1 | seeds with run 3 < run 1 |")
    print("|---|---|---|---|---|")
    for s in settings:
        games = [v for (k, _), v in by.items() if k == s]
        for role in roles:
            for col in ("violations", "path_length"):
                c = f"{role}.{col}"
                out = []
                for k in (2, 3):
                    m, h = mean_ci([float(g[k][c]) - float(g[1][c]) for g in games])
                    out.append(f"{m:+.1f} ± {h:.1f}")
                lower = sum(float(g[3][c]) < float(g[1][c]) for g in games)
                print(f"| {s[0]}, {s[1]} | {c} | {out[0]} | {out[1]} | {lower}/{len(games)} |")


def learning_subset(name, roles, seeds_max):
    rs = [r for r in rows(name) if int(r["seed"]) <= seeds_max]
    cells = defaultdict(list)
    for r in rs:
        cells[(r["learning.violation_weight"], r["learning.map_weight"], r["run"])].append(r)
    print(f"\n**{name}, seeds 1..{seeds_max} only (mean ± 95 % CI)**\n")
    heads = ["violation_weight", "map_weight", "run", "n"] + [f"{ro}.{c}" for ro in roles for c in ("violations", "path_length")]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for k in sorted(cells):
        g = cells[k]
        out = []
        for ro in roles:
            for c in ("violations", "path_length"):
                m, h = mean_ci([float(r[f"{ro}.{c}"]) for r in g])
                out.append(f"{m:.1f} ± {h:.1f}")
        print("| " + " | ".join(list(k) + [str(len(g))] + out) + " |")


def attributes(name, ag):
    """Path and violations per setting, with the share of seeds whose game differs from the base setting's."""
    cols = [f"agents.{ag}.armour", f"agents.{ag}.camouflage", "obstacles.type1"]
    base = ("high", "high", '{ lethality = "low", penetrability = "high" }')
    h = {(tuple(r[c] for c in cols), r["seed"]): r["trajectory_hash"] for r in rows(name)}
    d = summary(name)
    print(f"\n**{name}** (`{name}.toml`): mean ± 95 % CI; *differs*: seeds whose trajectory differs from the base setting's (armour high, camouflage high, type-1 lethality low) on the same seed\n")
    print("| armour | camouflage | type-1 lethality | n | path | violations | ticks | differs |")
    print("|---|---|---|---|---|---|---|---|")
    for g in d["groups"]:
        s = tuple(g["values"])
        seeds = [sd for (k, sd) in h if k == s]
        n = sum(h[(s, sd)] != h[(base, sd)] for sd in seeds)
        cells = [short(v) for v in s] + [str(g["n"])] + [fmt_stat(g, c) for c in ("rover.path_length", "rover.violations", "ticks")]
        print("| " + " | ".join(cells) + f" | {n}/{len(seeds)} |")


def differs(name, cols, base):
    """Per setting: share of seeds whose trajectory differs from the base setting's, same seed."""
    rs = rows(name)
    h = {(tuple(r[c] for c in cols), r["seed"]): r["trajectory_hash"] for r in rs}
    order = {"low": 0, "medium": 1, "high": 2}
    settings = sorted({k for k, _ in h}, key=lambda k: [order.get(short(v), 3) for v in k])
    print(f"\n**{name}: seeds whose trajectory differs from the base setting ({', '.join(short(b) for b in base)}), same seed**\n")
    print("| " + " | ".join(c.replace("obstacles.type1", "type-1 lethality") for c in cols) + " | differs |")
    print("|" + "---|" * (len(cols) + 1))
    for s in settings:
        seeds = [sd for (k, sd) in h if k == s]
        n = sum(h[(s, sd)] != h[(base, sd)] for sd in seeds)
        print("| " + " | ".join(short(v) for v in s) + f" | {n}/{len(seeds)} |")


def paired(name, key, base, other, cols):
    """other minus base, same seed: mean ± 95 % CI per column."""
    rs = rows(name)
    by = defaultdict(dict)
    for r in rs:
        by[r["seed"]][r[key]] = r
    print(f"\n**{name}: `{key}` = {other} minus {base}, same seed (n = {len(by)}), mean ± 95 % CI**\n")
    print("| column | difference | seeds lower | seeds equal |")
    print("|---|---|---|---|")
    for c in cols:
        d = [float(g[other][c]) - float(g[base][c]) for g in by.values()]
        m, h = mean_ci(d)
        print(f"| {c} | {m:+.1f} ± {h:.1f} | {sum(x < 0 for x in d)}/{len(d)} | {sum(x == 0 for x in d)}/{len(d)} |")


def quantiles(name, key, col):
    rs = rows(name)
    print(f"\n**{name}: `{col}` quantiles**\n")
    print(f"| {key} | min | p10 | median | p90 | max |")
    print("|---|---|---|---|---|---|")
    for v in dict.fromkeys(r[key] for r in rs):
        xs = sorted(float(r[col]) for r in rs if r[key] == v)
        q = lambda p: xs[min(len(xs) - 1, int(p * len(xs)))]
        print(f"| {v} | {xs[0]:.0f} | {q(0.1):.0f} | {q(0.5):.0f} | {q(0.9):.0f} | {xs[-1]:.0f} |")


if __name__ == "__main__":
    # 1. learning
    for name, roles in (("learn-sim5", ["rover"]), ("learn-sim6", ["rover"]), ("learn-sim10", ["evader", "pursuer"])):
        cols = [(f"{ro}.{c}", f"{ro}.{c}") for ro in roles for c in ("violations", "path_length")]
        if name == "learn-sim10":
            cols += [("outcome=captured", "captured"), ("outcome=reached", "reached")]
        table(name, cols)
        nl = name.replace("learn", "nolearn")
        table(nl, cols, by="mode", title=nl + " (no learning)")
        learning_pairs(name, roles)
        learning_subset(name, roles, 30)
    # 2. wetting
    for name in ("wetting-sim4", "wetting-default"):
        table(name, [("rover.path_length", "path"), ("ticks", "ticks"), ("rover.violations", "violations"),
                     ("rover.euclidean_length", "euclidean"), ("outcome=reached", "reached")])
        paired(name, "decision.wetting", "true", "false", ["rover.path_length", "ticks", "rover.violations"])
        quantiles(name, "decision.wetting", "rover.path_length")
    # 3. attributes
    for name, ag in (("attributes-sim1", "rover"), ("attributes-default", "evader")):
        attributes(name, ag)
        table(name, [("outcome=reached", "reached")], by=f"agents.{ag}.armour", title=f"{name}, reached, by armour")
    table("camouflage-pe", [("evader.path_length", "evader path"), ("evader.violations", "evader violations"),
                            ("outcome=captured", "captured"), ("outcome=reached", "reached")])
    differs("camouflage-pe", ["agents.evader.camouflage"], ("high",))
    # 4. capture
    table("capture", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                      ("outcome=timeout", "timeout"), ("capture_tick", "capture tick")])
    table("capture", [("outcome=captured", "captured")], by="agents.pursuer.start", title="capture, densities pooled")
    table("capture", [("outcome=captured", "captured")], by="terrain.generator.obstacle_density", title="capture, starts pooled")
    table("capture-clutter", [("outcome=captured", "captured"), ("capture_tick", "capture tick"),
                              ("evader.path_length", "evader path"), ("pursuer.path_length", "pursuer path")])
    table("capture-regions", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                              ("capture_tick", "capture tick"), ("evader.path_length", "evader path")])
    # 5. policies
    table("policies-single", [("rover.path_length", "path"), ("rover.euclidean_length", "euclidean"),
                              ("rover.violations", "violations"), ("ticks", "ticks"), ("outcome=reached", "reached"),
                              ("outcome=stuck", "stuck"), ("outcome=timeout", "timeout")])
    quantiles("policies-single", "agents.evader.policy", "rover.path_length")
    quantiles("policies-single", "agents.evader.policy", "rover.violations")
    table("policies-pe", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                          ("outcome=timeout", "timeout"), ("evader.violations", "evader viol."),
                          ("pursuer.violations", "pursuer viol."), ("capture_tick", "capture tick")])
    table("policies-single-nodelay", [("rover.path_length", "path"), ("rover.violations", "violations"),
                                      ("ticks", "ticks"), ("outcome=reached", "reached")])
    table("policies-pe-nodelay", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                                  ("evader.violations", "evader viol."), ("pursuer.violations", "pursuer viol.")])
