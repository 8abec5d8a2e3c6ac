"""Registering the models imports no torch: importing contactplan and loading every built-in stays cheap."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_load_all_registers_the_models_without_importing_torch():
    code = (
        "import sys, contactplan, contactplan.plugins as p\n"
        "p.load_all()\n"
        "from contactplan.registry import MODELS\n"
        "assert {'policy_value', 'feasibility'} <= set(MODELS.names()), MODELS.names()\n"
        "heavy = sorted(m for m in ('torch', 'lightning', 'torchinfo') if m in sys.modules)\n"
        "assert not heavy, heavy\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
