#!/usr/bin/env python3
"""Tables of docs/experiments.md, sections 1-6, from the sweep CSVs in this folder.

Run from the repository root after the sweeps (see docs/experiments.md):
    python3 experiments/report.py            # every table, markdown
    PEG=path/to/peg python3 experiments/report.py
Each experiment NAME has two sweeps: NAME.toml (today's default agent, seeds
1001.., which no tuning used) and NAME-first.toml (the first specification's
agent: decision.route "straight", avoid "none", separation "share", on the
seeds of the first measurement). The tables are today's; the columns marked
"first spec" are the same groups of NAME-first.csv, for comparison.
A CSV too large for one file is kept as shards NAME.1.csv .. NAME.K.csv
(`peg sweep NAME.toml --shard K/N --out NAME.K.csv`); they are joined here.
Means and 95 % CIs come from `peg sweep FILE --summary --json --no-run`
(Student t; Wilson for rates). The extra columns computed here are paired
differences between runs of the same seed, the share of seeds whose
trajectory differs from a baseline setting, quantiles, and subsets of seeds.
"""
import atexit, csv, glob, json, math, os, shutil, subprocess, sys, tempfile
from collections import defaultdict

HERE = os.path.dirname(os.path.abspath(__file__))
PEG = os.environ.get("PEG", os.path.join(HERE, "..", "target", "release", "peg"))

TMP = tempfile.mkdtemp(prefix="peg-experiments-")
atexit.register(shutil.rmtree, TMP, True)

# Student t 0.975 quantiles for the paired differences (df -> t).
T975 = {29: 2.0452, 49: 2.0096, 99: 1.9842, 299: 1.9679}

FIRST = " (first spec)"


def csv_path(name):
    """NAME.csv, or its shards NAME.1.csv, NAME.2.csv, ... (and NAME.csv beside them, if a sweep
    wrote one) joined into a temporary file: one header, each key once."""
    whole = os.path.join(HERE, name + ".csv")
    shards = sorted(glob.glob(os.path.join(HERE, glob.escape(name) + ".[0-9]*.csv")))
    if not shards:
        return whole
    joined = os.path.join(TMP, name + ".csv")
    if not os.path.exists(joined):
        seen = set()
        with open(joined, "w") as out:
            for i, s in enumerate(([whole] if os.path.exists(whole) else []) + shards):
                with open(s) as f:
                    header = f.readline()
                    if i == 0:
                        out.write(header)
                    for line in f:
                        key = line.split(",", 1)[0]
                        if line.endswith("\n") and key not in seen:  # a torn last line is left out, as peg does
                            seen.add(key)
                            out.write(line)
    return joined


def has(name):
    return os.path.exists(os.path.join(HERE, name + ".toml")) and (
        os.path.exists(os.path.join(HERE, name + ".csv"))
        or glob.glob(os.path.join(HERE, glob.escape(name) + ".[0-9]*.csv")))


def summary(name, by=None):
    # --summary also draws a chart; it goes to a temporary folder, not beside the CSV.
    chart = os.path.join(TMP, name + ".png")
    cmd = [PEG, "sweep", os.path.join(HERE, name + ".toml"), "--out", csv_path(name),
           "--summary", "--json", "--no-run", "--chart", chart]
    if by:
        cmd += ["--by", by]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def rows(name):
    with open(csv_path(name), newline="") as f:
        return list(csv.DictReader(f))


def seeds_label(name):
    ss = sorted({int(r["seed"]) for r in rows(name)})
    return f"seeds {ss[0]}-{ss[-1]}"


def short(v):
    """`{ lethality = "low", penetrability = "high" }` -> `low` (the type-1 tables of experiment 3)."""
    if v.startswith('{ lethality = "') and v.endswith('", penetrability = "high" }'):
        return v[len('{ lethality = "'):-len('", penetrability = "high" }')]
    return v


