#!/usr/bin/env python3
"""Times our solver against CSDP and SDPA on SDPA files and prints a markdown table.

Normally run through scripts/peers-table.sh (see the usage text there or `--help`).

For each problem, in one run, the three solvers are launched N times each, interleaved
in rotating order (ours, csdp, sdpa; csdp, sdpa, ours; sdpa, ours, csdp; ...: with N a
multiple of 3 each starts a third of the rounds), and the median process wall time of each is
reported (time.perf_counter around subprocess.run, so process start-up and file reading
are included for all three). A solver that crashes, times out, or prints no objective shows
as "fail". The ratio column is ours / min(successful peers); its geometric mean is given
over the SDPLIB problems and over the SDPLIB problems with m <= 500.
"""

import argparse
import json
import math
import os
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The tables up to 311b33f covered these 20 problems (hinf5–8, infp1 and infd1 left out);
# their geometric mean is still printed, for comparison with those tables.
EARLIER_20 = [
    "control1", "control2", "control3", "control4", "control5",
    "hinf1", "hinf2", "hinf3", "hinf4",
    "truss1", "truss2", "truss3", "truss4",
    "theta1", "theta2", "qap5", "qap6", "mcp100", "gpp100", "arch0",
]
DEFAULT_PAPER = ["thm1_n4_R1", "thm1_n4_R1_scaled"]


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def target_dir():
    t = os.environ.get("CARGO_TARGET_DIR")
    return Path(t) if t else ROOT / "target"


def release_dir():
    """Where cargo puts release artifacts: under the target triple that `.cargo/config.toml`
    names (build.target), else directly under the target directory."""
    named = target_dir() / TRIPLE / "release"
    return named if (ROOT / ".cargo/config.toml").exists() else target_dir() / "release"


# The build target of `.cargo/config.toml` (static executables).
TRIPLE = "x86_64-unknown-linux-gnu"


def problem_m(path):
    """Number of variables m: the first non-comment line of an SDPA file."""
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not s or s[0] in '"*':
                continue
            return int(re.split(r"[\s,;(){}]+", s)[0])
    return None


def timed(cmd, timeout, cwd=None):
    """Runs cmd; returns (wall seconds, CompletedProcess or None on timeout/launch error)."""
    t0 = time.perf_counter()
    try:
        cp = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return time.perf_counter() - t0, None
    except OSError as e:
        log(f"  cannot run {cmd[0]}: {e}")
        return 0.0, None
    return time.perf_counter() - t0, cp


SUMMARY_RE = re.compile(r"^\S+ (\S+) obj (\S+) .*time ([0-9.eE+-]+)s")


def run_ours(base_cmd, path, timeout):
    if any("{}" in a for a in base_cmd):
        cmd = [a.replace("{}", str(path)) for a in base_cmd]
    else:
        cmd = base_cmd + [str(path)]
    wall, cp = timed(cmd, timeout)
    if cp is None:
        return wall, None, "timeout"
    lines = [l for l in cp.stdout.strip().splitlines() if l.strip()]
    last = lines[-1] if lines else ""
    try:
        j = json.loads(last)
        return wall, float(j["objective"]) if j.get("objective") is not None else None, str(j["status"])
    except (ValueError, KeyError, TypeError):
        pass
    m = SUMMARY_RE.match(last)  # sdp-core's examples/solve_file summary line
    if m:
        return wall, float(m.group(2)), m.group(1)
    return wall, None, f"fail(exit {cp.returncode})"


def run_csdp(path, timeout):
    wall, cp = timed(["csdp", str(path)], timeout)
    if cp is None:
        return wall, None, "timeout"
    out = cp.stdout
    m = re.search(r"^Primal objective value:\s*(\S+)", out, re.M)
    st = re.search(r"^(Success|Partial Success|Failure|Declared \w+ \w+)", out, re.M)
    status = st.group(1) if st else f"exit {cp.returncode}"
    infeasible = re.search(r"^Success: SDP is (primal|dual) infeasible", out, re.M)
    if infeasible:
        # No objective is printed; the declaration is CSDP's answer.
        return wall, INFEASIBLE, f"{infeasible.group(1)} infeasible"
    if m is None or status.startswith("Failure"):
        return wall, None, status
    return wall, float(m.group(1)), status


def run_sdpa(path, timeout, tmp):
    out_file = Path(tmp) / "sdpa.out"
    if out_file.exists():
        out_file.unlink()
    wall, cp = timed(["sdpa", str(path), str(out_file)], timeout)
    if cp is None:
        return wall, None, "timeout"
    try:
        text = out_file.read_text()
    except OSError:
        return wall, None, f"exit {cp.returncode}"
    m = re.search(r"^objValPrimal\s*=\s*(\S+)", text, re.M)
    st = re.search(r"^phase\.value\s*=\s*(\S+)", text, re.M)
    status = st.group(1) if st else "?"
    if m is None or status == "noINFO":
        return wall, None, status
    return wall, float(m.group(1)), status


# Stands for the objective of a solver's infeasibility declaration (CSDP prints none).
INFEASIBLE = float("nan")


def fmt_t(res):
    return "fail" if res["fail"] else f"{res['t']:.3f}"


def fmt_obj(res, ok_status):
    if res["obj"] is None:
        return "fail"
    if math.isnan(res["obj"]):
        return res["status"]
    s = f"{res['obj']:.7g}"
    if res["status"] not in ok_status:
        s += f" ({res['status']})"
    return s


def geomean(xs):
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else float("nan")


