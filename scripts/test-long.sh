#!/usr/bin/env bash
# The long tests: the whole-case end-to-end diagnoses kept out of the README's test command
# (which must stay under 30 minutes cold), and the benchmark's tampering test. About 20
# minutes on two cores after the test command has built the test binaries; .ci/run runs it
# after scripts/test.sh.
# Usage: bash scripts/test-long.sh
set -euo pipefail
cd "$(dirname "$0")/.."

command -v cargo >/dev/null || { echo "cargo not found: install Rust (rustup) first" >&2; exit 1; }
printf '\n=== %s ===\n' "long tests: end-to-end diagnoses of generated cases, a benchmark key's tampering caught"
# --workspace: the same test binaries as the test command's `cargo test --workspace` (with
# -p siwms-core alone the library's features differ and it would be rebuilt).
cargo test --workspace -- --ignored diagnose::tests::long:: key_is_sealed_before_diagnosis_and_tampering_fails_the_run
