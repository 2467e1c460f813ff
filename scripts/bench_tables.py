#!/usr/bin/env python3
"""Side-by-side markdown tables, Sabre against its peers, from the JSONL of sabre_bench, vdb_bench
(OpenVDB) and nvdb_gl_bench (NanoVDB's GLSL).

    python3 scripts/bench_tables.py SABRE.jsonl OPENVDB.jsonl [NANOVDB_GL.jsonl] [--machine FILE] > tables.md

One table per workload present in SABRE.jsonl: W1, W2, W3, W4, W5 beside OpenVDB, W6 beside
NanoVDB-GL, W7 alone (no peer runs it). --machine puts bench_compare.sh's machine.txt (date,
commit, load) on top.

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


def depth_threads(sab, workload):
    """(d, threads) of every line of one build workload, in order."""
    for d in sorted({k[1] for k in sab if k[0] == workload}):
        for t in sorted({k[2] for k in sab if k[0] == workload and k[1] == d}):
            yield d, t


def target(d, missing, met):
    """The target column of W1 and W2: judged at TARGET_D only, met() when both sides are there."""
    if d != TARGET_D:
        return f"(d = {TARGET_D} only)"
    return "n/a (no OpenVDB line)" if missing else met()


def header(path):
    """One line from bench_compare.sh's machine.txt: date, commit, load before and after."""
    kv = {}
    with open(path) as f:
        for line in f:
            k, _, v = line.partition(":")
            kv.setdefault(k.strip(), v.strip())
    load = lambda k: kv.get(k, "?").split("load average:")[-1].strip()
    return (f"Measured {kv.get('date_utc', '?')}, {kv.get('sabre source', '?')}; load average (1, 5, 15 min) "
            f"{load('uptime at start')} at the start, {load('uptime at end')} at the end; {kv.get('run time', '?')}.")


def ok_cell(g):
    """yes / NO from count_ok, or "-" where the workload defines no expected count."""
    if g.first("count_ok") is None:
        return "-"
    return "yes" if g.all_true("count_ok") else "NO"


def groups_by(lines, workload, keyf):
    g = defaultdict(Group)
    for j in lines:
        if j.get("workload") == workload and not j.get("skipped"):
            g[keyf(j)].add(j)
    return g


def w3_table(p, sab_lines, vdb_lines):
    sab = groups_by(sab_lines, "W3_edits", lambda j: "Sabre SBR_InsertVoxel / SBR_DeleteVoxel")
    if not sab:
        return
    vdb = groups_by(vdb_lines, "W3_edits", lambda j: f"OpenVDB {j.get('variant')}")
    p("### W3 edits (1,000,000 single-voxel inserts, then deletes of the same voxels, on W2 d = 10)")
    p("")
    p("ns per call: the median of the reps in each process, then over the rounds (min-max). Memory as each "
      "library counts it (Sabre: everything the scene holds; OpenVDB: `Grid::memUsage()`).")
    p("")
    p("| library, path | ns per insert | ns per delete | memory after the inserts | after the deletes | "
      "after compaction | counts ok |")
    p("|---|---|---|---|---|---|---|")
    for name, g in list(sab.items()) + sorted(vdb.items()):
        p(f"| {name} | {cell(g, 'ns_per_insert')} | {cell(g, 'ns_per_delete')} | {cell(g, 'mem_bytes_after_insert')} | "
          f"{cell(g, 'mem_bytes_after_delete')} | {cell(g, 'mem_bytes_after_compact')} | "
          f"{'yes' if g.all_true('count_ok') or (g.first('active_after_insert') == 4997846 and g.first('active_after_delete') == 3998763) else 'NO'} |")
    s = next(iter(sab.values()))
    for key, what in (("ns_per_insert", "insert"), ("ns_per_delete", "delete")):
        best = min((g.med(key) for g in vdb.values() if g.med(key) is not None), default=None)
        r = ratio(s.med(key), best)
        if r is not None:
            p("")
            p(f"Sabre / OpenVDB's fastest path, per {what}: {fr(r)}.")
    p("")


