#!/usr/bin/env python3
"""Side-by-side markdown tables, Sabre vs OpenVDB, from the JSONL of sabre_bench and vdb_bench.

    python3 scripts/bench_tables.py SABRE.jsonl OPENVDB.jsonl > tables.md

Both files may hold several runs (scripts/bench_compare.sh --runs N concatenates them): lines with
the same (workload, d, method, threads, camera) are grouped, and a table cell shows the median of
the runs' medians, with (min-max) over the runs when there is more than one. Standard library only.

Targets (from the performance issue), evaluated where the data is present:
  W1 d=12: Sabre mem <= 0.3x OpenVDB's (the tile-aware MaskGrid, the smaller of the two OpenVDB
           grids), and build time <= 1.5x OpenVDB's tile-aware build (single-threaded in the peer).
  W2 d=12: <= 1.5 bytes/voxel, and build time <= OpenVDB's at the same thread count.
  W4:      Mrays/s >= 3x OpenVDB's (NodeLevel=2 HDDA) on the close camera, >= 1.5x on the far
           camera, at 1 and 2 threads.
"""
import json
import statistics
import sys
from collections import defaultdict

VDB_W1_TILE = "masktree_tile_voxelize"
VDB_W1_LS = "createLevelSetSphere(hw=3)+sdfInteriorMask"
VDB_W4 = "VolumeRayIntersector<MaskGrid,2>"  # prefix of the default HDDA method name
TARGET_D = 12


def load(path):
    lines = []
    with open(path) as f:
        for n, raw in enumerate(f, 1):
            raw = raw.strip()
            if not raw.startswith("{"):
                continue
            try:
                lines.append(json.loads(raw))
            except json.JSONDecodeError as e:
                print(f"warning: {path}:{n}: {e}", file=sys.stderr)
    return lines


class Group:
    """All lines of one configuration across runs."""

    def __init__(self):
        self.lines = []

    def add(self, j):
        self.lines.append(j)

    def vals(self, key):
        return [j[key] for j in self.lines if isinstance(j.get(key), (int, float)) and not isinstance(j.get(key), bool)]

    def med(self, key):
        v = self.vals(key)
        return statistics.median(v) if v else None

    def spread(self, key):
        v = self.vals(key)
        return (min(v), max(v)) if len(v) > 1 and min(v) != max(v) else None

    def first(self, key):
        for j in self.lines:
            if key in j:
                return j[key]
        return None

    def all_true(self, key):
        v = [j.get(key) for j in self.lines if key in j]
        return bool(v) and all(x is True for x in v)


def index(lines, method_filter=None):
    """{(workload, d, threads, camera): Group} for one library, optionally one method."""
    groups = defaultdict(Group)
    for j in lines:
        w = j.get("workload", "")
        if j.get("skipped") or w in ("info", "done"):
            continue
        if method_filter is not None and not method_filter(j):
            continue
        key = (w, j.get("d"), j.get("threads"), j.get("camera"))
        groups[key].add(j)
    return groups


def fmt(v, digits=1):
    if v is None:
        return "-"
    if isinstance(v, int) or (isinstance(v, float) and v.is_integer() and abs(v) >= 1000):
        return f"{int(v):,}"
    return f"{v:,.{digits}f}"


def cell(g, key, digits=1):
    if g is None:
        return "-"
    m = g.med(key)
    if m is None:
        return "-"
    s = g.spread(key)
    out = fmt(m, digits)
    if s:
        out += f" ({fmt(s[0], digits)}-{fmt(s[1], digits)})"
    return out


def ratio(a, b, digits=2):
    if a is None or b is None or b == 0:
        return None
    return a / b


def fr(r, digits=2):
    return "-" if r is None else f"{r:.{digits}f}x"


def yes(ok):
    return "**yes**" if ok else "**no**"


def info_line(lines):
    for j in lines:
        if j.get("workload") == "info":
            return j
    return {}


