#!/usr/bin/env bash
# The benchmark harness in its smoke configuration: it runs every suite, and writes one well-formed JSON file
# that records the device, the commit and per-pass statistics, and the charts of the run as SVG. (Timings are never
# asserted.) The JSON and the charts are then checked for numbers that are not what their labels say: medians
# that are not of repeated runs, errors of exactly 0 that are not truly 0, unset values, failures not marked,
# statistics without their count of invalid (NaN) samples, one peak RSS repeated in every row, chart labels
# overlapping, the PRT chart's points missing. A second, smaller run injects failures (BOUNCE_BENCH_FAULT, a NaN
# sample in every statistic) and checks that each is reported as a failure, never as a number.
# python3 is a declared dependency (the Makefile's PACKAGES): these checks need a JSON and an XML parser.
source "$(dirname "$0")/cli.sh" "$@"
bench="$(dirname "$B")/bounce_bench"
if ! command -v python3 >/dev/null; then
    echo "FAILED: python3 not found: it is a dependency of the tests (make deps installs it)" >&2
    exit 1
fi
expect "bench --list" 0 "$bench" --list
# 80x45 rather than the smoke default 160x90: every suite and row kind still runs; the RSM suites' converged references
# (every texel at every pixel) are what scales with the pixels, and at 160x90 they made this test 380 s of the suite.
expect "bench smoke" 0 "$bench" --smoke --size 80x45 --out "$T"
cp "$T/out" "$T/smoke.log"
f=$(ls "$T"/bench-*.json 2>/dev/null | head -1)
check "one JSON file" "[ -n '$f' ] && [ \$(ls '$T'/bench-*.json | wc -l) = 1 ]"
for key in '"git_commit"' '"device"' '"driver"' '"median"' '"p95"' '"min"' '"wall_ms"' '"gpu_ms"' '"peak_rss_mib"' '"width"' '"scene"'; do
    grep -q "$key" "$f"; check "JSON has $key" "[ $? = 0 ]"
done
svg=$(ls "$T"/bench-*-rsm-error-time.svg 2>/dev/null | head -1)
check "the RSM error-against-time chart is written" "[ -n '$svg' ]"
check "the chart is a complete SVG with a line per series" "head -1 '$svg' | grep -q '^<svg' && tail -1 '$svg' | grep -q '^</svg>' && grep -q '<polyline' '$svg'"
prt_svg=$(ls "$T"/bench-*-prt-error-time.svg 2>/dev/null | head -1)
check "the PRT error-against-time chart is written" "[ -n '$prt_svg' ]"
check "no error printed as 0.0000" "! grep -q 'error 0\.0000' '$T/smoke.log'"
haar_svgs=""
for c in terms time bytes; do # suite haar_accuracy: SH and Haar on each of its three charts
    h=$(ls "$T"/bench-*-haar-error-$c.svg 2>/dev/null | head -1)
    check "the Haar error-against-$c chart is written with an SH and a Haar line" \
        "[ -n '$h' ] && [ \$(grep -c '<polyline' '$h') -ge 2 ] && grep -q '>SH ' '$h' && grep -q '>Haar ' '$h'"
    haar_svgs="$haar_svgs $h"
done
bases_svgs=""
for cls in low medium high; do # suite bases: the six bases of the smoke run on each class's three charts
    for c in terms bytes time; do
        h=$(ls "$T"/bench-*-bases-$cls-$c.svg 2>/dev/null | head -1)
        check "the bases $cls-$c chart is written with a line per basis" \
            "[ -n '$h' ] && [ \$(grep -c '<polyline' '$h') -ge 6 ] && grep -q '>SG NNLS' '$h' && grep -q '>piecewise constant' '$h'"
        bases_svgs="$bases_svgs $h"
    done
