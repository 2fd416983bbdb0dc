"""The table of a tools/rollout_study.py JSON, as in tools/notes-rollout.md: python tools/rollout_show.py OUT.json"""
import json
import sys

d = json.load(open(sys.argv[1]))
print("| robot | setting | late | unstable | med peak | med final qd | med err | /best med, max, >1.5 "
      "| /setting med, max, >1.5 | missed | s/line |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for r in d["table"]:
    n = r["runs"]
    sec = d["times"].get(r["robot"] + "|" + r["setting"], d["times"].get(r["setting"], 0)) / n
    print(f"| {r['robot']} | {r['setting']}{' (best fixed)' if r['best_fixed'] else ''} | {100 * r['late_share']:.1f} % "
          f"| {100 * r['unstable_share']:.1f} % | {r['median_peak_tau']:.1f} | {r['median_final_qd']:.3f} "
          f"| {r['median_max_error']:.1e} | {r['peak_over_best_median']:.2f}, {r['peak_over_best_max']:.3g}, "
          f"{r['much_worse_lines']} | {r.get('peak_over_setting_median', 0):.2f}, {r.get('peak_over_setting_max', 0):.3g}, "
          f"{r.get('much_worse_lines_setting')} | {r['unstable_where_fixed_stable']} | {sec:.2f} |")
tot: dict = {}
for k, v in d["times"].items():
    if "|" in k:
        rb, lab = k.split("|")
        tot.setdefault(rb, [0.0, 0.0])[lab.startswith("Rollout")] += v
print("\nwall", round(d["wall"]), "s; per robot (base settings s, rollout rows s):",
      {k: [round(a), round(b)] for k, (a, b) in tot.items()})
