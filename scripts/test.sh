#!/usr/bin/env bash
# The README's test command: installs what it needs (idempotently), then runs the tests and
# the smokes. The lints are scripts/lint.sh and the long tests scripts/test-long.sh (.ci/run
# runs all three).
# Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s (at %d s) ===\n' "$*" "$SECONDS"; }

step "toolchain"
command -v cargo >/dev/null || { echo "cargo not found: install Rust (rustup) first" >&2; exit 1; }

step "tests"
cargo test --workspace

step "cli smoke"
cargo build --release -p siwms-cli
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
./target/release/siwms-cli simulate --json > "$tmp/m.json"
python3 -c "import json,sys; m=json.load(open('$tmp/m.json')); [m[k] for k in ['rva','rtdl','lafr','lafr_no_onset','snr','rms_e_slip','t_cut','stopping_distance','mean_decel','n_rhs','wall_secs']]; print('simulate --json ok:', {k: round(m[k],4) for k in ['rva','rtdl','lafr','snr','t_cut']})"
./target/release/siwms-cli road --class B --seed 3 --out "$tmp/road.csv"
./target/release/siwms-cli simulate --set scenario.road_file="$tmp/road.csv" --set scenario.surface=cobblestone --out "$tmp/run" > /dev/null
for f in metrics.json trace.csv config.toml signals.png signals.svg; do test -s "$tmp/run/$f" || { echo "missing $f" >&2; exit 1; }; done
./target/release/siwms-cli simulate --config "$tmp/run/config.toml" --json > "$tmp/m2.json"
if ./target/release/siwms-cli simulate --set vehicle.k_sus=-1 --out "$tmp/bad" 2> "$tmp/err.txt"; then echo "bad input accepted" >&2; exit 1; fi
grep -q "vehicle.k_sus" "$tmp/err.txt" && test ! -e "$tmp/bad"
./target/release/siwms-cli reproduce table4 --json --set solver.dt=2e-5 > "$tmp/t4.json"
python3 -c "import json; d=json.load(open('$tmp/t4.json')); c=d['cases']; assert len(c)==4 and all(not x['errors'] for x in c); print('reproduce table4 --json ok:', {x['case']: round(x['indexes']['rva']['degradation_pct']['mean'],4) for x in c})"
./target/release/siwms-cli optimize --points 6 --seeds 1 --set solver.dt=1e-4 --set scenario.motor=unpowered --quiet --out "$tmp/opt"
for f in results.csv ranking.csv summary.json jobs.tsv fig12_sensitivity.png fig13_before_after.svg fig14_uemf.png pareto_criteria.svg; do test -s "$tmp/opt/$f" || { echo "optimize: missing $f" >&2; exit 1; }; done
python3 -c "import json; s=json.load(open('$tmp/opt/summary.json')); assert s['optimum']['closeness'] >= s['baseline_closeness']; print('optimize ok: closeness', round(s['optimum']['closeness'],4), 'baseline', round(s['baseline_closeness'],4))"
echo "cli smoke: 6 passed, 0 failed"

step "diagnose smoke"
# make-case then diagnose a tiny null case (perturbed parameters + noise only).
./target/release/siwms-cli make-case params/diagnose/null_small.toml --out "$tmp/case"
./target/release/siwms-cli diagnose "$tmp/case" --out "$tmp/diag"
for f in report.json report.md indexes.svg; do test -s "$tmp/diag/$f" || { echo "missing $f" >&2; exit 1; }; done
python3 -c "import json; r=json.load(open('$tmp/diag/report.json')); assert r['format']=='siwms-diagnosis/1', r['format']; [r[k] for k in ['status','effects','candidates','localisation','gap_before','gap_after']]; assert r['status']=='none', r['localisation'][:3]; print('diagnose smoke ok: status', r['status'], 'in', round(r['wall_secs'],1), 's')"
echo "diagnose smoke: 1 passed, 0 failed"

step "benchmark diagnosis smoke"
# The blind benchmark end to end on its fixed 3-case subset (null, strong brake_lag,
# out-of-library) with short runs: sealing, blind diagnosis, verification, scoring, files.
# It fails only when the pipeline breaks, never on accuracy (3 cases measure none).
./target/release/siwms-cli benchmark diagnosis --smoke --out "$tmp/bench" > "$tmp/bench.txt"
grep -q "answer key sealed" "$tmp/bench.txt" || { echo "benchmark: key not sealed" >&2; exit 1; }
grep -q "answer key verified" "$tmp/bench.txt" || { echo "benchmark: key not verified" >&2; exit 1; }
for f in benchmark.json key.sha256 summary.json summary.md; do test -s "$tmp/bench/$f" || { echo "benchmark: missing $f" >&2; exit 1; }; done
(cd "$tmp/bench" && sha256sum --quiet -c key.sha256)
python3 -c "import json,os; s=json.load(open('$tmp/bench/summary.json')); assert s['n_cases']>=1 and s['n_errors']==0, s; [s[k] for k in ['top1_by_bucket','top3_by_bucket','confusion','null_false_positive','ool_unexplained','median_shrink','checks','cases']]; [os.path.getsize('$tmp/bench/reports/'+c['id']+'/report.json') for c in s['cases']]; print('benchmark smoke ok:', s['n_cases'], 'cases,', len(s['skipped']), 'skipped, key', s['key_digest_sha256'][:12])"
echo "benchmark diagnosis smoke: 1 passed, 0 failed"

step "browser dashboard: wasm build, wasm-vs-native (vitest), end-to-end in headless chromium"
if ! command -v chromium >/dev/null; then
    # Debian's chromium (not a browser download of a test tool); needs root, as on CI.
    export DEBIAN_FRONTEND=noninteractive
    apt-get update
    apt-get install -y chromium
fi
bash scripts/build-web.sh   # installs the wasm target, wasm-bindgen-cli and web/node_modules if missing
(cd web && npx vitest run)
(cd web && node tests/e2e.mjs)
echo "test command: all passed in $SECONDS s"