def ensure_built(ours_cmd):
    exe = Path(ours_cmd[0])
    if exe.exists():
        return
    if exe.name == "lmi":
        build = ["cargo", "build", "--release", "-p", "synthesis", "--bin", "lmi"]
    elif exe.name == "solve_file":
        build = ["cargo", "build", "--release", "-p", "sdp-core", "--example", "solve_file"]
    else:
        return
    log(f"{exe} missing, building: {' '.join(build)}")
    subprocess.run(build, cwd=ROOT, check=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("problems", nargs="*", help="problem names (looked up in --sdplib, then --paper) or .dat-s paths")
    ap.add_argument("-n", type=int, default=3, help="runs per solver and problem (default 3)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per run (default 300)")
    ap.add_argument("--ours-cmd", help="our solver command, FILE appended or substituted for {} "
                    "(default: TARGET/x86_64-unknown-linux-gnu/release/lmi solve {} --json --quiet)")
    ap.add_argument("--sdplib", default=str(ROOT.parent / "shared/sdplib"))
    ap.add_argument("--paper", default=str(ROOT.parent / "shared/paper-lmis"))
    ap.add_argument("-o", "--output", help="also write the markdown to this file")
    a = ap.parse_args()

    if a.ours_cmd:
        ours_cmd = shlex.split(a.ours_cmd)
    else:
        ours_cmd = [str(release_dir() / "lmi"), "solve", "{}", "--json", "--quiet"]
    ensure_built(ours_cmd)

    sdplib, paper = Path(a.sdplib), Path(a.paper)
    default_sdplib = sorted(p.name[: -len(".dat-s")] for p in sdplib.glob("*.dat-s"))
    names = a.problems or default_sdplib + DEFAULT_PAPER
    probs = []
    for n in names:
        p = Path(n)
        if p.suffix != ".dat-s" or not p.exists():
            cands = [sdplib / f"{n}.dat-s", paper / f"{n}.dat-s"]
            p = next((c for c in cands if c.exists()), None)
        if p is None:
            log(f"skipping {n}: file not found")
            continue
        probs.append((p.name[: -len(".dat-s")], p.resolve(), p.resolve().parent == sdplib.resolve()))

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, path, is_sdplib in probs:
            m = problem_m(path)
            runs = {"ours": [], "csdp": [], "sdpa": []}
            launch = {
                "ours": lambda: run_ours(ours_cmd, path, a.timeout),
                "csdp": lambda: run_csdp(path, a.timeout),
                "sdpa": lambda: run_sdpa(path, a.timeout, tmp),
            }
            order = list(launch)
            for r in range(a.n):
                # The first process of a round runs after the previous round's last one and
                # is slower by a few tenths of a millisecond here (2026-12-20, the same binary
                # twice in a row: truss1 2.38 against 1.98 ms first and second), so the
                # order rotates: over 3k runs each solver starts k rounds.
                for k in order[r % 3:] + order[: r % 3]:
                    runs[k].append(launch[k]())
            res = {}
            for k, rs in runs.items():
                good = [r for r in rs if r[1] is not None]
                last = (good or rs)[-1]
                res[k] = {
                    "t": statistics.median(r[0] for r in good) if good else None,
                    "obj": last[1],
                    "status": last[2],
                    "fail": not good,
                }
            peers = [res[k]["t"] for k in ("csdp", "sdpa") if not res[k]["fail"]]
            ratio = res["ours"]["t"] / min(peers) if peers and not res["ours"]["fail"] else None
            rows.append((name, m, is_sdplib, res, ratio))
            log(f"{name}: ours {res['ours']['t']} ({res['ours']['status']}) csdp {res['csdp']['t']} "
                f"sdpa {res['sdpa']['t']} ratio {ratio}")

    md = ["| problem | m | ours (s) | csdp (s) | sdpa (s) | ours/faster peer | our status | objectives (ours, csdp, sdpa) |",
          "|---|---:|---:|---:|---:|---:|---|---|"]
    for name, m, _, res, ratio in rows:
        objs = ", ".join([
            fmt_obj(res["ours"], {"optimal"}),
            fmt_obj(res["csdp"], {"Success"}),
            fmt_obj(res["sdpa"], {"pdOPT"}),
        ])
        md.append(f"| {name} | {m} | {fmt_t(res['ours'])} | {fmt_t(res['csdp'])} | {fmt_t(res['sdpa'])} | "
                  f"{'–' if ratio is None else f'{ratio:.2f}'} | {res['ours']['status']} | {objs} |")
    sd = [r for r in rows if r[2] and r[4] is not None]
    small = [r for r in sd if r[1] is not None and r[1] <= 500]
    md.append("")
    md.append(f"Geometric mean of ours/faster peer over the SDPLIB problems: {geomean([r[4] for r in sd]):.3f} "
              f"({len(sd)} problems)")
    md.append(f"Geometric mean of ours/faster peer over the SDPLIB problems with m ≤ 500: "
              f"{geomean([r[4] for r in small]):.3f} ({len(small)} problems)")
    earlier = [r for r in sd if r[0] in EARLIER_20]
    md.append(f"Geometric mean over the 20 problems of the earlier tables (without hinf5–8, infp1, "
              f"infd1): {geomean([r[4] for r in earlier]):.3f} ({len(earlier)} problems)")
    md.append("")
    md.append(f"Median of {a.n} runs per solver, process wall time, timeout {a.timeout:g} s; "
              f"ours = `{' '.join(Path(x).name if i == 0 else x for i, x in enumerate(ours_cmd))}`.")
    text = "\n".join(md)
    print(text)
    if a.output:
        Path(a.output).write_text(text + "\n")


if __name__ == "__main__":
    main()
