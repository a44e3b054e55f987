"""Where a vmapped environment step's time goes: XLA:CPU's kernels timed one by one, by source line.

    python benchmarks/step_profile.py --scenario S0 --out benchmarks/results/step_profile_S0.md
    python benchmarks/step_profile.py --scenario S0 --env-set visit_count_bits=0

Runs `--num-envs` auto-resetting environments for `--steps` random-action steps on one of the
devices `env_throughput.py` makes (one per core), as it times them (the last state kept): compiled
once, then `--repeats` rounds of an untraced call and a call under JAX's profiler with XLA's
per-kernel trace events on (`--xla_cpu_enable_xprof_traceme`); each kernel's time is its median over
the rounds. Each kernel is an instruction of the optimised program, whose metadata names the Python
line that made it; a kernel's time goes to the innermost line outside `env/batched.py` (the loop
around the step) and this script that made its root instruction (a fusion's last), and to "(copy)"
for the copies XLA inserts on its own; the kernel table also names the lines whose instructions were
fused into it. The tables list the share of the kernels' summed time by line and the slowest
kernels. Kernel times are wall-clock inside the traced call, so other work on the core counts: pause
it, and compare shares rather than milliseconds across runs.
"""

from __future__ import annotations

import os
import sys

# XLA reads XLA_FLAGS when JAX makes its CPU client, at the first computation. Run as a script, this profile takes
# env_throughput.py's flags (one CPU device per core, 512-bit vectors on AVX-512; set by its import) and the trace
# events; imported where JAX already runs (tests/test_step_profile.py), it leaves the environment alone
SETS_FLAGS = "jax" not in sys.modules

from uavsearch.bench.env_throughput import _actions, _rollout  # noqa: E402  (first: its import sets its flags)

if SETS_FLAGS:  # nothing has run yet
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_enable_xprof_traceme=true").strip()

import argparse  # noqa: E402
import collections  # noqa: E402
import glob  # noqa: E402
import gzip  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import jax  # noqa: E402

from uavsearch.compiled import host_key  # noqa: E402
from uavsearch.env.make import make  # noqa: E402
from uavsearch.env.params import parse_overrides  # noqa: E402
from uavsearch.provenance import git_commit  # noqa: E402

# the rollout around the step and this script, which jits it: a kernel's site is inside the step
LOOP_FILES = ("batched.py", "env_throughput.py", os.path.basename(__file__))
LOCATION = re.compile(r"(\d+) \{file_name_id=(\d+) function_name_id=(\d+) line=(\d+)")
FRAME = re.compile(r"(\d+) \{file_location_id=(\d+) parent_frame_id=(\d+)")


def call_chains(hlo: str) -> dict[int, list[tuple[str, str, int]]]:
    """stack_frame_id -> the Python calls that made an instruction, innermost first: (file name, function, line)."""
    files, funcs, locs, frames, section = {}, {}, {}, {}, None
    for line in hlo.splitlines():
        s = line.strip()
        if s in ("FileNames", "FunctionNames", "FileLocations", "StackFrames"):
            section = s
            continue
        if s.startswith(("%", "ENTRY", "HloModule")):
            if frames:
                break
            section = None
            continue
        if section == "FileNames" and s:
            i, name = s.split(" ", 1)
            files[int(i)] = name.strip('"').rsplit("/", 1)[-1]
        elif section == "FunctionNames" and s:
            i, name = s.split(" ", 1)
            funcs[int(i)] = name.strip('"')
        elif section == "FileLocations" and (m := LOCATION.match(s)):
            locs[int(m[1])] = (files[int(m[2])], funcs[int(m[3])], int(m[4]))
        elif section == "StackFrames" and (m := FRAME.match(s)):
            # the text prints a frame's caller as its id + 1, and 1 for none (frame 3's caller is frame 2 when
            # it reads parent_frame_id=3; tests/test_step_profile.py checks this on a known call chain)
            frames[int(m[1])] = (int(m[2]), int(m[3]) - 1)

    def chain(frame: int) -> list[tuple[str, str, int]]:
        out, seen = [], set()
        while frame in frames and frame not in seen:
            seen.add(frame)
            loc, frame = frames[frame]
            if loc in locs:
                out.append(locs[loc])
        return out

    return {f: chain(f) for f in frames}


def _site(chain: list[tuple[str, str, int]]) -> str:
    """"file:function:line" of a chain's innermost call outside LOOP_FILES ("" if none)."""
    return next(("{}:{}:{}".format(*c) for c in chain if c[0] not in LOOP_FILES), "")