def w5_table(p, sab_lines, vdb_lines):
    sab = groups_by(sab_lines, "W5_mesh", lambda j: (j.get("d"), j.get("threads")))
    if not sab:
        return
    vdb = groups_by(vdb_lines, "W5_mesh", lambda j: int(j.get("resolution", 0)).bit_length() - 1)
    p("### W5 mesh (bunny.glb voxelised over its bounding cube, colours and normals stored)")
    p("")
    p("Sabre: `SBR_ImportGLBFile` (file read included), every voxel the surface touches. OpenVDB: "
      "`meshToLevelSet(halfWidth=1)` on its own threads (file read not timed; no attributes); the voxels "
      "touching the surface lie between its two band counts.")
    p("")
    p("| d (voxels per side) | threads | Sabre build ms | OpenVDB build ms | Sabre voxels | OpenVDB band "
      "(< half voxel .. <= half diagonal) | Sabre geometry + attribute bytes | OpenVDB mem bytes | count ok |")
    p("|---|---|---|---|---|---|---|---|---|")
    for (d, t) in sorted(sab):
        s, v = sab[(d, t)], vdb.get(d)
        band = "-" if v is None else f"{fmt(v.first('band_voxels_phi_lt_half_voxel'))} .. {fmt(v.first('band_voxels_phi_le_half_diagonal'))}"
        vt = "" if v is None else f" ({v.first('threads')} thr)"
        p(f"| {d} ({1 << d}) | {t} | {cell(s, 'build_ms')} | {cell(v, 'build_ms')}{vt} | {fmt(s.first('active_voxels'))} | "
          f"{band} | {fmt(s.first('geometry_bytes'))} + {fmt(s.first('attribute_bytes'))} | "
          f"{cell(v, 'mem_bytes')} | {ok_cell(s)} |")
    p("")


def w6_table(p, sab_lines, gl_lines):
    key = lambda j: (j.get("d"), j.get("camera"), j.get("width"), j.get("height"))
    sab = groups_by([j for j in sab_lines if j.get("shading", "depth") == "depth"
                     and j.get("target", "W2_sphere_shell") == "W2_sphere_shell"], "W6_gpu_frame", key)
    if not sab:
        return
    gl = groups_by([j for j in gl_lines if j.get("precision", "fp32") == "fp32"], "W6_gpu_frame", key)
    renderer = next((g.first("renderer") for g in sab.values() if g.first("renderer")), "?")
    p(f"### W6 gpu_frame (depth shading, LOD off, one OpenGL compute frame; renderer: {renderer})")
    p("")
    p("gpu_ms: the median of the timed frames in each process, then over the rounds (min-max). NanoVDB-GL = "
      "`nvdb_gl_bench`, PNanoVDB's GLSL on the same OpenGL implementation (d = 12 split over SSBOs within "
      "GL's size limit). Speed-up = NanoVDB-GL ms / Sabre ms.")
    p("")
    p("| d | camera | size | Sabre gpu ms | NanoVDB-GL gpu ms | speed-up | Sabre Mrays/s | NanoVDB-GL Mrays/s | "
      "hits Sabre / NanoVDB-GL |")
    p("|---|---|---|---|---|---|---|---|---|")
    for k in sorted(sab, key=lambda k: (k[0], k[2] * k[3], k[1] != "close")):
        s, g = sab[k], gl.get(k)
        r = ratio(g.med("gpu_ms") if g else None, s.med("gpu_ms"))
        p(f"| {k[0]} | {k[1]} | {k[2]}x{k[3]} | {cell(s, 'gpu_ms')} | {cell(g, 'gpu_ms')} | {fr(r)} | "
          f"{cell(s, 'mrays_per_s', 2)} | {cell(g, 'mrays_per_s', 2)} | {fmt(s.first('hits'))} / {fmt(g.first('hits') if g else None)} |")
    p("")


