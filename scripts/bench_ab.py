#!/usr/bin/env python3
"""Old build against new build: the markdown table of scripts/bench_ab.sh's output folder.

    python3 scripts/bench_ab.py OUT_DIR > OUT_DIR/ab.md

OUT_DIR holds what bench_ab.sh wrote:
  old_<W>_r<round>.jsonl, new_<W>_r<round>.jsonl   one sabre_bench process each
  cg_old_insert.out, cg_new_insert.out, ...        callgrind outputs of W3 (one function collected)
  cg_old_insert.jsonl, ...                         sabre_bench's W3 lines of those runs
  machine.txt                                      the header (date, binaries, load)

Wall times: a row per configuration; each process reports the median of its reps, a cell is the
median over the rounds, (min-max) the spread of the rounds. The change is new / old - 1; "within"
means |change| <= 5%. Results that must not change (voxel counts, memory, hits, depths) are
compared between every old and every new process: "same" when they are equal everywhere.
Instructions: the collected Ir of the callgrind run divided by the calls the run made into the
collected function; "within" means new <= old * 1.02. Standard library only.
"""
import glob
import json
import os
import re
import statistics
import sys
from collections import defaultdict

from bench_tables import load   # JSON lines of one sabre_bench process

WALL_LIMIT = 5.0      # percent either way
INSTR_LIMIT = 2.0     # percent more instructions at most
REFERENCE = {"insert": 1258, "delete": 684}   # 0602e54 as recorded in its commit message

# workload -> (timed keys, keys whose values must be identical in old and new)
METRICS = {
    "W1_solid_sphere": (["build_ms"], ["active_voxels", "mem_bytes", "nodes", "count_ok"]),
    "W2_sphere_shell": (["build_ms"], ["active_voxels", "mem_bytes", "nodes", "count_ok"]),
    "W4_raycast": (["wall_ms"], ["hits", "depth_min", "depth_mean", "depth_max"]),
    "W6_gpu_frame": (["gpu_ms"], ["hits", "depth_min", "depth_mean", "depth_max"]),
    "W7_brush_edits": (["brush_ms", "add_ms_per_brush", "remove_ms_per_brush"],
                       ["voxels_changed", "count_ok", "upload_bytes"]),
    "W3_edits": ([], ["active_after_insert", "active_after_delete", "mem_bytes_after_insert",
                      "mem_bytes_after_delete", "mem_bytes_after_compact", "count_ok"]),
}


def config(j):
    """A readable name of one configuration (everything but the measured values)."""
    parts = []
    if j.get("variant") and j["workload"] != "W3_edits":
        parts.append(j["variant"])
    if j.get("target") and j["target"] != "W2_sphere_shell":
        parts.append(j["target"])
    if "d" in j:
        parts.append(f"d {j['d']}")
    if j.get("camera"):
        parts.append(j["camera"])
    if j.get("width") and j["workload"] == "W6_gpu_frame":
        parts.append(f"{j['width']}x{j['height']}")
    if j.get("shading"):
        parts.append(j["shading"])
    if isinstance(j.get("threads"), int):
        parts.append(f"{j['threads']} thr")
    return ", ".join(parts)


def fmt(v):
    if v is None:
        return "-"
    if abs(v) >= 100:
        return f"{v:,.1f}"
    if abs(v) >= 1:
        return f"{v:.2f}"
    return f"{v:.4f}"


def cell(vals):
    if not vals:
        return "-"
    m = statistics.median(vals)
    s = f"{fmt(m)}"
    if len(vals) > 1 and min(vals) != max(vals):
        s += f" ({fmt(min(vals))}-{fmt(max(vals))})"
    return s


