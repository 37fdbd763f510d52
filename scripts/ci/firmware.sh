#!/usr/bin/env bash
# The glove firmware on its boards: builds the no_std crates for the ESP32-C3's target (no std
# may creep in), both board binaries (Arduino Uno: pinned nightly + build-std on avr-none;
# ESP32-C3: stable on riscv32imc-unknown-none-elf), reports their flash and RAM, builds the
# simavr harness and runs the emulated-Uno end-to-end tests (required here:
# EXOGRASP_REQUIRE_EMULATOR=1). Idempotent; installs its own packages and toolchains.
set -euo pipefail
cd "$(dirname "$0")/../.."
export CARGO_TERM_COLOR=never

# Must match crates/firmware/board-uno/rust-toolchain.toml.
NIGHTLY=nightly-2026-05-19
UNO=crates/firmware/board-uno
ESP=crates/firmware/board-esp32c3
UNO_ELF=$UNO/target/avr-none/release/exograsp-board-uno.elf
UNO_SIM=$UNO/target/sim/uno_sim

echo "== firmware: packages (gcc-avr, avr-libc, simavr) and toolchains"
missing=()
for p in gcc gcc-avr avr-libc binutils-avr simavr libsimavr-dev; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# The toolchains come from rustup's distribution server, which is not one of the package
# registries every CI machine reaches: without it the step says so and stops here (the rest of
# CI goes on), rather than failing on the network.
if ! rustup toolchain install "$NIGHTLY" --profile minimal --component rust-src ||
    ! rustup target add riscv32imc-unknown-none-elf; then
    echo "== firmware: SKIPPED: rustup could not install $NIGHTLY with rust-src and the" \
        "riscv32imc-unknown-none-elf target (no access to its distribution server?);" \
        "the boards, the no_std build and the emulated Uno were not checked" >&2
    exit 0
fi

echo "== firmware: no_std crates (exograsp-firmware, exograsp-protocol) for riscv32imc-unknown-none-elf"
cargo build --release --locked -p exograsp-firmware -p exograsp-protocol \
    --target riscv32imc-unknown-none-elf --target-dir target/firmware-nostd

echo "== firmware: Arduino Uno binary (avr-none, $NIGHTLY, build-std)"
(cd "$UNO" && cargo build --release --locked)
avr-size --format=avr --mcu=atmega328p "$UNO_ELF"

echo "== firmware: ESP32-C3 binary (riscv32imc-unknown-none-elf)"
(cd "$ESP" && cargo build --release --locked)
size --target=elf32-little -A "$ESP/target/riscv32imc-unknown-none-elf/release/exograsp-board-esp32c3" \
    | awk 'NR == 2 || $1 ~ /^\.(text|rodata|rwtext|trap|flash\.appdesc|data|bss)$/'

echo "== firmware: simavr harness"
mkdir -p "$UNO/target/sim"
gcc -O2 -Wall -Wextra -Werror -I/usr/include/simavr -o "$UNO_SIM" "$UNO/sim/uno_sim.c" -lsimavr -lutil

echo "== firmware: the emulated Uno end to end (link probe, closed-loop run, watchdog, garbage)"
EXOGRASP_REQUIRE_EMULATOR=1 EXOGRASP_UNO_ELF="$PWD/$UNO_ELF" EXOGRASP_UNO_SIM="$PWD/$UNO_SIM" \
    cargo test --locked -p exograsp --test uno_emulator -- --test-threads=1 --nocapture
