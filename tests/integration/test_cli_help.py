"""`python -m contactplan --help` lists every group and option; the CLI imports nothing heavy."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from conftest import REPO

from hydra_plugins.contactplan_searchpath.searchpath import plugin_conf_dirs

HEAVY = ("torch", "pybullet", "mujoco", "lightning", "pytorch_lightning", "wandb")


def _groups() -> dict[str, set[str]]:
    groups: dict[str, set[str]] = {}
    for root in [REPO / "conf", *(conf for _, conf in plugin_conf_dirs())]:
        for group_dir in (p for p in root.iterdir() if p.is_dir() and p.name != "hydra"):
            groups.setdefault(group_dir.name, set()).update(p.stem for p in group_dir.glob("*.yaml"))
    return {group: opts for group, opts in groups.items() if opts}  # Hydra lists no empty group


def _help() -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "contactplan", "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_help_lists_every_group_and_option_and_the_usage():
    proc = _help()
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    for usage in ("python -m contactplan", "+experiment=", "--multirun", "+sweep="):
        assert usage in out
    for group, opts in _groups().items():
        assert f"{group}:" in out, f"group {group} missing from --help"
        for opt in opts:
            assert opt in out, f"option {group}/{opt} missing from --help"


def test_help_imports_no_heavy_package():
    proc = _help()
    assert proc.returncode == 0
    imported = {line.split("|")[-1].strip().split(".")[0] for line in proc.stderr.splitlines() if "|" in line}
    assert not imported & set(HEAVY), sorted(imported & set(HEAVY))


def test_importing_contactplan_imports_no_heavy_package():
    code = textwrap.dedent(
        f"""
        import sys
        import contactplan, contactplan.registry, contactplan.plugins, contactplan.loggers.none
        import contactplan.__main__, contactplan.problems.base
        import hydra_plugins.contactplan_searchpath.searchpath
        print(sorted(m for m in {HEAVY!r} if m in sys.modules))
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout


def test_cfg_job_prints_the_composed_config():
    cmd = [sys.executable, "-m", "contactplan", "--cfg", "job"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "seed: 0" in proc.stdout and "logger:" in proc.stdout