done
for cls in low medium high; do # suite bases_prt: SH, ZH, SG NNLS, SG LS and PC on each class's bytes chart
    h=$(ls "$T"/bench-*-bases-prt-$cls-bytes.svg 2>/dev/null | head -1)
    check "the bases-prt $cls-bytes chart is written with a line per basis" \
        "[ -n '$h' ] && [ \$(grep -c '<polyline' '$h') -ge 4 ] && grep -q '>SG LS' '$h' && grep -q '>ZH, order 3' '$h'"
done
if ! grep -q 'polyhaven_sky_512.exr left out' "$T/smoke.log"; then # bases_prt on a shared HDR: the class-mean charts
    for c in bytes time; do
        h=$(ls "$T"/bench-*-bases-prt-shared-high-$c.svg 2>/dev/null | head -1)
        check "the bases-prt shared high-$c chart is written with a line per basis" \
            "[ -n '$h' ] && [ \$(grep -c '<polyline' '$h') -ge 4 ] && grep -q '>SG LS' '$h' && grep -q '>PC' '$h'"
    done
fi

# check.py MODE JSON [SVG...]: prints one line per violation, exits 1 when there is any.
cat >"$T/check.py" <<'EOF'
import json, math, re, sys, xml.dom.minidom

mode, path, svgs = sys.argv[1], sys.argv[2], sys.argv[3:]
bad = []
def fail(msg): bad.append(msg)
def reject(c): raise ValueError("non-JSON number " + c)
j = json.load(open(path), parse_constant=reject)  # NaN / Infinity are not JSON: the writer must write null
rows = [(name, r) for name, s in j["suites"].items() for r in s["results"]]
STATS = {"median", "p95", "min", "mean", "n"}
ERRORISH = re.compile(r"error|rel_l1|rel_rms")

def walk(row, v, where):
    if isinstance(v, dict):
        if STATS <= v.keys():
            if "invalid" not in v: fail(f"{where}: statistics without their count of invalid samples")
            n = v["n"]
            for k in ("median", "p95", "min", "mean"):
                if n > 0 and not isinstance(v[k], (int, float)): fail(f"{where}.{k}: unset with {n} samples")
                if n == 0 and v[k] is not None: fail(f"{where}.{k}: a value without samples")
            if n > 0 and isinstance(v["median"], (int, float)) and not v["min"] <= v["median"] <= v["p95"]:
                fail(f"{where}: min <= median <= p95 does not hold")
            if mode == "fault" and n + v.get("invalid", 0) > 0 and v.get("invalid", 0) < 1:
                fail(f"{where}: the injected NaN sample is not counted as invalid")
        for k, x in v.items(): walk(row, x, f"{where}.{k}")
    elif isinstance(v, list):
        for i, x in enumerate(v): walk(row, x, f"{where}[{i}]")
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        key = where.rsplit(".", 1)[-1]
        lossless = row.get("name") == "prt.cache" and row.get("encoding") == "f32"  # a lossless round trip: truly 0
        if ERRORISH.search(key) and v == 0 and not lossless: fail(f"{where}: an error of exactly 0")