def fmt_stat(g, col, digits=1):
    if g is None:
        return "-"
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


def groups_of(name, by=None):
    """{group values: group} of NAME's summary, or {} when NAME has no CSV."""
    if not has(name):
        return {}
    return {tuple(g["values"]): g for g in summary(name, by)["groups"]}


def table(name, cols, by=None, digits=1, title=None, first=()):
    """Today's summary of NAME; `first`: columns of NAME-first's same groups, marked "(first spec)"."""
    d = summary(name, by)
    f = groups_of(name + "-first", by) if first else {}
    heads = ([b.replace("obstacles.type1", "type-1 lethality") for b in d["by"]] + ["n"] + [c[1] for c in cols]
             + [c[1] + FIRST for c in first if f])
    print(f"\n**{title or name}** (`{name}.toml`, {seeds_label(name)}"
          + (f"; first spec: `{name}-first.toml`, {seeds_label(name + '-first')}" if f else "") + ")\n")
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for g in d["groups"]:
        fg = f.get(tuple(g["values"]))
        cells = ([short(v) for v in g["values"]] + [str(g["n"])] + [fmt_stat(g, c[0], digits) for c in cols]
                 + [fmt_stat(fg, c[0], digits) for c in first if f])
        print("| " + " | ".join(cells) + " |")


def mean_ci(xs):
    n = len(xs)
    m = sum(xs) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    t = T975.get(n - 1)
    if t is None:  # not in the table: the normal quantile, close enough above 100 degrees of freedom
        t = 1.96
    return m, t * sd / math.sqrt(n)


def learning_games(name, seeds_max=None):
    """{(violation_weight, map_weight): [{run: row}, ...]} over the seeds of NAME."""
    by = defaultdict(dict)
    for r in rows(name):
        if seeds_max and int(r["seed"]) > seeds_max:
            continue
        by[((r["learning.violation_weight"], r["learning.map_weight"]), r["seed"])][int(r["run"])] = r
    out = defaultdict(list)
    for (k, _), v in sorted(by.items()):
        out[k].append(v)
    return out


def learning_pairs(name, roles, cols=("violations", "reference_violations", "path_length")):
    """run k minus run 1 of the same seed and setting, today's agent, with the first spec's run 3 − run 1 beside."""
    today = learning_games(name)
    first = learning_games(name + "-first") if has(name + "-first") else {}
    print(f"\n**{name}: run k − run 1, same seed, mean ± 95 % CI** (today: {seeds_label(name)}"
          + (f"; first spec: {seeds_label(name + '-first')}" if first else "") + ")\n")
    heads = ["violation_weight, map_weight", "column", "run 2 − run 1", "run 3 − run 1", "seeds with run 3 < run 1"]
    if first:
        heads += ["run 3 − run 1" + FIRST, "seeds with run 3 < run 1" + FIRST]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))

    def diff(games, c, k):
        m, h = mean_ci([float(g[k][c]) - float(g[1][c]) for g in games])
        return f"{m:+.1f} ± {h:.1f}"

    for s, games in today.items():
        for role in roles:
            for col in cols:
                c = f"{role}.{col}"
                lower = sum(float(g[3][c]) < float(g[1][c]) for g in games)
                cells = [f"{s[0]}, {s[1]}", c, diff(games, c, 2), diff(games, c, 3), f"{lower}/{len(games)}"]
                if first:
                    fg = first[s]
                    if fg[0][1].get(c, "") == "":
                        cells += ["-", "-"]
                    else:
                        flower = sum(float(g[3][c]) < float(g[1][c]) for g in fg)
                        cells += [diff(fg, c, 3), f"{flower}/{len(fg)}"]
                print("| " + " | ".join(cells) + " |")


