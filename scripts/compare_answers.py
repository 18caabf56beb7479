#!/usr/bin/env python3
"""Solve every SDPLIB file and the Theorem 1 files with one or two `lmi` binaries and compare.

    scripts/compare_answers.py BIN [BIN2] [--files=NAME,NAME] [--sdplib DIR] [--paper DIR]

Each binary runs `BIN solve FILE --json --quiet`, best of N runs (environment variable N,
default 3) of its reported `solve_seconds`. One line per file: status, iterations (of which in
the extended-precision end game), best solve time per binary, and, with two binaries, whether
the JSON answers are identical (`x`, the six DIMACS errors, iterations and status compared
exactly: "same" or "DIFF") and the time ratio BIN2 / BIN. A change meant to leave the
arithmetic alone should print "all identical" at the end. Used for every solver change of
2026-12-17 (README, "Speed against CSDP and SDPA").
"""
import glob
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    opts = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--") and "=" in a)
    if not args or len(args) > 2:
        print(__doc__, file=sys.stderr)
        return 2
    sdplib = Path(opts.get("sdplib", ROOT.parent / "shared/sdplib"))
    paper = Path(opts.get("paper", ROOT.parent / "shared/paper-lmis"))
    only = opts["files"].split(",") if "files" in opts else None
    runs = int(os.environ.get("N", "3"))
    files = sorted(glob.glob(str(sdplib / "*.dat-s"))) + sorted(glob.glob(str(paper / "*.dat-s")))
    if only:
        files = [f for f in files if Path(f).name[: -len(".dat-s")] in only]
    total = [0.0] * len(args)
    identical = True
    for f in files:
        name = Path(f).name[: -len(".dat-s")]
        results = []
        for b in args:
            best, last = None, None
            for _ in range(runs):
                out = subprocess.run([b, "solve", f, "--json", "--quiet"], capture_output=True, text=True)
                last = json.loads(out.stdout.strip().splitlines()[-1])
                t = last["solve_seconds"]
                best = t if best is None else min(best, t)
            results.append((last, best))
        line = f"{name:20s}"
        for k, (j, t) in enumerate(results):
            total[k] += t
            line += f" | {j['status'][:10]:10s} {j['iterations']:3d}({j.get('extended_iterations', 0):2d}) {t * 1e3:8.2f} ms"
        if len(results) == 2:
            keys = ["x", "dimacs", "iterations", "status"]
            same = all(results[0][0].get(k) == results[1][0].get(k) for k in keys)
            identical &= same
            line += ("  same" if same else "  DIFF") + f"  ratio {results[1][1] / results[0][1]:.3f}"
        print(line, flush=True)
    tail = " | all identical" if len(args) == 2 and identical else ""
    print("total ms: " + " ".join(f"{t * 1e3:.1f}" for t in total) + tail)
    return 0


if __name__ == "__main__":
    sys.exit(main())