failed = 0
for suite, r in rows:
    where = f"{suite}/{r.get('name')}"
    walk(r, r, where)
    if r.get("failed"):
        failed += 1
        if not isinstance(r.get("failure"), str) or not r["failure"]: fail(f"{where}: failed without a reason")
    elif "failure" in r: fail(f"{where}: a failure reason on a row not marked failed")
    name = r.get("name")
    if name == "rt.build":
        if r["build_ms"]["n"] < 2: fail(f"{where}: the build time is not a median of repeated builds")
        if "embree_build_ms" in r and (not isinstance(r["embree_build_ms"], dict) or r["embree_build_ms"]["n"] != r["build_ms"]["n"]):
            fail(f"{where}: Embree's build is not measured as bounce's (a median of as many builds)")
    if name in ("prt.accuracy", "haar_accuracy.point", "bases_prt.point"):
        if not r.get("time_includes"): fail(f"{where}: no statement of what the time includes")
        if r.get("failed"):
            if r.get("wall_median_ms") is not None or r.get("relative_rms_error") is not None: fail(f"{where}: a failed point with values")
        else:
            if not r.get("timed_runs", 0) >= 2: fail(f"{where}: 'wall_median_ms' is not a median of repeated runs")
            if not r.get("wall_median_ms", 0) > 0: fail(f"{where}: no time")
            e = r.get("relative_rms_error")
            if r.get("error_resolved"):
                if not (isinstance(e, (int, float)) and e > 0): fail(f"{where}: a resolved error that is not positive")
            elif e is not None or not r.get("relative_rms_error_upper", 0) > 0:
                fail(f"{where}: an error below the noise without its upper bound")
    if name == "bases.irradiance" and not r.get("failed"):
        if not r.get("irradiance_relative_l2", 0) > 0 or not r.get("irradiance_smape", 0) > 0: fail(f"{where}: no irradiance error")
        if not r.get("project_calls", 0) >= 1 or not r.get("project_ms_median", 0) > 0: fail(f"{where}: no projection time")
    if name == "bases.winner" and (r.get("failed") or r.get("winner") in (None, "none")): fail(f"{where}: a budget without a winner")
    if mode == "fault" and name in ("prt.cache", "prt.accuracy", "haar_accuracy.point", "rsm.speedup", "rsm.frame", "rsm.stability", "rsm.gather"):
        if not r.get("failed"): fail(f"{where}: the injected failure is not reported")
        for k in ("max_error_of_largest", "rms_error", "relative_rms_error", "speedup", "full_error", "lowres_error", "error_ratio",
                  "error", "flicker", "mean_error"):
            if k in r and r[k] is not None: fail(f"{where}: the failed measurement has a value for {k}: {r[k]}")
if failed != j.get("failed_measurements"): fail(f"{failed} rows marked failed, the run says {j.get('failed_measurements')}")
if mode == "smoke" and failed: fail(f"{failed} measurements failed in the smoke run")
if mode == "fault" and not failed: fail("no failure reported under fault injection")

# Peak memory: per measurement, not the process's peak copied into every row.
if j.get("peak_rss_per_measurement"):
    peaks = [r.get("peak_rss_mib") for _, r in rows]
    if not all(isinstance(p, (int, float)) and p > 0 for p in peaks): fail("a row without its peak RSS")
    elif max(peaks) > j["process_peak_rss_mib"] + 1: fail("a row's peak above the process's")
    elif len(peaks) > 10 and all(a <= b for a, b in zip(peaks, peaks[1:])):
        fail("peak_rss_mib never falls from one row to the next: the process's peak, not the row's")
elif any("peak_rss_mib" in r for _, r in rows): fail("peak_rss_mib in rows although it cannot be measured per row")
if not j.get("process_peak_rss_mib", 0) > 0: fail("no process_peak_rss_mib")

# Charts: XML, and no two texts overlapping (boxes from the font size: 0.6 em per character, 0.75 em above the
# baseline and 0.2 below; rotated texts turned with them).
def boxes(svg):
    out = []
    dom = xml.dom.minidom.parse(svg)
    root = dom.documentElement
    base = float(root.getAttribute("font-size") or 12)
    for t in dom.getElementsByTagName("text"):
        s = "".join(n.data for n in t.childNodes if n.nodeType == n.TEXT_NODE)
        size = float(t.getAttribute("font-size") or base)
        w, anchor = 0.6 * size * len(s), t.getAttribute("text-anchor") or "start"
        x0 = {"start": 0, "middle": -w / 2, "end": -w}[anchor]
        tr = t.getAttribute("transform")
        if tr:
            m = re.match(r"translate\(([-\d.]+) ([-\d.]+)\) rotate\(-90\)", tr)
            cx, cy = float(m.group(1)), float(m.group(2))
            out.append((s, cx - 0.75 * size, cy - x0 - w, cx + 0.2 * size, cy - x0))
        else:
            x, y = float(t.getAttribute("x")), float(t.getAttribute("y"))
            out.append((s, x + x0, y - 0.75 * size, x + x0 + w, y + 0.2 * size))
    return dom, out