def skipped(lines):
    return [j for j in lines if j.get("skipped")]


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    sab_lines, vdb_lines = load(sys.argv[1]), load(sys.argv[2])
    sab = index(sab_lines)
    vdb_tile = index(vdb_lines, lambda j: j.get("method") == VDB_W1_TILE)
    vdb_ls = index(vdb_lines, lambda j: j.get("method") == VDB_W1_LS)
    vdb_w2 = index(vdb_lines, lambda j: j.get("workload") == "W2_sphere_shell")
    vdb_w4 = index(vdb_lines, lambda j: str(j.get("method", "")).startswith(VDB_W4))

    si, vi = info_line(sab_lines), info_line(vdb_lines)
    out = []
    p = out.append
    p(f"Sabre {si.get('sabre_version', '?')} ({si.get('build_type', '?')}, {si.get('compiler', '?')}, "
      f"{si.get('entries_per_block', '?')} entries/block) vs OpenVDB {vi.get('openvdb_version', '?')} "
      f"(TBB {vi.get('tbb_version', '?')}, {vi.get('compiler', '?')}); CPU \"{si.get('cpu', '?')}\", "
      f"nproc {si.get('nproc', '?')}; reps per process: Sabre {si.get('reps', '?')}, OpenVDB {vi.get('reps', '?')}.")
    p("")

    # ---- W1 ---------------------------------------------------------------------------------
    p("### W1 solid_sphere (build ms: median; mem: bytes the structure holds)")
    p("")
    p(f"OpenVDB tile = `{VDB_W1_TILE}` (single-threaded, MaskGrid); OpenVDB LS = `{VDB_W1_LS}` "
      "(BoolGrid, at the same thread count). Target at d = 12: Sabre mem <= 0.3x OpenVDB tile mem and "
      "build <= 1.5x OpenVDB tile build.")
    p("")
    p("| d | threads | Sabre build ms | OpenVDB tile build ms | OpenVDB LS build ms | Sabre / tile build | "
      "Sabre mem bytes | Sabre B/voxel | OpenVDB tile mem bytes | Sabre / tile mem | counts ok | target met |")
    p("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ds = sorted({k[1] for k in sab if k[0] == "W1_solid_sphere"})
    for d in ds:
        for t in sorted({k[2] for k in sab if k[0] == "W1_solid_sphere" and k[1] == d}):
            s = sab.get(("W1_solid_sphere", d, t, None))
            vt = vdb_tile.get(("W1_solid_sphere", d, 1, None))
            vl = vdb_ls.get(("W1_solid_sphere", d, t, None))
            rb = ratio(s.med("build_ms"), vt.med("build_ms") if vt else None)
            rm = ratio(s.med("mem_bytes"), vt.med("mem_bytes") if vt else None)
            ok = s.all_true("count_ok") and (vt is None or vt.all_true("count_ok"))
            if d != TARGET_D:
                tgt = "(d = 12 only)"
            elif rb is None or rm is None:
                tgt = "n/a (no OpenVDB line)"
            else:
                tgt = f"{yes(rm <= 0.3 and rb <= 1.5)} (mem {yes(rm <= 0.3)}, build {yes(rb <= 1.5)})"
            p(f"| {d} | {t} | {cell(s, 'build_ms')} | {cell(vt, 'build_ms')} | {cell(vl, 'build_ms')} | {fr(rb)} | "
              f"{cell(s, 'mem_bytes')} | {cell(s, 'bytes_per_voxel', 4)} | {cell(vt, 'mem_bytes')} | {fr(rm, 3)} | "
              f"{'yes' if ok else 'NO'} | {tgt} |")
    p("")

    # ---- W2 ---------------------------------------------------------------------------------
    p("### W2 sphere_shell")
    p("")
    p("Target at d = 12: Sabre <= 1.5 bytes/voxel and build time <= OpenVDB's at the same thread count.")
    p("")
    p("| d | threads | Sabre build ms | OpenVDB build ms | Sabre / OpenVDB build | Sabre ns/voxel | "
      "Sabre mem bytes | Sabre B/voxel | OpenVDB mem bytes | OpenVDB B/voxel | counts ok | target met |")
    p("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ds = sorted({k[1] for k in sab if k[0] == "W2_sphere_shell"})
    for d in ds:
        for t in sorted({k[2] for k in sab if k[0] == "W2_sphere_shell" and k[1] == d}):
            s = sab.get(("W2_sphere_shell", d, t, None))
            v = vdb_w2.get(("W2_sphere_shell", d, t, None))
            rb = ratio(s.med("build_ms"), v.med("build_ms") if v else None)
            bpv = s.med("bytes_per_voxel")
            ok = s.all_true("count_ok") and (v is None or v.all_true("count_ok"))
            if d != TARGET_D:
                tgt = "(d = 12 only)"
            elif rb is None:
                tgt = "n/a (no OpenVDB line)"
            else:
                tgt = f"{yes(bpv <= 1.5 and rb <= 1.0)} (B/voxel {yes(bpv <= 1.5)}, build {yes(rb <= 1.0)})"
            p(f"| {d} | {t} | {cell(s, 'build_ms')} | {cell(v, 'build_ms')} | {fr(rb)} | {cell(s, 'ns_per_voxel', 2)} | "
              f"{cell(s, 'mem_bytes')} | {cell(s, 'bytes_per_voxel', 4)} | {cell(v, 'mem_bytes')} | "
              f"{cell(v, 'bytes_per_voxel', 4)} | {'yes' if ok else 'NO'} | {tgt} |")
    p("")

    # ---- W4 ---------------------------------------------------------------------------------
    p("### W4 raycast (1280x720 = 921,600 rays on the W2 shell, LOD off)")
    p("")
    p(f"OpenVDB = `VolumeRayIntersector<MaskGrid,2>` (the default hierarchical DDA). Mrays/s from the median "
      "wall time. Hits match: within 0.01% of OpenVDB's hits of the same session, and depth min/mean/max within "
      "1e-5 relative. Target: Sabre >= 3x OpenVDB on the close camera, >= 1.5x on the far camera, at 1 and 2 threads.")
    p("")
    p("| d | camera | threads | Sabre Mrays/s | OpenVDB Mrays/s | Sabre / OpenVDB | Sabre hits | OpenVDB hits | "
      "hits match | depths match | target met |")
    p("|---|---|---|---|---|---|---|---|---|---|---|")
    keys = sorted({(k[1], k[3], k[2]) for k in sab if k[0] == "W4_raycast"}, key=lambda x: (x[0], x[1] != "close", x[2]))
    for d, cam, t in keys:
        s = sab.get(("W4_raycast", d, t, cam))
        v = vdb_w4.get(("W4_raycast", d, t, cam))
        r = ratio(s.med("mrays_per_s"), v.med("mrays_per_s") if v else None)
        need = 3.0 if cam == "close" else 1.5
        sh, vh = s.first("hits"), (v.first("hits") if v else None)
        if vh is None:
            ref = s.first("ref_hits")
            hm = f"{'yes' if s.all_true('hits_ok') else 'NO'} (vs RESULTS.md)" if ref is not None else "-"
            dm = f"{'yes' if s.all_true('depth_ok') else 'NO'} (vs RESULTS.md)" if ref is not None else "-"
        else:
            hm = "yes" if abs(sh - vh) <= 1e-4 * vh else "NO"
            rel = lambda a, b: abs(a - b) <= (1e-5 + 5e-7) * max(abs(a), abs(b))
            dok = all(rel(s.first(k), v.first(k)) for k in ("depth_min", "depth_mean", "depth_max")
                      if s.first(k) is not None and v.first(k) is not None)
            dm = "yes" if dok else "NO"
        tgt = "n/a (no OpenVDB line)" if r is None else f"{yes(r >= need)} (needs {need:g}x)"
        p(f"| {d} | {cam} | {t} | {cell(s, 'mrays_per_s', 2)} | {cell(v, 'mrays_per_s', 2)} | {fr(r)} | {fmt(sh)} | "
          f"{fmt(vh)} | {hm} | {dm} | {tgt} |")
    p("")

    sk = skipped(sab_lines) + skipped(vdb_lines)
    if sk:
        seen = set()
        p("Skipped lines:")
        p("")
        for j in sk:
            lib = "Sabre" if any(j is x for x in sab_lines) else "OpenVDB"
            txt = f"- {lib} {j.get('workload')}" + (f" d = {j['d']}" if "d" in j else "") + f": {j.get('reason', '')}"
            if txt not in seen:
                seen.add(txt)
                p(txt)
        p("")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