def w7_table(p, sab_lines):
    sab = groups_by(sab_lines, "W7_brush_edits", lambda j: j.get("variant", "geometry"))
    if not sab:
        return
    p("### W7 brush_edits (1,000 sphere brushes on W2 d = 10; Sabre alone, no peer implements it)")
    p("")
    p("| scene | voxels changed | voxels changed per s | ms for the 1,000 brushes | ms per add / remove brush | "
      "one radius-8 brush: edit ms + upload ms (bytes) | count ok |")
    p("|---|---|---|---|---|---|---|")
    for name in sorted(sab, key=lambda n: n != "geometry"):
        g = sab[name]
        up = "-" if g.med("edit_ms") is None else f"{cell(g, 'edit_ms', 3)} + {cell(g, 'upload_ms', 3)} ({fmt(g.first('upload_bytes'))})"
        ar = "-" if g.med("add_ms_per_brush") is None else f"{cell(g, 'add_ms_per_brush', 3)} / {cell(g, 'remove_ms_per_brush', 3)}"
        rate = g.med("voxels_changed_per_s")
        p(f"| {name} | {fmt(g.first('voxels_changed'))} | {'-' if rate is None else f'{rate / 1e6:,.1f} M'} | "
          f"{cell(g, 'brush_ms', 2)} | {ar} | {up} | {ok_cell(g)} |")
    up = next((g.first("upload_target") for g in sab.values() if g.first("upload_target")), None)
    if up:
        p("")
        p(f"Upload target: {up}.")
    p("")


