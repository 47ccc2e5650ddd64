#!/usr/bin/env bash
# The lints CI gates on: rustfmt and clippy with warnings as errors (installs the components
# if missing). About 4 minutes cold on two cores. Usage: bash scripts/lint.sh
set -euo pipefail
cd "$(dirname "$0")/.."

command -v cargo >/dev/null || { echo "cargo not found: install Rust (rustup) first" >&2; exit 1; }
rustup component list --installed 2>/dev/null | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed 2>/dev/null | grep -q '^clippy' || rustup component add clippy
printf '\n=== %s ===\n' "format"
cargo fmt --all -- --check
printf '\n=== %s ===\n' "clippy"
cargo clippy --workspace --all-targets -- -D warnings
