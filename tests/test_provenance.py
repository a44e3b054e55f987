"""The recorded commit is that of the checkout holding the code, whatever the working directory; the recorded
machine names the host key that decides XLA's code, and the library versions are the installed ones."""

import os
import subprocess

import jax

from uavsearch.compiled import host_key
from uavsearch.provenance import PACKAGE_DIR, git_commit, libraries, machine, stamp, unchanged_since


def _git(repo, *args):
    return subprocess.check_output(["git", "-C", str(repo), *args], text=True).strip()


def test_commit_of_a_given_checkout_and_its_dirty_mark(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "a.txt").write_text("one\n")
    _git(repo, "add", "a.txt")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    assert git_commit(repo) == _git(repo, "rev-parse", "--short", "HEAD")
    (repo / "a.txt").write_text("two\n")
    assert git_commit(repo) == _git(repo, "rev-parse", "--short", "HEAD") + "+dirty"


def test_unchanged_since_a_commit_committed_or_not(tmp_path):
    repo = tmp_path / "repo"
    (repo / "code").mkdir(parents=True)
    _git(repo, "init", "-q")
    commit = lambda m: _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", m)  # noqa: E731
    (repo / "code" / "a.py").write_text("one\n")
    (repo / "b.txt").write_text("one\n")
    _git(repo, "add", ".")
    commit("one")
    first = git_commit(repo)
    assert unchanged_since(first, [repo / "code", repo / "b.txt"], repo)
    (repo / "code" / "a.py").write_text("two\n")  # not committed
    assert not unchanged_since(first, [repo / "code"], repo) and unchanged_since(first, [repo / "b.txt"], repo)
    commit("two")
    assert not unchanged_since(first, [repo / "code"], repo) and unchanged_since(git_commit(repo), [repo / "code"], repo)
    assert not unchanged_since(first + "+dirty", [repo / "b.txt"], repo) and not unchanged_since("unknown", [repo], repo)
    assert not unchanged_since(first, [tmp_path / "elsewhere"], repo)  # outside the checkout
    (repo / "runs").mkdir()
    (repo / "runs" / "c.txt").write_text("not tracked\n")
    assert not unchanged_since(git_commit(repo), [repo / "runs"], repo)  # nothing git could vouch for


def test_outside_a_checkout_is_unknown(tmp_path):
    assert git_commit(tmp_path) == "unknown"


def test_default_is_the_imported_package_not_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not a checkout: a commit read from here would be 'unknown'
    expected = subprocess.run(["git", "-C", str(PACKAGE_DIR), "rev-parse", "--short", "HEAD"], text=True,
                              capture_output=True)
    if expected.returncode != 0:
        assert git_commit() == "unknown"
    else:
        assert git_commit().split("+")[0] == expected.stdout.strip()


def test_the_machine_names_its_cores_and_host_key():
    described = machine()
    assert f", host {host_key()}" in described and f", {os.cpu_count()} cores, " in described


def test_the_stamp_holds_the_machine_and_the_installed_versions(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_fast_math=false")
    assert machine().endswith(", XLA_FLAGS=--xla_cpu_enable_fast_math=false")
    versions = libraries()
    assert versions["jax"] == jax.__version__ and set(versions) >= {"jaxlib", "flax", "optax", "numpy", "flashbax"}
    assert stamp("eval_") == {"eval_machine": machine(), "eval_libraries": versions}