def learning_subset(name, roles, seeds_max):
    games = learning_games(name, seeds_max)
    print(f"\n**{name}, seeds 1..{seeds_max} only (mean ± 95 % CI)**\n")
    heads = ["violation_weight", "map_weight", "run", "n"] + [f"{ro}.{c}" for ro in roles for c in ("violations", "path_length")]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for s, gs in games.items():
        for run in (1, 2, 3):
            out = []
            for ro in roles:
                for c in ("violations", "path_length"):
                    m, h = mean_ci([float(g[run][f"{ro}.{c}"]) for g in gs])
                    out.append(f"{m:.1f} ± {h:.1f}")
            print("| " + " | ".join([s[0], s[1], str(run), str(len(gs))] + out) + " |")


def hashes(name, cols):
    return {(tuple(r[c] for c in cols), r["seed"]): r["trajectory_hash"] for r in rows(name)}


def differs_count(h, s, base):
    seeds = [sd for (k, sd) in h if k == s]
    return sum(h[(s, sd)] != h[(base, sd)] for sd in seeds), len(seeds)


def attributes(name, ag):
    """Path and violations per setting, with the share of seeds whose game differs from the base setting's."""
    cols = [f"agents.{ag}.armour", f"agents.{ag}.camouflage", "obstacles.type1"]
    base = ("high", "high", '{ lethality = "low", penetrability = "high" }')
    h = hashes(name, cols)
    d = summary(name)
    fn = name + "-first"
    fh, fg = (hashes(fn, cols), groups_of(fn)) if has(fn) else ({}, {})
    print(f"\n**{name}** (`{name}.toml`, {seeds_label(name)}): mean ± 95 % CI; *differs*: seeds whose trajectory "
          "differs from the base setting's (armour high, camouflage high, type-1 lethality low) on the same seed"
          + (f"; first spec: `{fn}.toml`, {seeds_label(fn)}" if fh else "") + "\n")
    heads = ["armour", "camouflage", "type-1 lethality", "n", "path", "violations", "reference violations", "ticks", "differs"]
    if fh:
        heads += ["path" + FIRST, "violations" + FIRST, "differs" + FIRST]
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for g in d["groups"]:
        s = tuple(g["values"])
        n, m = differs_count(h, s, base)
        cells = [short(v) for v in s] + [str(g["n"])] + [fmt_stat(g, c) for c in (
            "rover.path_length", "rover.violations", "rover.reference_violations", "ticks")] + [f"{n}/{m}"]
        if fh:
            fn_, fm = differs_count(fh, s, base)
            cells += [fmt_stat(fg.get(s), "rover.path_length"), fmt_stat(fg.get(s), "rover.violations"), f"{fn_}/{fm}"]
        print("| " + " | ".join(cells) + " |")


def differs(name, cols, base):
    """Per setting: share of seeds whose trajectory differs from the base setting's, same seed (first spec beside)."""
    h = hashes(name, cols)
    fh = hashes(name + "-first", cols) if has(name + "-first") else {}
    order = {"low": 0, "medium": 1, "high": 2}
    settings = sorted({k for k, _ in h}, key=lambda k: [order.get(short(v), 3) for v in k])
    print(f"\n**{name}: seeds whose trajectory differs from the base setting ({', '.join(short(b) for b in base)}), same seed**\n")
    heads = [c.replace("obstacles.type1", "type-1 lethality") for c in cols] + ["differs"] + (["differs" + FIRST] if fh else [])
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for s in settings:
        n, m = differs_count(h, s, base)
        cells = [short(v) for v in s] + [f"{n}/{m}"]
        if fh:
            fn_, fm = differs_count(fh, s, base)
            cells.append(f"{fn_}/{fm}")
        print("| " + " | ".join(cells) + " |")


def paired_diffs(name, key, base, other, c):
    by = defaultdict(dict)
    for r in rows(name):
        by[r["seed"]][r[key]] = r
    d = [float(g[other][c]) - float(g[base][c]) for g in by.values()]
    return d


