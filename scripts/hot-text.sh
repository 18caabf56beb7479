#!/bin/bash
# hot-text.sh — make synthesis/hot-text.txt, the functions `lmi` runs on typical work, which
# synthesis/build.rs hands to the linker (LLD's --symbol-ordering-file) to place together.
#
# Usage:
#   scripts/hot-text.sh           build, record, write synthesis/hot-text.txt, rebuild, check
#   scripts/hot-text.sh --check   only report how many of the list's names the binary has
#
# The record: valgrind's callgrind (every function executed, not a sample) on `lmi solve` of
# SDPLIB's truss4, control1, hinf1, hinf7 (its triple-double rerun), theta1, qap5, mcp100
# and arch0, the paper's Theorem 1 LMI (both files of ../shared/paper-lmis) and the main job
# (`lmi mip`). The list is ordered by
# the number of those runs that executed a function (most first: start-up, reading, the
# double-precision iteration), then by name, so that the code every solve runs comes first
# and the double-double end game's after it. Names are mangled; they depend on the build (see
# synthesis/build.rs), so the list is made from the binary `cargo build --release` gives.
# Needs valgrind, nm and python3.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/x86_64-unknown-linux-gnu/release/lmi"
list=synthesis/hot-text.txt
check() {
  python3 - "$bin" "$list" <<'PY'
import subprocess, sys
b, l = sys.argv[1], sys.argv[2]
names = [x.strip() for x in open(l) if x.strip()]
syms = {}
for line in subprocess.run(["nm", "-S", b], capture_output=True, text=True).stdout.splitlines():
    p = line.split()
    if len(p) == 4 and p[2] in "tT":
        syms[p[3]] = (int(p[0], 16), int(p[1], 16))
found = [syms[n] for n in names if n in syms]
if not found:
    print(f"{l}: none of its {len(names)} names is in {b}")
    sys.exit(0)
lo = min(a for a, _ in found); hi = max(a + s for a, s in found)
print(f"{l}: {len(found)} of its {len(names)} names are in {b}, "
      f"{sum(s for _, s in found) / 1024:.0f} kB of code placed in {(hi - lo) / 1024:.0f} kB")
PY
}
if [ "${1:-}" = "--check" ]; then
  check
  exit 0
fi
cargo build --release
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
runs=()
for f in truss4 control1 hinf1 hinf7 theta1 qap5 mcp100 arch0; do
  runs+=("solve --quiet ../shared/sdplib/$f.dat-s")
done
for f in thm1_n4_R1 thm1_n4_R1_scaled; do
  runs+=("solve --quiet ../shared/paper-lmis/$f.dat-s")
done
runs+=("mip")
k=0
for r in "${runs[@]}"; do
  k=$((k + 1))
  # shellcheck disable=SC2086 # the run's words
  # (Its exit code is the solve's status: hinf7 ends `reduced_accuracy`.)
  valgrind --tool=callgrind --demangle=no --callgrind-out-file="$tmp/cg.$k" "$bin" $r \
    >/dev/null 2>&1 || true
  echo "recorded: lmi $r" >&2
done
python3 - "$bin" "$tmp" "$list" <<'PY'
import collections, glob, re, subprocess, sys
b, tmp, out = sys.argv[1:]
text = set()
for line in subprocess.run(["nm", b], capture_output=True, text=True).stdout.splitlines():
    p = line.split()
    if len(p) == 3 and p[1] in "tT":
        text.add(p[2])
count = collections.Counter()
for f in glob.glob(tmp + "/cg.*"):
    names = set()
    for line in open(f, errors="replace"):
        m = re.match(r"c?fn=\(\d+\) (\S+)", line)
        if m and m.group(1) in text:
            names.add(m.group(1))
    count.update(names)
order = sorted(count, key=lambda n: (-count[n], n))
open(out, "w").write("".join(n + "\n" for n in order))
print(f"{out}: {len(order)} functions", file=sys.stderr)
PY
cargo build --release
check
