import json, sys
d = json.load(open(sys.argv[1]))
cols = ["late_share","unstable_share","median_peak_tau","median_final_qd","median_max_error","peak_over_best_median","peak_over_best_max","much_worse_lines","peak_over_setting_median","peak_over_setting_max","much_worse_lines_setting","unstable_where_fixed_stable"]
print("| robot | setting | late | unstable | med peak | med final qd | med err | /best med, max, >1.5 | /setting med, max, >1.5 | missed | s/line |")
for r in d["table"]:
    f = lambda k: r.get(k)
    n = r["runs"]
    print(f"| {r['robot']} | {r['setting']}{' (best fixed)' if r['best_fixed'] else ''} | {100*r['late_share']:.1f} % | {100*r['unstable_share']:.1f} % | {r['median_peak_tau']:.1f} | {r['median_final_qd']:.3f} | {r['median_max_error']:.1e} | {r['peak_over_best_median']:.2f}, {r['peak_over_best_max']:.3g}, {r['much_worse_lines']} | {r.get('peak_over_setting_median',0):.2f}, {r.get('peak_over_setting_max',0):.3g}, {r.get('much_worse_lines_setting')} | {r['unstable_where_fixed_stable']} | {d['times'].get(r['robot']+'|'+r['setting'], d['times'].get(r['setting'],0))/n:.2f} |")
print("wall", round(d["wall"]))

tot = {}
for k, v in d["times"].items():
    if "|" in k:
        rb, lab = k.split("|"); tot.setdefault(rb, [0, 0]); tot[rb][lab.startswith("Rollout")] += v
print("per robot (base settings s, rollout s):", {k: [round(a), round(b)] for k, (a, b) in tot.items()})