def paired(name, key, base, other, cols):
    """other minus base, same seed: mean ± 95 % CI per column, today and first spec."""
    fn = name + "-first"
    first = has(fn)
    n = len(paired_diffs(name, key, base, other, cols[0]))
    print(f"\n**{name}: `{key}` = {other} minus {base}, same seed (n = {n}), mean ± 95 % CI**\n")
    heads = ["column", "difference", "seeds lower", "seeds equal"] + (["difference" + FIRST, "seeds equal" + FIRST] if first else [])
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for c in cols:
        d = paired_diffs(name, key, base, other, c)
        m, h = mean_ci(d)
        cells = [c, f"{m:+.1f} ± {h:.1f}", f"{sum(x < 0 for x in d)}/{len(d)}", f"{sum(x == 0 for x in d)}/{len(d)}"]
        if first:
            fd = paired_diffs(fn, key, base, other, c)
            fm, fh = mean_ci(fd)
            cells += [f"{fm:+.1f} ± {fh:.1f}", f"{sum(x == 0 for x in fd)}/{len(fd)}"]
        print("| " + " | ".join(cells) + " |")


def quantiles(name, key, col):
    """min, p10, median, p90, max per setting; the first spec's median beside."""
    fn = name + "-first"
    frs = rows(fn) if has(fn) else []

    def qs(rs, v):
        xs = sorted(float(r[col]) for r in rs if r[key] == v)
        q = lambda p: xs[min(len(xs) - 1, int(p * len(xs)))]
        return xs, q

    rs = rows(name)
    print(f"\n**{name}: `{col}` quantiles**\n")
    print(f"| {key} | min | p10 | median | p90 | max |" + (" median" + FIRST + " | p90" + FIRST + " |" if frs else ""))
    print("|---|---|---|---|---|---|" + ("---|---|" if frs else ""))
    for v in dict.fromkeys(r[key] for r in rs):
        xs, q = qs(rs, v)
        line = f"| {v} | {xs[0]:.0f} | {q(0.1):.0f} | {q(0.5):.0f} | {q(0.9):.0f} | {xs[-1]:.0f} |"
        if frs:
            _, fq = qs(frs, v)
            line += f" {fq(0.5):.0f} | {fq(0.9):.0f} |"
        print(line)