for svg in svgs:
    try:
        dom, bx = boxes(svg)
    except Exception as e:
        fail(f"{svg}: {e}")
        continue
    for i in range(len(bx)):
        for k in range(i + 1, len(bx)):
            a, b = bx[i], bx[k]
            if a[1] < b[3] and b[1] < a[3] and a[2] < b[4] and b[2] < a[4]:
                fail(f"{svg.rsplit('/', 1)[-1]}: '{a[0]}' overlaps '{b[0]}'")
    if "prt-error-time" in svg:
        texts = [b[0] for b in bx]
        legend = [t for t in texts if t.startswith("PRT")]
        if not any("bake" in t for t in texts): fail("prt chart: the bake is not shown")
        labels = [t for t in texts if t.startswith("L=")]
        if mode == "smoke" and labels.count("L=3") + labels.count("L=3 <=") < 3:
            fail(f"prt chart: the L=3 points are missing (labels {labels})")
for m in bad: print("  " + m)
sys.exit(1 if bad else 0)
EOF
python3 "$T/check.py" smoke "$f" "$svg" "$prt_svg" $haar_svgs $bases_svgs >"$T/check.out" 2>&1
check "the smoke run's JSON and charts say what they measure" "[ $? = 0 ] || { cat '$T/check.out' >&2; false; }"

# Failures injected: the PRT cache's read-back, the PRT and Haar accuracy read-backs, every RSM render, and a NaN in every
# statistic. The run must end with exit code 1, every affected row marked failed with null values.
mkdir -p "$T/fault"
BOUNCE_BENCH_FAULT=prt.cache,prt.accuracy,haar_accuracy,rsm.speedup,rsm.frame,rsm.gather,rsm.stability,stats.nan \
    expect "bench with injected failures exits 1" 1 "$bench" --smoke --size 64x36 --suite rsm,prt,haar_accuracy --out "$T/fault"
ff=$(ls "$T"/fault/bench-*.json 2>/dev/null | head -1)
check "the failed run still writes its JSON" "[ -n '$ff' ]"
python3 "$T/check.py" fault "$ff" >"$T/check.out" 2>&1
check "injected failures are reported as failures, never as numbers" "[ $? = 0 ] || { cat '$T/check.out' >&2; false; }"

expect "bench bad option" 2 "$bench" --frames zero
expect "bench unknown suite" 2 "$bench" --suite nope --out "$T"

# Suite roofline (issue 15), from the smoke run above: both probes and every kernel, each with finite positive
# counts, rates and intensity, its time labelled as what it is (the median of the timed runs after the warm-up), and
# its fractions of the probes in (0, 1.5]. Why 1.5 and not 1: the probes measure what this machine attains, not a
# datasheet peak, and they run seconds before the kernels on a shared machine whose clock moves (docs/benchmarks.md:
# 1.1 to 3.6 GHz); a kernel whose mul + add pairs the compiler fuses into fma can also meet the FMA probe's own rate.
# Well above 1 means a count or a probe is wrong (the smoke kernels are small and sit far below both roofs).
roof_svg=$(ls "$T"/bench-*-roofline.svg 2>/dev/null | head -1)
check "the roofline chart is written with the roofs and a point per kernel" \
    "[ -n '$roof_svg' ] && grep -q '>roofs: ' '$roof_svg' && [ \$(grep -c '<circle' '$roof_svg') -ge 8 ]"
