#!/usr/bin/env bash
# Runs a case on a fresh machine: sets up the build tools, builds cmps in release and runs it.
# Usage: bash scripts/run.sh CASE.toml [cmps run options, e.g. --out DIR --end 0.5]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$root/scripts/setup.sh"
cd "$root"
exec cargo run --release -p cmps-cli -- run "$@"