def callgrind(path, fn):
    """(collected Ir, calls into fn) of one callgrind output file, or (None, None)."""
    if not os.path.exists(path):
        return None, None
    total, ids, calls = None, set(), 0
    pending = False
    with open(path) as f:
        for line in f:
            if line.startswith("totals:") or (total is None and line.startswith("summary:")):
                total = int(line.split()[1])
            m = re.match(r"c?fn=\((\d+)\)(?: (.*))?$", line.rstrip("\n"))
            if m:
                if m.group(2) == fn:
                    ids.add(m.group(1))
                pending = line.startswith("cfn=") and m.group(1) in ids
                continue
            if pending and line.startswith("calls="):
                calls += int(line.split()[0][6:])
            pending = False
    return total, calls or None


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out_dir = sys.argv[1]
    p = print
    if os.path.exists(os.path.join(out_dir, "machine.txt")):
        p("```")
        p(open(os.path.join(out_dir, "machine.txt")).read().rstrip())
        p("```")
        p("")

    # ---- wall times -----------------------------------------------------------------------
    timed = defaultdict(lambda: {"old": [], "new": []})   # (workload, config, key) -> values
    fixed = defaultdict(lambda: {"old": set(), "new": set()})
    order = []
    rounds = set()
    for side in ("old", "new"):
        paths = sorted(glob.glob(os.path.join(out_dir, f"{side}_W*_r*.jsonl")))
        paths += sorted(glob.glob(os.path.join(out_dir, f"cg_{side}_*.jsonl")))   # W3 under callgrind
        for path in paths:
            r = re.search(r"_r(\d+)\.jsonl$", path)
            if r:
                rounds.add(r.group(1))
            for j in load(path):
                w = j.get("workload")
                if w not in METRICS or j.get("skipped"):
                    continue
                keys, same = METRICS[w]
                c = config(j)
                for k in keys:
                    v = j.get(k)
                    if isinstance(v, (int, float)) and not isinstance(v, bool):
                        if (w, c, k) not in timed:
                            order.append((w, c, k))
                        timed[(w, c, k)][side].append(float(v))
                fixed[(w, c)][side].add(json.dumps({k: j.get(k) for k in same if k in j}, sort_keys=True))

    def same_results(w, c):
        f = fixed.get((w, c))
        if not f or not f["old"] or not f["new"]:
            return "-"
        return "same" if len(f["old"] | f["new"]) == 1 else "**DIFFER**"

    p(f"### Wall times: old against new, {len(rounds)} interleaved round(s), fresh processes")
    p("")
    p("Each process reports the median of its reps; a cell is the median over the rounds (min-max). "
      f"Change = new / old - 1; the rule is within +-{WALL_LIMIT:g}%.")
    p("")
    p("| workload | configuration | measure | old median | new median | change | within +-5%? | results |")
    p("|---|---|---|---|---|---|---|---|")
    fails, total = [], 0
    for w, c, k in order:
        t = timed[(w, c, k)]
        if not t["old"] or not t["new"]:
            p(f"| {w} | {c} | {k} | {cell(t['old'])} | {cell(t['new'])} | - | n/a | {same_results(w, c)} |")
            continue
        mo, mn = statistics.median(t["old"]), statistics.median(t["new"])
        ch = (mn / mo - 1.0) * 100.0 if mo else 0.0
        total += 1
        if abs(ch) <= WALL_LIMIT:
            verdict = "yes"
        else:
            verdict = "**no (slower)**" if ch > 0 else "no (faster)"
            fails.append(f"{w} {c} {k} {ch:+.1f}%")
        p(f"| {w} | {c} | {k} | {cell(t['old'])} | {cell(t['new'])} | {ch:+.1f}% | {verdict} | {same_results(w, c)} |")
    p("")
    p(f"Within +-{WALL_LIMIT:g}%: {total - len(fails)} of {total} rows." + (" Outside: " + "; ".join(fails) + "." if fails else ""))
    differ = [f"{w} {c}" for (w, c), f in fixed.items() if f["old"] and f["new"] and len(f["old"] | f["new"]) != 1]
    p("Results (counts, memory, hits, depths) identical in every old and new process: " +
      ("yes." if not differ else "**no**: " + "; ".join(differ) + "."))
    p("")

    # ---- instruction counts ---------------------------------------------------------------
    p("### W3 instructions per call (callgrind, one function collected per run; exact)")
    p("")
    p(f"Per call = collected Ir / calls. Rule: new <= old x {1 + INSTR_LIMIT / 100:.2f}. "
      f"Reference recorded at 0602e54: {REFERENCE['insert']:,} / {REFERENCE['delete']:,}.")
    p("")
    p("| function | old Ir / calls | new Ir / calls | old per call | new per call | change | within +2%? |")
    p("|---|---|---|---|---|---|---|")
    notes = []
    for op, fn in (("insert", "SBR_InsertVoxel"), ("delete", "SBR_DeleteVoxel")):
        (oi, oc), (ni, nc) = (callgrind(os.path.join(out_dir, f"cg_{s}_{op}.out"), fn) for s in ("old", "new"))
        if None in (oi, oc, ni, nc):
            p(f"| {fn} | {oi} / {oc} | {ni} / {nc} | - | - | - | n/a (missing) |")
            continue
        po, pn = oi / oc, ni / nc
        ch = (pn / po - 1.0) * 100.0
        ok = "yes" if ch <= INSTR_LIMIT else "**no**"
        p(f"| {fn} | {oi:,} / {oc:,} | {ni:,} / {nc:,} | {po:,.1f} | {pn:,.1f} | {ch:+.2f}% | {ok} |")
        if abs(po / REFERENCE[op] - 1.0) > 0.005:
            notes.append(f"the old build gives {po:,.1f} per {op} here against the {REFERENCE[op]:,} recorded")
    p("")
    if notes:
        p("Note: " + "; ".join(notes) + " (another host or build: the same run's old and new are what compare).")
        p("")
    w3 = [(w, c) for (w, c) in fixed if w == "W3_edits"]
    for w, c in w3:
        p(f"W3 results (counts, memory after inserts, deletes, compaction) old against new: {same_results(w, c)}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