def main():
    args, machine = [], None
    argv = sys.argv[1:]
    while argv:
        a = argv.pop(0)
        if a == "--machine" and argv:
            machine = argv.pop(0)
        else:
            args.append(a)
    if len(args) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    sab_lines, vdb_lines = load(args[0]), load(args[1])
    gl_lines = load(args[2]) if len(args) == 3 else []
    sab = index(sab_lines)
    vdb_tile = index(vdb_lines, lambda j: j.get("method") == VDB_W1_TILE)
    vdb_ls = index(vdb_lines, lambda j: j.get("method") == VDB_W1_LS)
    vdb_w2 = index(vdb_lines, lambda j: j.get("workload") == "W2_sphere_shell")
    vdb_w4 = index(vdb_lines, lambda j: str(j.get("method", "")).startswith(VDB_W4))

    si, vi = info_line(sab_lines), info_line(vdb_lines)
    out = []
    p = out.append
    if machine:
        p(header(machine))
        p("")
    p(f"Sabre {si.get('sabre_version', '?')} ({si.get('build_type', '?')}, {si.get('compiler', '?')}, "
      f"{si.get('entries_per_block', '?')} entries/block) vs OpenVDB {vi.get('openvdb_version', '?')} "
      f"(TBB {vi.get('tbb_version', '?')}, {vi.get('compiler', '?')}); CPU \"{si.get('cpu', '?')}\", "
      f"nproc {si.get('nproc', '?')}; reps per process: Sabre {si.get('reps', '?')}, OpenVDB {vi.get('reps', '?')}.")
    p("")

    # ---- W1 ---------------------------------------------------------------------------------
    if any(k[0] == "W1_solid_sphere" for k in sab):
        p("### W1 solid_sphere (build ms: median; mem: bytes the structure holds)")
        p("")
        p(f"OpenVDB tile = `{VDB_W1_TILE}` (single-threaded, MaskGrid); OpenVDB LS = `{VDB_W1_LS}` "
          "(BoolGrid, at the same thread count). Target at d = 12: Sabre mem <= 0.3x OpenVDB tile mem and "
          "build <= 1.5x OpenVDB tile build.")
        p("")
        p("| d | threads | Sabre build ms | OpenVDB tile build ms | OpenVDB LS build ms | Sabre / tile build | "
          "Sabre mem bytes | Sabre B/voxel | OpenVDB tile mem bytes | Sabre / tile mem | counts ok | target met |")
        p("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for d, t in depth_threads(sab, "W1_solid_sphere"):
            s = sab.get(("W1_solid_sphere", d, t, None))
            vt = vdb_tile.get(("W1_solid_sphere", d, 1, None))
            vl = vdb_ls.get(("W1_solid_sphere", d, t, None))
            rb = ratio(s.med("build_ms"), vt.med("build_ms") if vt else None)
            rm = ratio(s.med("mem_bytes"), vt.med("mem_bytes") if vt else None)
            ok = s.all_true("count_ok") and (vt is None or vt.all_true("count_ok"))
            tgt = target(d, None in (rb, rm),
                         lambda: f"{yes(rm <= 0.3 and rb <= 1.5)} (mem {yes(rm <= 0.3)}, build {yes(rb <= 1.5)})")
            p(f"| {d} | {t} | {cell(s, 'build_ms')} | {cell(vt, 'build_ms')} | {cell(vl, 'build_ms')} | {fr(rb)} | "
              f"{cell(s, 'mem_bytes')} | {cell(s, 'bytes_per_voxel', 4)} | {cell(vt, 'mem_bytes')} | {fr(rm, 3)} | "
              f"{'yes' if ok else 'NO'} | {tgt} |")
        p("")

    # ---- W2 ---------------------------------------------------------------------------------
    if any(k[0] == "W2_sphere_shell" for k in sab):
        p("### W2 sphere_shell")
        p("")
        p("Target at d = 12: Sabre <= 1.5 bytes/voxel and build time <= OpenVDB's at the same thread count.")
        p("")
        p("| d | threads | Sabre build ms | OpenVDB build ms | Sabre / OpenVDB build | Sabre ns/voxel | "
          "Sabre mem bytes | Sabre B/voxel | OpenVDB mem bytes | OpenVDB B/voxel | counts ok | target met |")
        p("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for d, t in depth_threads(sab, "W2_sphere_shell"):
            s = sab.get(("W2_sphere_shell", d, t, None))
            v = vdb_w2.get(("W2_sphere_shell", d, t, None))
            rb = ratio(s.med("build_ms"), v.med("build_ms") if v else None)
            bpv = s.med("bytes_per_voxel")
            ok = s.all_true("count_ok") and (v is None or v.all_true("count_ok"))
            tgt = target(d, rb is None,
                         lambda: f"{yes(bpv <= 1.5 and rb <= 1.0)} (B/voxel {yes(bpv <= 1.5)}, build {yes(rb <= 1.0)})")
            p(f"| {d} | {t} | {cell(s, 'build_ms')} | {cell(v, 'build_ms')} | {fr(rb)} | {cell(s, 'ns_per_voxel', 2)} | "
              f"{cell(s, 'mem_bytes')} | {cell(s, 'bytes_per_voxel', 4)} | {cell(v, 'mem_bytes')} | "
              f"{cell(v, 'bytes_per_voxel', 4)} | {'yes' if ok else 'NO'} | {tgt} |")
        p("")

    w3_table(p, sab_lines, vdb_lines)

    # ---- W4 ---------------------------------------------------------------------------------
    if any(k[0] == "W4_raycast" for k in sab):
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

    w5_table(p, sab_lines, vdb_lines)
    w6_table(p, sab_lines, gl_lines)
    w7_table(p, sab_lines)

    sk = skipped(sab_lines) + skipped(vdb_lines) + skipped(gl_lines)
    if sk:
        seen = set()
        p("Skipped lines:")
        p("")
        for j in sk:
            lib = "Sabre" if any(j is x for x in sab_lines) else "NanoVDB-GL" if any(j is x for x in gl_lines) else "OpenVDB"
            txt = f"- {lib} {j.get('workload')}" + (f" d = {j['d']}" if "d" in j else "") + f": {j.get('reason', '')}"
            if txt not in seen:
                seen.add(txt)
                p(txt)
        p("")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
