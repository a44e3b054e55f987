"""benchmarks/step_profile.py's reading of a compiled program's source lines, on a program of known calls."""

from __future__ import annotations

import importlib.util
import inspect
from pathlib import Path

import jax
import jax.numpy as jnp

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "step_profile.py"


def _step_profile():
    spec = importlib.util.spec_from_file_location("step_profile", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # JAX is already imported: the script leaves XLA_FLAGS alone
    return module


def _inner(x):
    return jnp.sin(x)


def _outer(x):
    return _inner(x) * 3.0


def test_an_instructions_calls_are_read_innermost_first_and_its_site_skips_the_loop_files():
    sp = _step_profile()
    hlo = jax.jit(_outer).lower(jnp.ones(8)).compile().as_text()
    chains = sp.call_chains(hlo)
    line_of = {f.__name__: inspect.getsourcelines(f)[1] + 1 for f in (_inner, _outer)}  # each one's return line
    sine = [c for c in chains.values() if c and c[0][1] == "_inner"]
    assert sine, chains
    assert sine[0][:2] == [("test_step_profile.py", "_inner", line_of["_inner"]),
                           ("test_step_profile.py", "_outer", line_of["_outer"])]  # fmt: skip
    sites, _ = sp.kernel_sites(hlo)
    assert f"test_step_profile.py:_inner:{line_of['_inner']}" in sites.values()
    assert sp._site([("batched.py", "_scan", 30), ("core.py", "step", 9)]) == "core.py:step:9"
    assert sp._site([("batched.py", "_scan", 30)]) == ""


def test_imported_where_jax_runs_it_leaves_the_xla_flags_alone(monkeypatch):
    import os

    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=false")
    sp = _step_profile()
    assert not sp.SETS_FLAGS and os.environ["XLA_FLAGS"] == "--xla_cpu_enable_fast_math=false"