def kernel_sites(hlo: str) -> tuple[dict[str, str], dict[str, list[str]]]:
    """(instruction name -> its source line, fusion name -> the lines of the instructions fused into it, most
    frequent first). An instruction without a line is "(copy)" for XLA's copies and "(no source)" otherwise."""
    sites = {frame: _site(chain) for frame, chain in call_chains(hlo).items()}
    out, calls, inside, body = {}, {}, collections.defaultdict(collections.Counter), None
    for line in hlo.splitlines():
        if m := re.match(r"(?:ENTRY )?%([\w.\-]+) \(", line):  # a computation's header: its instructions follow
            body = m[1]
            continue
        m = re.match(r"\s*(?:ROOT )?%([\w.\-]+) = .*? ([a-z][\w-]*)\(", line)
        if not m:
            continue
        frame = re.search(r"stack_frame_id=(\d+)", line)
        where = sites.get(int(frame[1]), "") if frame else ""
        if body and where:
            inside[body][where] += 1
        if callee := re.search(r"calls=%([\w.\-]+)", line):
            calls[m[1]] = callee[1]
        out[m[1]] = where or ("(copy)" if m[2] == "copy" else "(no source)")
    fused = {name: [w for w, _ in inside[c].most_common()] for name, c in calls.items()}
    return out, fused


def kernel_times(trace_dir: str, names) -> collections.Counter:
    """instruction name -> summed microseconds of its trace events (events of other names are left out)."""
    path = glob.glob(f"{trace_dir}/**/perfetto_trace.json.gz", recursive=True)[0]
    with gzip.open(path) as f:
        trace = json.load(f)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    total = collections.Counter()
    for e in events:
        if e.get("ph") == "X" and e.get("name") in names:
            total[e["name"]] += e.get("dur", 0)
    return total


def _others(lines: list[str], root: str, n: int = 3) -> str:
    """The first n lines other than the root's, as a table cell."""
    rest = [w for w in lines if w != root][:n]
    return ", ".join(f"`{w}`" for w in rest)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="S0")
    ap.add_argument("--evader", default="evasive")
    ap.add_argument("--env-set", nargs="*", default=[], metavar="KEY=VALUE", help="overrides, as `--env-set` takes them")
    ap.add_argument("--num-envs", type=int, default=512)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5, help="traced calls: each kernel's median over them")
    ap.add_argument("--top", type=int, default=25, help="how many lines and kernels to list")
    ap.add_argument("--out", help="also write the tables here (markdown)")
    a = ap.parse_args()
    t_start = time.perf_counter()
    params = make(a.scenario, a.evader, **parse_overrides(a.env_set))
    acts = jax.jit(_actions(params, a.num_envs, a.steps))(jax.random.PRNGKey(1))
    compiled = jax.jit(_rollout(params)).lower(jax.random.PRNGKey(0), acts).compile()
    sites, fused = kernel_sites(compiled.as_text())
    call = lambda: jax.block_until_ready(compiled(jax.random.PRNGKey(0), acts))  # noqa: E731
    call()
    rates, traced, runs = [], [], []
    for _ in range(a.repeats):  # an untraced call, then a traced one, each round
        t0 = time.perf_counter()
        call()
        rates.append(a.num_envs * a.steps / (time.perf_counter() - t0))
        with tempfile.TemporaryDirectory() as trace_dir:
            jax.profiler.start_trace(trace_dir, create_perfetto_trace=True)
            t0 = time.perf_counter()
            call()
            traced.append(time.perf_counter() - t0)
            jax.profiler.stop_trace()
            runs.append(kernel_times(trace_dir, sites))
    times = collections.Counter({k: statistics.median(r[k] for r in runs) for k in set().union(*runs)})
    rate, traced_s, total = statistics.median(rates), statistics.median(traced), sum(times.values())
    by_site = collections.Counter()
    for name, us in times.items():
        by_site[sites[name]] += us
    lines = [
        f"`python benchmarks/step_profile.py {' '.join(sys.argv[1:])}` at {git_commit()}: {a.scenario} ({a.evader} evader"
        f"{', ' + ' '.join(a.env_set) if a.env_set else ''}), {a.num_envs} environments x {a.steps} steps on one device,"
        f" host {host_key()}; medians of {a.repeats} rounds: {rate:,.0f} env steps/s untraced, a traced call"
        f" {1e3 * traced_s:.1f} ms, its kernels {total / 1e3:.1f} ms (each kernel's median summed);"
        f" {time.perf_counter() - t_start:.0f} s.",
        "", "| share | ms | source line |", "|---|---|---|",
        *(f"| {100 * us / total:.1f}% | {us / 1e3:.1f} | `{where}` |" for where, us in by_site.most_common(a.top)),
        "", "| share | kernel | source line | also fused from |", "|---|---|---|---|",
        *(f"| {100 * us / total:.1f}% | `{name}` | `{sites[name]}` | {_others(fused.get(name, []), sites[name])} |"
          for name, us in times.most_common(a.top)),
    ]  # fmt: skip
    text = "\n".join(lines)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
