"""Many episodes in one vmapped, jitted rollout; each episode is frozen once it ends.

Shape legend: E episodes, T = max_steps, N searchers.
"""

from __future__ import annotations

import dataclasses
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from uavsearch import stored
from uavsearch.policy import Policy
from uavsearch.env.core import reset, step_env
from uavsearch.env.state import FOCUSED, EnvState
from uavsearch.env.world import as_env


class EpisodeRecord(NamedTuple):
    """Per-episode outcome; every field is [E] after a batched rollout."""

    ret: jax.Array  # return (sum of team rewards)
    success: jax.Array  # bool
    collision: jax.Array  # bool, obstacle or searcher-searcher
    departure: jax.Array  # bool
    length: jax.Array  # int32 steps taken
    first_seen: jax.Array  # int32 step of the first detection, -1 if never
    lost_steps: jax.Array  # int32 steps unseen after the first detection (all losses, the open one included)
    losses: jax.Array  # int32 number of losses
    open_loss_steps: jax.Array  # int32 steps of a loss still unresolved at the episode's end (0 if none)
    focused_steps: jax.Array  # int32 steps that ended in the focused phase


class Trajectory(NamedTuple):
    """One step of a recorded episode, stacked over time: leaves are [T, ...]."""

    state: EnvState
    reward: jax.Array
    done: jax.Array


def _episode(key: jax.Array, policy: Policy, params, record: bool):
    """Run one episode to its end (at most max_steps); optionally keep the trajectory."""
    k_reset, k_init, k_loop = jax.random.split(key, 3)
    obs, state = reset(k_reset, params)
    carry0 = (obs, state, policy.init(k_init), jnp.array(False), jnp.array(False), jnp.array(False), jnp.array(False),
              jnp.int32(0))  # fmt: skip

    def body(carry, k):
        obs, state, pc, done, success, collision, departure, focused = carry
        k_act, k_env = jax.random.split(k)
        actions, pc2 = policy.act(k_act, obs, pc)
        obs2, state2, reward, term, trunc, info = step_env(k_env, state, actions, params)
        keep = lambda new, old: jax.tree.map(lambda a, b: jnp.where(done, b, a), new, old)  # noqa: E731
        out = (
            keep(obs2, obs), keep(state2, state), keep(pc2, pc), done | term | trunc,
            success | (~done & info["success"]), collision | (~done & info["collision"]),
            departure | (~done & info["departure"]), focused + (~done & (state2.phase == FOCUSED)).astype(jnp.int32),
        )  # fmt: skip
        traj = Trajectory(out[1], jnp.where(done, 0.0, reward), out[3]) if record else None
        return out, traj

    final, traj = jax.lax.scan(body, carry0, jax.random.split(k_loop, params.max_steps))
    _, s, _, _, success, collision, departure, focused = final
    rec = EpisodeRecord(s.ret, success, collision, departure, s.t, s.first_seen, s.lost_total, s.losses, s.lost_steps,
                        focused)  # fmt: skip
    return rec, (state, traj)


@partial(jax.jit, static_argnums=(1, 3))
def _evaluate(key, policy, params, n_episodes):
    """Jitted batch of episodes (the policy static, the world traced)."""
    recs, _ = jax.vmap(lambda k: _episode(k, policy, params, False))(jax.random.split(key, n_episodes))
    return recs


def evaluate(key: jax.Array, policy: Policy, params, n_episodes: int) -> EpisodeRecord:
    """Records of `n_episodes` independent episodes ([E] fields), one vmapped rollout.

    params: EnvParams or an Env; the world is an argument of the program, so a policy that does not
    hold its world evaluates every world of one spec with one compiled program."""
    return _evaluate(key, policy, as_env(params), n_episodes)


@partial(jax.jit, static_argnums=(1, 4))
def _evaluate_in(key, build, weights, params, n_episodes):
    """Jitted batch of episodes of the policy build(weights, params)."""
    return _evaluate.__wrapped__(key, build(weights, params), params, n_episodes)


def evaluate_in(key: jax.Array, build, weights, params, n_episodes: int) -> EpisodeRecord:
    """Like `evaluate` for the policy build(weights, env), built inside the program.

    `build` is static (hashable) and both weights and the world traced: one compiled program per
    spec evaluates every world and every checkpoint of a config (`registry.resolve_builder` makes one); where a
    command keeps programs (`stored`), a later call runs the compiled one it kept."""
    return stored.call(_evaluate_in, (key, build, weights, as_env(params), n_episodes), static_argnums=(1, 4))


