"""Shared test set-up: one thread per process, a CLI runner, the toy problem on sys.path."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))  # `import toy_problem` from any test folder


def pytest_configure(config: pytest.Config) -> None:
    # The YAML options start from the components' typed configs in Hydra's ConfigStore (as the CLI does
    # before composing): tests that compose configs need them there.
    from contactplan import plugins
    from contactplan.config import register_schemas

    plugins.load_all()
    register_schemas()


def pytest_runtest_setup(item: pytest.Item) -> None:
    # On 2 cores torch's default thread pool slows small models 10-50x; only touch torch if already loaded.
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


@dataclass
class CliRun:
    """A finished ``python -m contactplan`` subprocess."""

    returncode: int
    stdout: str
    stderr: str
    run_dir: Path

    @property
    def metrics(self) -> dict[str, float]:
        return json.loads((self.run_dir / "metrics.json").read_text())


def run_contactplan(
    *overrides: str,
    run_dir: Path,
    env: dict[str, str] | None = None,
    check: bool = True,
    timeout: float = 600,
) -> CliRun:
    """Run the CLI in a subprocess, in ``run_dir`` and with ``logger=none`` unless overridden."""
    args = list(overrides)
    if not any(a.startswith(("hydra.run.dir=", "--")) for a in args):
        args.insert(0, f"hydra.run.dir={run_dir}")
    if not any(a.lstrip("+~").startswith("logger") for a in args) and "--help" not in args:
        args.insert(0, "logger=none")
    full_env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    full_env.update({"OMP_NUM_THREADS": "1", "WANDB_MODE": "offline", **(env or {})})
    proc = subprocess.run(
        [sys.executable, "-m", "contactplan", *args],
        cwd=REPO,
        env=full_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    result = CliRun(proc.returncode, proc.stdout, proc.stderr, run_dir)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"contactplan {' '.join(args)} exited {proc.returncode}\n"
            f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}"
        )
    return result


@pytest.fixture
def cli(tmp_path: Path):
    """``cli("k=v", ...)``: ``python -m contactplan`` with ``hydra.run.dir=<tmp>`` and ``logger=none``."""

    def run(*overrides: str, **kwargs) -> CliRun:
        return run_contactplan(*overrides, run_dir=tmp_path / "run", **kwargs)

    return run
