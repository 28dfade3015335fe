#!/usr/bin/env python3
"""Table of the convergence study (docs/accuracy.md): process statistics per law,
condition and steps per contact, mean and sd over the seeds found.
usage: bench/convergence/table.py [ROOT] [--json OUT]"""
import glob, json, os, statistics as st, sys

root = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else "data/dem/convergence"
STATS = [
    ("peak_mean_mpa", lambda s: s["top"]["stress_peak_mpa"]["mean"]),
    ("peak_p90_mpa", lambda s: s["top"]["stress_peak_mpa"]["p90"]),
    ("peak_p99_mpa", lambda s: s["top"]["stress_peak_mpa"]["p99"]),
    ("peak_max_mpa", lambda s: s["top"]["stress_peak_mpa"]["max"]),
    ("fast_mean_mpa", lambda s: s["top"]["fast_impacts"]["stress_peak_mpa"]["mean"]),
    ("top_impacts_per_s", lambda s: s["top"]["top_impacts_per_s"]),
    ("ke_rel_j_per_s", lambda s: s["top"]["ke_at_collision_rel_j_per_s"]),
    ("ke_lab_j_per_s", lambda s: s["top"]["ke_at_collision_lab_j_per_s"]),
]
rows = {}
for f in sorted(glob.glob(os.path.join(root, "*", "*", "summary.json"))):
    law = f.split(os.sep)[-3]
    name = f.split(os.sep)[-2]
    cond, rest = name.split("_spc")
    spc, seed = rest.split("_seed")
    s = json.load(open(f))
    key = (law, cond, int(spc))
    rows.setdefault(key, []).append(
        {k: g(s) for k, g in STATS} | {"wall_s": s["run"]["wall_time_s"], "dt_s": s["run"]["dt_s"], "seed": int(seed)}
    )
out = []
for (law, cond, spc), runs in sorted(rows.items()):
    r = {"law": law, "condition": cond, "steps_per_contact": spc, "seeds": len(runs),
         "dt_s": runs[0]["dt_s"], "wall_s": sum(x["wall_s"] for x in runs) / len(runs)}
    for k, _ in STATS:
        v = [x[k] for x in runs]
        r[k] = st.mean(v)
        r[k + "_sd"] = st.stdev(v) if len(v) > 1 else None
    out.append(r)
if "--json" in sys.argv:
    json.dump(out, open(sys.argv[sys.argv.index("--json") + 1], "w"), indent=1)
hdr = ["law", "condition", "spc", "n", "dt_s", "wall_s"] + [k for k, _ in STATS]
print(" | ".join(hdr))
for r in out:
    cells = [r["law"], r["condition"], str(r["steps_per_contact"]), str(r["seeds"]), f"{r['dt_s']:.3e}", f"{r['wall_s']:.0f}"]
    for k, _ in STATS:
        sd = r[k + "_sd"]
        cells.append(f"{r[k]:.4g}" + (f" ±{sd:.2g}" if sd is not None else ""))
    print(" | ".join(cells))

# Decision (docs/accuracy.md): a setting agrees with the finest when every statistic's
# seed mean is within max(1 % of the finest's, Z x the standard error of the difference),
# the seed sd pooled over all settings of that law and condition that have two or more
# seeds (so a setting run once, e.g. the costly finest, is compared with the spread its
# neighbours measured: the rule assumes one spread at every setting); Z = 2.74 is the
# two-sided 5 % normal quantile Bonferroni-corrected for the 8 statistics (a setting equal
# to the finest is called different in at most ~5 % of cases). The default is the
# cheapest setting that agrees in every condition of the law.
Z = 2.74
if "--decide" in sys.argv:
    by = {}
    for r in out:
        by.setdefault((r["law"], r["condition"]), []).append(r)
    verdict = {}
    for (law, cond), rs in sorted(by.items()):
        rs.sort(key=lambda r: r["steps_per_contact"])
        fine = rs[-1]
        print(f"\n{law} {cond}: finest {fine['steps_per_contact']} spc ({fine['seeds']} seeds)")
        for r in rs[:-1]:
            bad = []
            for k, _ in STATS:
                sds = [x[k + "_sd"] for x in rs if x[k + "_sd"] is not None]
                if not sds:
                    bad.append(k + "(no seed spread)")
                    continue
                sd = (sum(s * s for s in sds) / len(sds)) ** 0.5
                se = sd * (1 / r["seeds"] + 1 / fine["seeds"]) ** 0.5
                tol = max(0.01 * abs(fine[k]), Z * se)
                if abs(r[k] - fine[k]) > tol:
                    bad.append(f"{k} {100 * (r[k] / fine[k] - 1):+.1f} % (tol {100 * tol / abs(fine[k]):.1f} %)")
            ok = not bad
            verdict.setdefault(law, {}).setdefault(r["steps_per_contact"], []).append(ok)
            print(f"  {r['steps_per_contact']:>4} spc: {'agrees' if ok else 'differs: ' + '; '.join(bad)}")
    for law, v in verdict.items():
        good = [k for k, oks in sorted(v.items()) if all(oks) and len(oks) == len(set(c for (l, c) in by if l == law))]
        print(f"\n{law}: cheapest agreeing setting: {good[0] if good else 'none yet'} steps per contact")