if __name__ == "__main__":
    # 1. learning
    for name, roles in (("learn-sim5", ["rover"]), ("learn-sim6", ["rover"]), ("learn-sim10", ["evader", "pursuer"])):
        cols = [(f"{ro}.{c}", f"{ro}.{c}") for ro in roles for c in ("violations", "reference_violations", "path_length")]
        first = [(f"{ro}.{c}", f"{ro}.{c}") for ro in roles for c in ("violations", "path_length")]
        if name == "learn-sim10":
            cols += [("outcome=captured", "captured"), ("outcome=reached", "reached")]
            first = [("evader.violations", "evader.violations"), ("pursuer.violations", "pursuer.violations"),
                     ("outcome=reached", "reached")]
        table(name, cols, first=first)
        nl = name.replace("learn", "nolearn")
        table(nl, cols, by="mode", title=nl + " (no learning)", first=first)
        learning_pairs(name, roles)
        if has(name + "-first"):
            # docs/learning.md's `peg learn --runs 4 --seeds 30` was measured with the first specification
            learning_subset(name + "-first", roles, 30)
    # 2. wetting
    for name in ("wetting-sim4", "wetting-default"):
        table(name, [("rover.path_length", "path"), ("ticks", "ticks"), ("rover.violations", "violations"),
                     ("rover.reference_violations", "reference violations"),
                     ("rover.euclidean_length", "euclidean"), ("outcome=reached", "reached")],
              first=[("rover.path_length", "path"), ("rover.violations", "violations"), ("outcome=reached", "reached")])
        paired(name, "decision.wetting", "true", "false", ["rover.path_length", "ticks", "rover.violations",
                                                           "rover.reference_violations"])
        quantiles(name, "decision.wetting", "rover.path_length")
    # 3. attributes
    for name, ag in (("attributes-sim1", "rover"), ("attributes-default", "evader")):
        attributes(name, ag)
        table(name, [("outcome=reached", "reached")], by=f"agents.{ag}.armour", title=f"{name}, reached, by armour",
              first=[("outcome=reached", "reached")])
    table("camouflage-pe", [("evader.path_length", "evader path"), ("evader.violations", "evader violations"),
                            ("outcome=captured", "captured"), ("outcome=reached", "reached")],
          first=[("evader.path_length", "evader path"), ("outcome=captured", "captured")])
    differs("camouflage-pe", ["agents.evader.camouflage"], ("high",))
    # 4. capture
    table("capture", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                      ("outcome=timeout", "timeout"), ("capture_tick", "capture tick")],
          first=[("outcome=captured", "captured")])
    table("capture", [("outcome=captured", "captured")], by="agents.pursuer.start", title="capture, densities pooled",
          first=[("outcome=captured", "captured")])
    table("capture", [("outcome=captured", "captured")], by="terrain.generator.obstacle_density",
          title="capture, starts pooled", first=[("outcome=captured", "captured")])
    table("capture-clutter", [("outcome=captured", "captured"), ("outcome=timeout", "timeout"), ("capture_tick", "capture tick"),
                              ("evader.path_length", "evader path"), ("pursuer.path_length", "pursuer path")],
          first=[("outcome=captured", "captured"), ("capture_tick", "capture tick")])
    # today's agent alone in the clutter of capture-clutter (single mode, no pursuer), against the first spec
    # and the previous agent (avoid "reference", fixed penalty, no route bonus)
    table("clutter-single", [("outcome=reached", "reached"), ("outcome=timeout", "timeout"), ("outcome=stuck", "stuck"),
                             ("rover.path_length", "path"), ("rover.reference_violations", "reference violations"),
                             ("rover.shortest_moves", "shortest path"), ("rover.safest_violations", "safest path's violations")],
          by="terrain.generator.obstacle_density,decision.route,decision.avoid")
    table("capture-regions", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                              ("capture_tick", "capture tick"), ("evader.path_length", "evader path")],
          first=[("outcome=captured", "captured"), ("evader.path_length", "evader path")])
    # 6. policies (section 5 is experiments/trace.py)
    table("policies-single", [("rover.path_length", "path"), ("rover.violations", "violations"),
                              ("rover.reference_violations", "reference violations"), ("ticks", "ticks"),
                              ("outcome=reached", "reached"), ("outcome=stuck", "stuck"), ("outcome=timeout", "timeout")],
          first=[("rover.path_length", "path"), ("rover.violations", "violations"), ("outcome=reached", "reached")])
    quantiles("policies-single", "agents.evader.policy", "rover.path_length")
    quantiles("policies-single", "agents.evader.policy", "rover.reference_violations")
    table("policies-single-nodelay", [("rover.path_length", "path"), ("rover.violations", "violations"),
                                      ("rover.reference_violations", "reference violations"),
                                      ("ticks", "ticks"), ("outcome=reached", "reached")],
          first=[("rover.path_length", "path"), ("ticks", "ticks"), ("outcome=reached", "reached")])
    table("policies-pe", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                          ("outcome=timeout", "timeout"), ("evader.reference_violations", "evader ref. viol."),
                          ("pursuer.reference_violations", "pursuer ref. viol."), ("capture_tick", "capture tick")],
          first=[("outcome=captured", "captured")])
    table("policies-pe-nodelay", [("outcome=captured", "captured"), ("outcome=reached", "evader reached"),
                                  ("evader.reference_violations", "evader ref. viol."),
                                  ("pursuer.reference_violations", "pursuer ref. viol.")],
          first=[("outcome=captured", "captured")])
