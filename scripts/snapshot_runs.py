"""Keep the resumable state of long runs on a git branch, so that a machine restart that keeps only the repository
loses no finished stage: runs/'s small files (studies, configs, JSON, logs, models and replay buffers — of a
run's checkpoints only the newest) as the one commit of the branch `runs-state` (replaced at each snapshot, no
history kept; the replaced snapshots' objects pruned once 15 min old), and back.

    python scripts/snapshot_runs.py save [--under runs/leaderboard]   # runs/ → branch runs-state
    python scripts/snapshot_runs.py restore                           # branch runs-state → runs/ (never overwrites)

A machine restart on these machines rebuilds the repository from what its checkouts hold — the branch the main checkout
is on and the HEAD of every worktree — and drops other branches: the snapshot is therefore also checked out in a
worktree of its own, `../runs-state` beside the checkout (`--keeper`), whose HEAD keeps it; `restore` reads the branch
or, when the branch is gone, that worktree's HEAD.

A study's SQLite file is copied with SQLite's backup API (a consistent copy while the study writes to it). The working
tree and the index of the checkout are not touched (a temporary index is used)."""

from __future__ import annotations

import argparse
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import tempfile

BRANCH = "runs-state"
KEEP = (".json", ".yaml", ".db", ".log", ".csv", ".txt", ".png", ".zip", ".pkl")
LIMIT = 40 * 2**20  # bytes: a bigger file (a long run's replay buffer, a video) is left out
STEPS = re.compile(r"_(\d+)_steps\.")


def _newest_checkpoint(files: list[str]) -> list[str]:
    """Of a checkpoints/ directory's files (rl_model[_kind]_<steps>_steps.<ext>), those of the newest steps."""
    steps = [int(m.group(1)) for m in map(STEPS.search, files) if m]
    return [f for f in files if (m := STEPS.search(f)) is None or int(m.group(1)) == max(steps)]


def _git(*args, env=None, cwd=None) -> str:
    done = subprocess.run(["git", *args], check=True, text=True, env=env, cwd=cwd, stdout=subprocess.PIPE)
    return (done.stdout or "").strip()


def _keep(commit: str, keeper: str) -> None:
    """Check the snapshot out in the worktree `keeper` (created on first use), so that its HEAD holds the snapshot."""
    if os.path.isdir(keeper):
        _git("checkout", "-q", "--detach", "-f", commit, cwd=keeper)
        _git("clean", "-q", "-f", "-d", cwd=keeper)
    else:
        _git("worktree", "prune")
        _git("worktree", "add", "-q", "--detach", keeper, commit)


def _source(keeper: str) -> str:
    """The snapshot to restore: the branch, else the keeper worktree's HEAD (a restart dropped the branch)."""
    if subprocess.run(["git", "rev-parse", "-q", "--verify", f"refs/heads/{BRANCH}"], capture_output=True).returncode == 0:
        return BRANCH
    if os.path.isdir(keeper):
        head = _git("rev-parse", "HEAD", cwd=keeper)
        if _git("log", "-1", "--format=%s", head).startswith("runs snapshot"):
            return head
    sys.exit(f"snapshot: neither the branch {BRANCH} nor a snapshot checked out in {keeper}: nothing to restore")


def save(under: str, keeper: str) -> None:
    if not os.path.isdir(under):
        sys.exit(f"snapshot: {under} is not a directory")
    with tempfile.TemporaryDirectory() as tmp:
        stage = os.path.join(tmp, "tree")
        n = 0
        for root, _, files in os.walk(under):
            if os.path.basename(root) == "checkpoints":
                files = _newest_checkpoint(files)
            for name in files:
                src = os.path.join(root, name)
                if not name.endswith(KEEP) or os.path.getsize(src) > LIMIT:
                    continue
                dst = os.path.join(stage, src)
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                if name.endswith(".db"):
                    with sqlite3.connect(src) as a, sqlite3.connect(dst) as b:
                        a.backup(b)
                else:
                    shutil.copy2(src, dst)
                n += 1
        env = {**os.environ, "GIT_INDEX_FILE": os.path.join(tmp, "index"), "GIT_WORK_TREE": stage,
               "GIT_DIR": os.path.abspath(_git("rev-parse", "--git-common-dir"))}
        _git("add", "-f", "-A", ".", env=env, cwd=stage)
        tree = _git("write-tree", env=env)
        commit = _git("commit-tree", tree, "-m", f"runs snapshot of {under}: {n} files", env=env)
        _git("update-ref", f"refs/heads/{BRANCH}", commit)
    _keep(commit, keeper)
    # The snapshots it replaced are unreachable: their loose objects go (those younger than the expiry are kept, so an
    # object a commit is writing at the same moment is never taken).
    _git("prune", "--expire=15.minutes.ago")
    print(f"snapshot: {n} files of {under} → branch {BRANCH} ({commit[:8]})")


def restore(keeper: str) -> None:
    source = _source(keeper)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(f"git archive {source} | tar -x -C {tmp}", shell=True, check=True)
        n = skipped = 0
        for root, _, files in os.walk(tmp):
            for name in files:
                src = os.path.join(root, name)
                dst = os.path.relpath(src, tmp)
                if os.path.exists(dst):
                    skipped += 1
                    continue
                os.makedirs(os.path.dirname(dst), exist_ok=True)
                shutil.copy2(src, dst)
                n += 1
    print(f"snapshot: {n} files restored from {source[:12]} ({skipped} present, kept)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("save", "restore"))
    parser.add_argument("--under", default="runs/leaderboard", help="the directory to keep (default runs/leaderboard)")
    parser.add_argument("--keeper", default=None,
                        help="the worktree that holds the snapshot across a restart (default ../runs-state beside the checkout)")
    args = parser.parse_args()
    top = _git("rev-parse", "--show-toplevel")
    keeper = os.path.abspath(args.keeper or os.path.join(os.path.dirname(top), "runs-state"))
    os.chdir(top)
    save(args.under, keeper) if args.action == "save" else restore(keeper)


if __name__ == "__main__":
    main()
