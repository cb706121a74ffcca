#!/usr/bin/env bash
# Builds the no_std firmware skeleton (a static library, panic = "abort"), links it into
# host/main.c with the system C compiler, and runs the checks. Exit 0 when all hold.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cd "$here"
cargo build --release --locked "$@"
lib="$here/target/release/libdsa_firmware.a"
cc -std=c11 -O2 -Wall -Wextra -Werror host/main.c "$lib" -lm -o target/release/host-check

target/release/host-check