python3 "$T/check.py" smoke "$f" "$roof_svg" >"$T/check.out" 2>&1
check "the roofline chart's labels do not overlap" "[ $? = 0 ] || { cat '$T/check.out' >&2; false; }"
cat >"$T/roof.py" <<'EOF'
import json, math, sys
j = json.load(open(sys.argv[1]))
rows = j["suites"]["roofline"]["results"]
bad = []
def positive(r, key): return isinstance(r.get(key), (int, float)) and math.isfinite(r[key]) and r[key] > 0
def labelled(r, where):
    want = f"median of {r.get('timed_runs')} runs after {j['warmup']} warm-up"
    if r.get("timing") != want: bad.append(f"{where}: timing '{r.get('timing')}', not '{want}'")
    if not r.get("timed_runs", 0) >= 2 or r["wall_ms"]["n"] != r["timed_runs"]: bad.append(f"{where}: not a median of the timed runs")
for name, key in (("roofline.probe_fma", "flop_per_s"), ("roofline.probe_bandwidth", "bytes_per_s")):
    r = next((r for r in rows if r["name"] == name), None)
    if r is None or r.get("failed") or not positive(r, key): bad.append(f"{name}: no finite positive {key}")
    else: labelled(r, name)
kernels = {"sh_project_latlong", "sh_project_cube", "haar_transform", "prt_shade", "rsm_gather",
           "rt_trace_any", "rt_trace_closest", "prt_haar_bake_shadowed", "prt_bake_shadowed", "prt_bake_unshadowed", "prt_bake_gather"}
for r in rows:
    if r["name"] != "roofline.kernel": continue
    k = r.get("kernel")
    kernels.discard(k)
    if r.get("failed"):
        bad.append(f"{k}: failed ({r.get('failure')})")
        continue
    labelled(r, k)
    for key in ("flop_per_run", "bytes_per_run", "intensity_flop_per_byte", "flop_per_s", "bytes_per_s"):
        if not positive(r, key): bad.append(f"{k}: {key} = {r.get(key)}")
    for key in ("flop_fraction_of_fma_probe", "bytes_fraction_of_bandwidth_probe"):
        if not (positive(r, key) and r[key] <= 1.5): bad.append(f"{k}: {key} = {r.get(key)} outside (0, 1.5]")
    # The traced kernels (bench/roofline_bake.c): counts from the C twin's walk of the same rays, which must have
    # walked (at least the root per ray), a rate of rays, and the visit traffic at least the compulsory bytes (every
    # touched node and triangle is visited at least once). Its fraction has no upper bound: the caches serve it.
    if k.startswith(("rt_trace_", "prt_bake_", "prt_haar_bake_")):
        traced = k != "prt_bake_unshadowed"
        if traced and not (positive(r, "rays_traced") and r.get("node_visits_per_ray", 0) >= 1 and positive(r, "rays_per_s")):
            bad.append(f"{k}: no rays counted or timed ({r.get('rays_traced')}, {r.get('node_visits_per_ray')}, {r.get('rays_per_s')})")
        if not (positive(r, "visit_bytes_per_s") and positive(r, "visit_bytes_fraction_of_bandwidth_probe")
                and r.get("visit_bytes_per_run", 0) >= r["bytes_per_run"]):
            bad.append(f"{k}: visit traffic {r.get('visit_bytes_per_run')} not finite or below the compulsory {r['bytes_per_run']}")
for k in sorted(kernels): bad.append(f"kernel {k} missing")
for m in bad: print("  " + m)
sys.exit(1 if bad else 0)
EOF
python3 "$T/roof.py" "$f" >"$T/roof.out" 2>&1
check "suite roofline: every kernel with finite positive rates and fractions of the probes in (0, 1.5]" \
    "[ $? = 0 ] || { cat '$T/roof.out' >&2; false; }"