@partial(jax.jit, static_argnums=(1, 4))
def _evaluate_many(key, build, weights, envs, n_episodes):
    """Jitted `evaluate_many`."""

    def one(k, env):
        return _episode(k, build(weights, env), env, False)[0]

    return jax.vmap(one)(jax.random.split(key, n_episodes), envs)


WORLD_STREAM = 0x3F1D  # folded into the key: a family's world draws apart from the episodes' own keys


def family_worlds(key: jax.Array, family, split: str, params, n_episodes: int):
    """The worlds (an Env with a leading [E] axis on the world's leaves) that `evaluate_family` flies under `key`:
    fresh training draws, or the held-out worlds in turn; `params` the rules every world shares."""
    from uavsearch.env import worlds

    seeds = worlds.split_seeds(split, jax.random.fold_in(key, WORLD_STREAM), n_episodes)
    return worlds.draw_many(seeds, family, family.env(params))


def evaluate_family(key: jax.Array, build, weights, family, split: str, params, n_episodes: int) -> EpisodeRecord:
    """Like `evaluate_in` with each episode in a world of a family's split (`env/worlds.py`, `family_worlds`);
    `params` the rules every world shares (`Family.base`, or adjusted)."""
    return evaluate_many(key, build, weights, family_worlds(key, family, split, params, n_episodes), n_episodes)


def evaluate_many(key: jax.Array, build, weights, envs, n_episodes: int) -> EpisodeRecord:
    """Like `evaluate_in` with one world per episode: `envs` an Env whose world leaves have a leading [E] axis."""
    return stored.call(_evaluate_many, (key, build, weights, envs, n_episodes), static_argnums=(1, 4))


@dataclasses.dataclass(frozen=True)
class Built:
    """A hashable builder (weights, world) -> Policy from a function of one of the two: `make(world)` for a
    scripted policy (the heuristic, random: `scripted`), `make(weights)` for one that holds its own world."""

    make: Any
    of: str  # "world" or "weights"

    def __call__(self, weights, params) -> Policy:
        """The policy `make` builds from its argument."""
        return self.make(params if self.of == "world" else weights)


def scripted(make) -> Built:
    """The builder of a policy made from its world alone, make(env)."""
    return Built(make, "world")


def evaluate_weights(key: jax.Array, make_policy, weights, params, n_episodes: int, family=None) -> EpisodeRecord:
    """Like `evaluate` for a policy built as make_policy(weights) inside the jit; with `family` ((Family, split),
    `env.worlds.parse`) each episode in a world of that split, `params` the rules they share (`evaluate_family`).

    `make_policy` is static (hashable) and `weights` traced, so evaluating new weights during
    training does not recompile; a builder that can act in any world (`TeamPolicy.world_builder`) is
    built in the traced one, so every world of a spec shares the program too (the same numbers).
    """
    world_builder = getattr(make_policy, "world_builder", None)
    build = world_builder() if world_builder is not None else Built(make_policy, "weights")
    if family is not None:
        return evaluate_family(key, build, weights, *family, params, n_episodes)
    return evaluate_in(key, build, weights, params, n_episodes)


@partial(jax.jit, static_argnums=(1, 4, 5))
def _record_in(key, build, weights, params, n_episodes, batched):
    """Jitted `record_in`."""
    keys = jax.random.split(key, n_episodes)
    if batched:
        return jax.vmap(lambda k, env: _episode(k, build(weights, env), env, True))(keys, params)
    policy = build(weights, params)
    return jax.vmap(lambda k: _episode(k, policy, params, True))(keys)


def record_in(key: jax.Array, build, weights, params, n_episodes: int, batched: bool = False):
    """(records, (initial states, trajectories)) of `n_episodes` episodes like `evaluate_in`'s, every step kept;
    `batched`: one world per episode (an Env whose world leaves have a leading [E] axis, like `evaluate_many`'s)."""
    return _record_in(key, build, weights, params if batched else as_env(params), n_episodes, batched)


@partial(jax.jit, static_argnums=1)
def _record_episode(key: jax.Array, policy: Policy, params):
    """Jitted `record_episode`."""
    rec, (s0, traj) = _episode(key, policy, params, True)
    return rec, s0, traj


def record_episode(key: jax.Array, policy: Policy, params):
    """(record, initial state, trajectory) of one episode, for rendering."""
    return _record_episode(key, policy, as_env(params))
