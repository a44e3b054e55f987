"""Environment throughput before and after worlds became data, interleaved in one run.

    python benchmarks/world_throughput.py --base b57a243 --out benchmarks/results/world_throughput.json

Two long-lived worker processes, one importing the package from a checkout of `--base` (a git
worktree made under /tmp if none is given with `--base-dir`) and one from this checkout, each
compile their rollouts once and then time one call whenever the parent asks, so that the figures
of both codes (and MPE2's simple_tag, timed in the parent) alternate under the same machine load.
Each figure is `--num-envs` auto-resetting environments stepped `--steps` times with random
actions drawn before the clock starts, split over one XLA CPU device per core with pmap, as
`benchmarks/env_throughput.py` does. The new code is timed three times (`WORLDS`): with the world a
constant of the program (an EnvParams closed over, as the old code always was, "new"), and with the world
a traced argument (the `Env` passed in, what training on many worlds needs), copied once for each
environment before the loop as `env.batched` steps them ("new_traced") or read by every environment from the
one copy passed in ("new_traced_shared": the same operations, but XLA:CPU then broadcasts the world inside its
kernels, which costs about a tenth; the trainers and the evaluation still step their one world this way).
Every figure is taken in two modes
(`MODES`): with the rollout's last state returned beside its checksum of rewards and observations, as a
training loop carries it ("kept", the like-for-like figure), and with the checksum alone ("checksum", how
this benchmark timed before): XLA then drops the state fields no reward or observation reads, which the
old code's constant world let it do for the reading the world does not use. Reports the medians, the
median of the per-round ratios new/old (masking's cost at N = 3 on S0 is in it: every slot is
active there) and the ratio to MPE2. With `--jaxmarl-python` (an interpreter with `jaxmarl` installed, e.g.
a venv of `pip install jaxmarl==0.2.0 jax==<this jax>`), a third worker times JaxMARL's MPE simple_tag (the
same four agents as MPE2's, its discrete actions drawn before the clock, its own auto-reset) the same way,
and the ratios to it are reported too.

    python benchmarks/world_throughput.py --base a3830cf --algos mappo ngasac --out benchmarks/results/trainer_world.json

With `--algos`, the workers time training instead: each algorithm's default config on S0 (evasive; another
scenario, or family:train, with `--train-scenario`), its
run loop (`trainer.jit_run`) over `--train-steps` environment steps per call, on one device (as `uavsearch
train` runs), from a state warmed by one call; the new code's trainers step the world they hold in their
state (traced), the old ones closed over it.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _xla_flags() -> str:
    """One CPU device per core, and 512-bit vectors where the CPU has AVX-512 (as env_throughput)."""
    from uavsearch.bench.env_throughput import DEVICES_FLAG, WIDE_FLAG, _has_avx512

    return DEVICES_FLAG + (" " + WIDE_FLAG if _has_avx512() else "")


def train_worker(algos: list[str], steps: dict, scenario: str = "S0") -> None:
    """Compile each algorithm's run loop (in the checkout this process imports), run it once, then answer
    each stdin line (an algorithm) with the environment steps per second of one more call."""
    import jax
    import jax.numpy as jnp

    from uavsearch.algorithms.common.trainer import jit_run
    from uavsearch.algorithms.registry import TRAINERS

    timers = {}  # timed here, not by bench.report.run_loop_timer: the base checkout this worker imports predates it
    for algo in algos:
        cls, make_trainer = TRAINERS[algo]
        evader = None if ":" in scenario else "evasive"  # a family draws each world's evader
        trainer = make_trainer(cls(algo=algo, scenario=scenario, evader=evader))
        run, n = jit_run(trainer, donate=True), steps[algo]
        box = [jax.block_until_ready(run(jax.tree.map(jnp.copy, trainer.init(jax.random.PRNGKey(0))), n)[0])]

        def timed(run=run, n=n, box=box):
            t0 = time.perf_counter()
            box[0] = jax.block_until_ready(run(box[0], n)[0])
            return n / (time.perf_counter() - t0)

        timers[algo] = timed
    print("ready", flush=True)
    for line in sys.stdin:
        print(timers[line.strip()](), flush=True)


MODES = ("kept", "checksum")  # the last state returned beside the checksum, or the checksum alone


def _rollout(params, keep: bool, copies: bool = False):
    """(key, actions [T, E, N, 2]) -> the checksum of every step's rewards and observations, with the last state
    too where `keep` (as a training loop carries it). Written here with `reset`, `step` and `rng.split`, which
    both checkouts have, so that the old and the new code are timed in one scan. With the checksum alone XLA
    drops every state field that no reward or observation reads: in the old code, whose world was a constant,
    the grids of the reading the world does not use; in the new code, which computes every reading and
    selects one, nothing. With `copies` (the new code's Env only), the world is copied once for each
    environment before the loop (`env.world.per_env`, as `env.batched` steps many environments), else every
    environment reads the one world passed in."""
    import jax
    import jax.numpy as jnp

    from uavsearch import rng
    from uavsearch.env.core import reset, step

    def run(key, actions):
        n_envs = actions.shape[1]
        k_reset, k_run = jax.random.split(key)
        env, axis = params, None
        if copies:
            from uavsearch.env.world import per_env

            env, axis = per_env(params, n_envs), 0
        _, state = jax.vmap(reset, in_axes=(0, axis))(jax.random.split(k_reset, n_envs), env)
        batched_step = jax.vmap(step, in_axes=(0, 0, 0, axis))

        def body(s, k_a):
            obs, s, reward, *_ = batched_step(rng.split(k_a[0], n_envs), s, k_a[1], env)
            return s, jnp.sum(reward) + jnp.sum(obs)

        last, sums = jax.lax.scan(body, state, (jax.random.split(k_run, actions.shape[0]), actions))
        return (jnp.sum(sums), last) if keep else jnp.sum(sums)

    return run


WORLDS = ("closed", "traced", "traced_shared")  # how a worker's rollout holds the world: see `worker`


def worker(scenarios: list[str], num_envs: int, steps: int, world: str) -> None:
    """Compile one pmapped rollout per scenario and mode (`MODES`, in the checkout this process imports), then
    answer each stdin line ("SCENARIO MODE") with a rate. `world` (`WORLDS`): closed, an EnvParams closed over
    (a constant of the program, as the old code always was); traced, the `Env` passed in and copied for each
    environment (as `env.batched` steps them); traced_shared, the `Env` passed in and read by every
    environment."""
    import jax

    from uavsearch.bench.env_throughput import _actions, _timer
    from uavsearch.env.make import make

    n_dev = jax.local_device_count()
    rates = {}
    for name in scenarios:
        params = make(name, "evasive")
        k_act, k_env = jax.random.split(jax.random.PRNGKey(0))
        acts = jax.pmap(_actions(params, num_envs // n_dev, steps))(jax.random.split(k_act, n_dev))
        keys = jax.random.split(k_env, n_dev)
        for mode in MODES:
            keep = mode == "kept"
            if world != "closed":
                from uavsearch.env.world import bind

                copies = world == "traced"
                fn = jax.pmap(lambda k, a, env, keep=keep, copies=copies: _rollout(env, keep, copies)(k, a),
                              in_axes=(0, 0, None))  # fmt: skip
                args = (keys, acts, bind(params))
            else:
                fn, args = jax.pmap(_rollout(params, keep)), (keys, acts)
            rates[name, mode] = _timer(fn, args, num_envs * steps)
    print("ready", flush=True)
    for line in sys.stdin:
        print(rates[tuple(line.split())](), flush=True)


def jaxmarl_worker(num_envs: int, steps: int) -> None:
    """Compile a pmapped rollout of JaxMARL's MPE simple_tag like `worker`'s (num_envs split over the devices,
    actions drawn before the clock, checksums of every step's rewards and observations), then answer each
    stdin line (ending in a mode of `MODES`) with a rate. Runs in an interpreter that has jaxmarl, so it imports
    nothing of this package."""
    import jax
    import jax.numpy as jnp
    from jaxmarl import make

    env = make("MPE_simple_tag_v3")
    n_dev = jax.local_device_count()
    per = num_envs // n_dev

    def actions(key):
        keys = jax.random.split(key, len(env.agents))
        return {a: jax.random.randint(k, (steps, per), 0, env.action_space(a).n) for a, k in zip(env.agents, keys)}

    def rollout(key, acts, keep):
        k_reset, k_run = jax.random.split(key)
        _, state = jax.vmap(env.reset)(jax.random.split(k_reset, per))

        def body(st, x):
            k, act = x
            obs, st, reward, _, _ = jax.vmap(env.step)(jax.random.split(k, per), st, act)
            return st, sum(jnp.sum(r) for r in reward.values()) + sum(jnp.sum(o) for o in obs.values())

        last, sums = jax.lax.scan(body, state, (jax.random.split(k_run, steps), acts))
        return (jnp.sum(sums), last) if keep else jnp.sum(sums)

    fns = {"kept": jax.pmap(lambda k, a: rollout(k, a, True)), "checksum": jax.pmap(lambda k, a: rollout(k, a, False))}
    args = (jax.random.split(jax.random.PRNGKey(0), n_dev), jax.pmap(actions)(jax.random.split(jax.random.PRNGKey(1), n_dev)))
    for fn in fns.values():
        jax.block_until_ready(fn(*args))
    print("ready", flush=True)
    for line in sys.stdin:  # one untimed call before each timed one, as env_throughput's timer
        fn = fns[line.split()[-1]]
        jax.block_until_ready(fn(*args))
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        print(num_envs * steps / (time.perf_counter() - t0), flush=True)


class Worker:
    """A worker process on one checkout; `rate(scenario)` times one call there."""

    def __init__(self, checkout: pathlib.Path, a, world: str = "closed", python: str = sys.executable,
                 role: str = "--worker"):  # fmt: skip
        env = dict(os.environ, PYTHONPATH=str(checkout), JAX_PLATFORMS="cpu")
        cmd = [python, str(pathlib.Path(__file__).resolve()), role, "--num-envs", str(a.num_envs),
               "--steps", str(a.steps), "--scenarios", *a.scenarios, "--world", world]  # fmt: skip
        if a.algos:
            cmd += ["--algos", *a.algos, "--train-steps", *map(str, a.train_steps), "--train-scenario", a.train_scenario]
        else:
            env["XLA_FLAGS"] = _xla_flags()
        self.proc = subprocess.Popen(cmd, cwd=checkout, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True)  # fmt: skip
        for line in self.proc.stdout:  # a library may print on import: wait for the worker's own word
            if line.strip() == "ready":
                break
        else:
            raise RuntimeError(f"the worker on {checkout} did not start")

    def rate(self, scenario: str) -> float:
        self.proc.stdin.write(scenario + "\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def _base_checkout(rev: str, given: str | None) -> pathlib.Path:
    """`bench.checkout.base_checkout` of this checkout, imported here: a worker imports the package of the
    checkout it times (or none, under JaxMARL's interpreter), so the module itself imports none."""
    sys.path.insert(0, str(ROOT))
    from uavsearch.bench.checkout import base_checkout

    return base_checkout(ROOT, rev, given)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="b57a243", help="the commit before the change")
    ap.add_argument("--base-dir", default=None, help="a checkout of --base (else a worktree under /tmp)")
    ap.add_argument("--scenarios", nargs="+", default=["S0", "S3", "S4"])
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--mpe-steps", type=int, default=10000)
    ap.add_argument("--out", default=None)
    ap.add_argument("--algos", nargs="*", default=[], help="time these algorithms' training instead")
    ap.add_argument("--train-steps", nargs="*", type=int, default=[], help="environment steps per call, one per algo")
    ap.add_argument("--train-scenario", default="S0", help="the scenario (or family:train) the trainings run on")
    ap.add_argument("--jaxmarl-python", default=None, help="an interpreter with jaxmarl: also time its MPE simple_tag")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--jaxmarl-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--world", choices=WORLDS, default="closed", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.algos and len(a.train_steps) != len(a.algos):
        ap.error(f"--train-steps needs one count per algorithm ({len(a.algos)}), got {len(a.train_steps)}")
    if a.jaxmarl_worker:
        return jaxmarl_worker(a.num_envs, a.steps)
    if a.worker:
        if a.algos:
            return train_worker(a.algos, dict(zip(a.algos, a.train_steps)), a.train_scenario)
        return worker(a.scenarios, a.num_envs, a.steps, a.world)
    if a.algos:
        return compare_training(a)
    t0 = time.perf_counter()
    workers = {"old": Worker(_base_checkout(a.base, a.base_dir), a), "new": Worker(ROOT, a),
               "new_traced": Worker(ROOT, a, "traced"), "new_traced_shared": Worker(ROOT, a, "traced_shared")}
    jaxmarl = Worker(ROOT, a, python=a.jaxmarl_python, role="--jaxmarl-worker") if a.jaxmarl_python else None
    sys.path.insert(0, str(ROOT))
    from uavsearch.bench.env_throughput import mpe2_timer
    from uavsearch.bench.report import emit, interleaved

    mpe = mpe2_timer(a.mpe_steps)
    timers = {(s, m, k): (lambda s=s, m=m, w=w: w.rate(f"{s} {m}")) for s in a.scenarios for m in MODES
              for k, w in workers.items()}  # fmt: skip
    baselines = {**({"mpe2": mpe} if mpe is not None else {}),
                 **({("jaxmarl", m): (lambda m=m: jaxmarl.rate(f"simple_tag {m}")) for m in MODES} if jaxmarl else {})}
    rates = interleaved({**timers, **baselines}, a.repeats)
    mpe_rates = rates.pop("mpe2", [])
    for w in [*workers.values(), *([jaxmarl] if jaxmarl else [])]:
        w.close()
    med = statistics.median

    def ratio(xs, ys):
        return med([x / y for x, y in zip(xs, ys)])

    out = {"scenarios": {}}
    for s in a.scenarios:
        out["scenarios"][s] = {}
        for m in MODES:
            r = {k: rates[s, m, k] for k in workers}
            row = {f"{k}_env_steps_per_s": med(v) for k, v in r.items()}
            row.update({f"{k}_over_old": ratio(r[k], r["old"]) for k in ("new", "new_traced", "new_traced_shared")})
            if mpe_rates:
                row.update({f"{k}_over_mpe2": ratio(r[k], mpe_rates) for k in ("old", "new_traced", "new_traced_shared")})
            if jaxmarl:
                row.update({f"{k}_over_jaxmarl": ratio(r[k], rates["jaxmarl", m])
                            for k in ("old", "new_traced", "new_traced_shared")})  # fmt: skip
            row["repeats"] = r
            out["scenarios"][s][m] = row
    out.update({
        "mpe2_env_steps_per_s": med(mpe_rates) if mpe_rates else None,
        "jaxmarl_env_steps_per_s": {m: med(rates["jaxmarl", m]) for m in MODES} if jaxmarl else None,
        "modes": {"kept": "the last state returned beside the checksum (what a training loop carries)",
                  "checksum": "the checksum of rewards and observations alone (XLA drops state fields they never read)"},
        "num_envs": a.num_envs, "steps": a.steps, "repeats": a.repeats, "base": a.base,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "xla_flags": _xla_flags(),
    })  # fmt: skip
    emit(out, "benchmarks/world_throughput.py", None, t0, False, a.out)


def compare_training(a) -> None:
    """Training steps per second of the old and the new code, interleaved, per algorithm."""
    t0 = time.perf_counter()
    workers = {"old": Worker(_base_checkout(a.base, a.base_dir), a), "new": Worker(ROOT, a)}
    sys.path.insert(0, str(ROOT))
    from uavsearch.bench.report import emit, interleaved

    rates = interleaved({(algo, k): (lambda algo=algo, w=w: w.rate(algo)) for algo in a.algos
                         for k, w in workers.items()}, a.repeats)  # fmt: skip
    for w in workers.values():
        w.close()
    med = statistics.median
    out = {"algos": {algo: {"old_steps_per_s": med(rates[algo, "old"]), "new_steps_per_s": med(rates[algo, "new"]),
                            "new_over_old": med([n / o for n, o in zip(rates[algo, "new"], rates[algo, "old"])]),
                            "steps_per_call": steps, "repeats": {k: rates[algo, k] for k in workers}}
                     for algo, steps in zip(a.algos, a.train_steps)},
           "repeats": a.repeats, "base": a.base, "scenario": a.train_scenario,
           "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}  # fmt: skip
    emit(out, "benchmarks/world_throughput.py", None, t0, False, a.out)


if __name__ == "__main__":
    main()
