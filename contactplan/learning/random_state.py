"""The global random generators kept in a training checkpoint: a resumed fit is the uninterrupted one."""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch
from lightning.pytorch.callbacks import Callback


class RandomState(Callback):
    """Saves torch's, NumPy's and Python's global generator states with each checkpoint and restores them
    when a fit resumes from one. Lightning restores the model, optimiser, schedulers, loops and callbacks,
    not these, and the objectives draw from them (the diffusion loss its noise and steps, a shuffling
    DataLoader its order): without them a resumed run trains on other draws than the uninterrupted one."""

    def state_dict(self) -> dict[str, Any]:
        # tensors and plain Python values only: a checkpoint loads with torch.load(weights_only=True)
        kind, keys, pos, has_gauss, gauss = np.random.get_state()
        numpy_state = [kind, torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss), float(gauss)]
        return {"torch": torch.get_rng_state(), "numpy": numpy_state, "python": random.getstate()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        torch.set_rng_state(state_dict["torch"])
        kind, keys, pos, has_gauss, gauss = state_dict["numpy"]
        np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))
        random.setstate(state_dict["python"])
