#!/bin/bash
# peers-table.sh — time our solver against CSDP and SDPA and print a markdown table.
#
# Usage:
#   scripts/peers-table.sh [-n N] [--timeout S] [--ours-cmd CMD] [-o FILE] [PROBLEM ...]
#
#   PROBLEM    SDPLIB names (looked up in ../shared/sdplib), paper-LMI names (looked up in
#              ../shared/paper-lmis) or paths to .dat-s files. Default: every file of
#              ../shared/sdplib (26, all with m <= 500), then thm1_n4_R1 and
#              thm1_n4_R1_scaled.
#   -n N       runs per solver and problem, median reported (default 3)
#   --timeout S  per-run limit in seconds (default 300); a timeout shows as "fail"
#   --ours-cmd CMD  our solver; the file is appended, or substituted for {}. Default:
#              "$CARGO_TARGET_DIR/x86_64-unknown-linux-gnu/release/lmi solve {} --json --quiet"
#              (target/ if unset; the triple is the build target of .cargo/config.toml),
#              built with cargo build --release when missing. The last stdout line must be
#              the JSON object of `lmi solve --json`, or the summary line of sdp-core's
#              example, e.g. --ours-cmd
#              "$CARGO_TARGET_DIR/x86_64-unknown-linux-gnu/release/examples/solve_file".
#   -o FILE    also write the table to FILE
#
# Peers: `csdp FILE` and `sdpa FILE OUT` (OUT in a temporary directory). The three solvers
# run interleaved in rotating order (each starts a third of the rounds when N is a multiple
# of 3), N times each, in the same run; times are process wall times
# (python time.perf_counter around the subprocess). Prints the table (columns: problem, m,
# ours, csdp, sdpa, ours/faster peer, our status, objectives) and the geometric mean of
# ours/faster peer over the SDPLIB problems, over those with m <= 500 and over the 20 of the
# tables up to 311b33f (which left out hinf5-8, infp1 and infd1). A peer's
# infeasibility declaration counts as its answer (CSDP prints no objective then). Progress goes to
# stderr. Needs python3; the work is done by scripts/peers_table.py.
#
# The peers inherit the environment: OPENBLAS_NUM_THREADS=1 runs their OpenBLAS on one
# thread, which in a noisy phase of a shared 2-core host is the faster configuration on
# most of these small problems (2026-12-20: CSDP on qap6 0.048 s instead of 0.086 s, on
# hinf1 0.024 s instead of 0.040 s; README, "Speed against CSDP and SDPA"). Run the table
# both ways and quote the worse ratio.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exec python3 "$here/peers_table.py" "$@"
