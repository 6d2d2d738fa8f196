#!/usr/bin/env bash
# Runs one coverage-guided fuzz target for a while (not part of CI):
#   tests/fuzz/run.sh front_end 600     # the front end, ten minutes
#   tests/fuzz/run.sh pipeline 600      # every engine against the interpreter
#   tests/fuzz/run.sh allocator 600     # the Pixel-Planes allocator in tight memory
# Needs the nightly toolchain and cargo-fuzz (installed here if missing). A crash leaves
# its input in tests/fuzz/artifacts/TARGET/; fix it and keep the input as a regression
# case (tests/errors/ for the front end, tests/corpus/ for the engines).
set -euo pipefail
cd "$(dirname "$0")"
target=${1:-front_end}
secs=${2:-60}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz
mkdir -p "corpus/$target"
if [ "$target" = front_end ]; then
    # Seeds: every stdlib texture and every case of the error corpus.
    cp ../../stdlib/*.tc ../errors/*.tc "corpus/$target/"
fi
flags=()
# The pipeline and allocator targets hash their bytes into a seed, so comparison tracing (most of an
# execution's time under Cranelift's compile) cannot steer it; it runs without.
[ "$target" = pipeline ] && flags=(--features pipeline --no-trace-compares)
[ "$target" = allocator ] && flags=(--features allocator --no-trace-compares)
# No sanitizer by default: the product's code has no `unsafe` (the workspace denies it), so
# a panic is what the fuzzer can find, and without AddressSanitizer it runs about ten times
# as many inputs. SANITIZER=address (or another of cargo-fuzz's) puts one back.
cargo +nightly fuzz run -s "${SANITIZER:-none}" "${flags[@]}" "$target" "corpus/$target" -- \
    -max_total_time="$secs" -print_final_stats=1 ${FUZZ_ARGS:-}
