#!/usr/bin/env bash
# The workspace's test command (README): installs what the tests need, then
# runs every test. Shared data sets are read from $CLUTTER_SHARED_DATA or
# ../shared/data beside the checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ -z "${CLUTTER_SHARED_DATA:-}" && -d ../shared/data ]]; then
    CLUTTER_SHARED_DATA="$(cd ../shared/data && pwd)"
    export CLUTTER_SHARED_DATA
fi
if [[ -z "${CLUTTER_SHARED_DATA:-}" ]]; then
    echo "note: ../shared/data not found; tests that need the shared data sets will report SKIPPED" >&2
fi
cargo test --workspace --locked "$@"
