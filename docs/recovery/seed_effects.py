"""Seed (packing) effects in the recovery studies' runs, read from their ledgers.

    python3 docs/recovery/seed_effects.py

1. Unselected: the screening ledgers (`screen.jsonl`) run each draw's hidden set on seeds
   201-206 and, where it got that far, on the search seeds 1-8 and the held-out seeds
   101-108. For every draw run on 9 or more seeds, each seed's residual is its ln value less
   the draw's mean over its seeds, over their sd. A seed's mean residual over the draws is its
   packing's effect; the spread of those means, less their own noise, is the share of the seed
   scatter that a packing carries from one parameter set to the next.
2. The same draws, where run on both: the search seeds' mean less the held-out seeds'.
3. Selected: in each rock's ledger, the candidates run on the held-out seeds: the mean on the
   search seeds less the mean on the held-out ones, over the sd of both.
"""

import collections
import json
import math
import pathlib
import statistics as st

HERE = pathlib.Path(__file__).parent
MEASURES = ("tensile_strength_mpa", "peak_displacement_mm")


def draws(path):
    """The screening runs of each draw (a draw starts at seed 201): {seed: values}."""
    out = []
    for line in open(path):
        d = json.loads(line)
        if d["seed"] == 201 or not out:
            out.append({})
        r = d["result"]
        if not r.get("error") and r["values"].get(MEASURES[0], 0) > 0:
            out[-1][d["seed"]] = r["values"]
    return out


def effects(all_draws, measure):
    """Per seed: (mean standardised residual, its standard error, draws)."""
    res = collections.defaultdict(list)
    for v in all_draws:
        if len(v) < 9:
            continue
        xs = {s: math.log(x[measure]) for s, x in v.items()}
        m, sd = st.mean(xs.values()), st.stdev(xs.values())
        if sd > 0:
            for s, x in xs.items():
                res[s].append((x - m) / sd)
    return {s: (st.mean(r), st.stdev(r) / math.sqrt(len(r)), len(r)) for s, r in res.items() if len(r) > 2}


def unselected():
    screens = sorted(HERE.glob("**/screen.jsonl"))
    every = [d for p in screens for d in draws(p)]
    print(f"Screening ledgers: {', '.join(str(p.relative_to(HERE)) for p in screens)}; {len(every)} draws")
    for m in MEASURES:
        e = effects(every, m)
        means = [x[0] for x in e.values()]
        noise = st.mean(x[1] ** 2 for x in e.values())
        tau2 = max(0.0, st.variance(means) - noise)
        group = lambda seeds: st.mean(e[s][0] for s in seeds if s in e)
        print(f"\n{m}: per seed, mean residual ± SE (draws)")
        print("  " + "  ".join(f"{s}: {x[0]:+.2f} ± {x[1]:.2f} ({x[2]})" for s, x in sorted(e.items())))
        print(f"  packing share of the seed sd, sqrt(var(means) - mean SE^2): {math.sqrt(tau2):.2f}")
        print(f"  mean effect of search seeds 1-3: {group(range(1, 4)):+.2f}; of held-out 101-108: {group(range(101, 109)):+.2f}")


def groups():
    """Within the draws run on both, the search seeds' mean less the held-out seeds' mean."""
    every = [d for p in sorted(HERE.glob("**/screen.jsonl")) for d in draws(p)]
    print("\nHidden sets run on seeds 1-3 and 101-108: (mean 1-3 - mean 101-108) / sd, per draw")
    for m in MEASURES:
        gaps = []
        for v in every:
            a = [math.log(v[s][m]) for s in range(1, 4) if s in v]
            b = [math.log(v[s][m]) for s in range(101, 109) if s in v]
            if len(a) == 3 and len(b) == 8:
                sd = st.stdev([math.log(x[m]) for x in v.values()])
                gaps.append((st.mean(a) - st.mean(b)) / sd)
        print(f"  {m}: {st.mean(gaps):+.2f} ± {st.stdev(gaps) / math.sqrt(len(gaps)):.2f} SE over {len(gaps)} draws")


def selected():
    print("\nCandidates run on the held-out seeds: (search mean - held-out mean) / sd")
    gaps = collections.defaultdict(list)
    for ledger in sorted(HERE.glob("**/rock_*/ledger.jsonl")):
        by = collections.defaultdict(dict)
        for line in open(ledger):
            d = json.loads(line)
            if not d["result"].get("error"):
                by[tuple(round(v, 9) for _, v in d["params"])][d["seed"]] = d["result"]["values"]
        row = {m: [] for m in MEASURES}
        for runs in by.values():
            s = [x for k, x in runs.items() if k < 100]
            h = [x for k, x in runs.items() if 100 < k < 200]
            if len(s) >= 3 and len(h) >= 8:
                for m in MEASURES:
                    a, b = [x[m] for x in s], [x[m] for x in h]
                    row[m].append((st.mean(a) - st.mean(b)) / st.stdev(a + b))
        if row[MEASURES[0]]:
            print(f"  {ledger.parent.relative_to(HERE)}: " + "; ".join(f"{m.split('_')[0]} " + " ".join(f"{g:+.2f}" for g in row[m]) for m in MEASURES))
            for m in MEASURES:
                gaps[m].append(st.mean(row[m]))
    for m in MEASURES:
        g = gaps[m]
        print(f"  {m}: mean over {len(g)} rocks (one per rock) {st.mean(g):+.2f} ± {st.stdev(g) / math.sqrt(len(g)):.2f} SE")


if __name__ == "__main__":
    unselected()
    groups()
    selected()
