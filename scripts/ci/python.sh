#!/usr/bin/env bash
# CI step for the Python package `exograsp` (crates/python, PyO3 + maturin, abi3 wheel for
# CPython ≥ 3.9): lints the crate, builds the wheel with maturin in a virtual environment,
# installs it into a fresh one and runs its pytest suite, which compares the bindings with the
# `exograsp` CLI's JSON on the bundled frames. Needs python3 with venv (apt: python3-venv if
# missing) and PyPI (maturin, numpy, pytest).
#
# Env: EXOGRASP_PY_DIR (default target/python: venvs, wheel, the crate's cargo target).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
workspace_target="${CARGO_TARGET_DIR:-$root/target}"
dir="${EXOGRASP_PY_DIR:-$root/target/python}"
mkdir -p "$dir"

if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
    echo "== python: apt-get install python3-venv"
    apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
fi

echo "== python: build venv (maturin, numpy, pytest from PyPI)"
python3 -m venv "$dir/venv-build"
"$dir/venv-build/bin/pip" install -q --disable-pip-version-check 'maturin>=1.5,<2' numpy pytest

# The crate is a workspace of its own; its release build (thin LTO) keeps to its own target.
export CARGO_TARGET_DIR="$dir"
manifest=crates/python/Cargo.toml

echo "== python: rustfmt, clippy"
cargo fmt --manifest-path "$manifest" -- --check
cargo clippy --manifest-path "$manifest" --all-targets -- -D warnings

# In CI the wheel is built without link-time optimisation: it is tested, not shipped, and thin
# LTO doubles the build. The wheel's size and build time in the README are those of a
# `maturin build --release` with the crate's own profile (thin LTO).
if [[ "${CI:-}" == true ]]; then
    export CARGO_PROFILE_RELEASE_LTO=false
fi
echo "== python: wheel (maturin build --release)"
rm -rf "$dir/wheels"
start=$(date +%s)
"$dir/venv-build/bin/maturin" build --release --quiet -m "$manifest" -o "$dir/wheels"
wheel=$(ls "$dir"/wheels/exograsp-*.whl)
echo "wheel: $(basename "$wheel"), $(du -k "$wheel" | cut -f1) KiB, built in $(($(date +%s) - start)) s"

echo "== python: install into a fresh venv"
python3 -m venv --clear "$dir/venv-test"
"$dir/venv-test/bin/pip" install -q --disable-pip-version-check "$wheel" pytest

echo "== python: the exograsp CLI to compare with"
# The test profile, as `cargo test --workspace` built it: its artifacts are reused (on a clean
# clone nothing was compiled again; a crate whose features differ without the workspace's
# dev-dependencies would be rebuilt).
CARGO_TARGET_DIR="$workspace_target" cargo build -p exograsp --profile test --quiet
export EXOGRASP_BIN="$workspace_target/debug/exograsp"

echo "== python: pytest"
cd "$dir"  # not the source tree: the installed wheel is what is tested
"$dir/venv-test/bin/python" -m pytest "$root/crates/python/tests" -q -p no:cacheprovider