# Suite prt_memory (issue 15), from the smoke run above: a CPU-path, a GPU-path and an auto bake of prt-object, each in its own
# bounce process, with finite positive budget parts and peaks; the CPU path's peak at least its budget (the arrays are
# written, so resident: a peak below them would be a measurement of the wrong process) and above its fixed part.
cat >"$T/mem.py" <<'EOF'
import json, math, sys
rows = json.load(open(sys.argv[1]))["suites"]["prt_memory"]["results"]
bad = []
def positive(r, key): return isinstance(r.get(key), (int, float)) and math.isfinite(r[key]) and r[key] > 0
paths = set()
for r in rows:
    if r.get("failed"):
        bad.append(f"{r.get('bake_path')}: failed ({r.get('failure')})")
        continue
    paths.add(r["bake_path"])
    for key in ("mesh_mib", "bvh_mib", "transport_mib", "budget_mib", "child_peak_rss_mib", "fixed_rss_mib", "peak_over_budget"):
        if not positive(r, key): bad.append(f"{r['bake_path']}: {key} = {r.get(key)}")
    if r["bake_path"] == "cpu" and not (r["child_peak_rss_mib"] >= r["budget_mib"] and r["child_peak_rss_mib"] > r["fixed_rss_mib"]):
        bad.append(f"cpu: peak {r['child_peak_rss_mib']} MiB below its budget {r['budget_mib']} or its fixed part {r['fixed_rss_mib']}")
if paths != {"cpu", "gpu", "auto"}: bad.append(f"paths measured: {sorted(paths)}")
for m in bad: print("  " + m)
sys.exit(1 if bad else 0)
EOF
python3 "$T/mem.py" "$f" >"$T/mem.out" 2>&1
check "suite prt_memory: both paths' peaks and budgets, the CPU path's peak at least its budget" \
    "[ $? = 0 ] || { cat '$T/mem.out' >&2; false; }"
# Suite roofline's glossy, Haar and double-precision rows (issue 15, bench/roofline_glossy.c, roofline_haar_gather.c,
# roofline_bake.c, suite_roofline.c), from the smoke run above: each present and not failed (the check above holds
# their rates and fractions), the traced ones (the glossy bake, the Haar bounce rays) with rays counted and timed, the
# double SH rows where the device has shaderFloat64 (the rows' precision says double; lavapipe has it).
cat >"$T/roof2.py" <<'EOF2'
import json, math, sys
rows = [r for r in json.load(open(sys.argv[1]))["suites"]["roofline"]["results"] if r["name"] == "roofline.kernel"]
by = {r.get("kernel"): r for r in rows}
bad = []
def positive(r, key): return isinstance(r.get(key), (int, float)) and math.isfinite(r[key]) and r[key] > 0
for k in ("prt_bake_glossy", "prt_haar_unshadowed", "prt_haar_hits", "prt_haar_gather", "sh_project_latlong_double", "sh_project_cube_double"):
    r = by.get(k)
    if r is None: bad.append(f"kernel {k} missing"); continue
    if r.get("failed"): bad.append(f"{k}: failed ({r.get('failure')})"); continue
    if not positive(r, "flop_per_s"): bad.append(f"{k}: flop_per_s = {r.get('flop_per_s')}")
for k in ("prt_bake_glossy", "prt_haar_hits"):
    r = by.get(k, {})
    if not (positive(r, "rays_traced") and r.get("node_visits_per_ray", 0) >= 1 and positive(r, "rays_per_s")):
        bad.append(f"{k}: no rays counted or timed")
if by.get("prt_haar_unshadowed", {}).get("rays_traced", 1) != 0: bad.append("prt_haar_unshadowed: traced rays")
if not by.get("sh_project_cube_double", {}).get("precision", "").startswith("double"): bad.append("sh_project_cube_double: precision not double")
if not by.get("prt_haar_gather", {}).get("gather_entries", 0) > 0: bad.append("prt_haar_gather: an empty gather matrix")
for m in bad: print("  " + m)
sys.exit(1 if bad else 0)
EOF2
python3 "$T/roof2.py" "$f" >"$T/roof2.out" 2>&1
check "suite roofline: the glossy bake, Haar unshadowed, bounce rays and gather, and double SH rows" \
    "[ $? = 0 ] || { cat '$T/roof2.out' >&2; false; }"
finish
