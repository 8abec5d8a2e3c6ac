"""Contact modes of two fingers on five surfaces and the rules for moving from one mode to the next."""

from __future__ import annotations

from functools import cache
from itertools import product

FREE = -1
Mode = tuple[int, ...]


@cache
def all_modes(n_fingers: int = 2, n_surfaces: int = 5) -> tuple[Mode, ...]:
    """Every assignment of each finger to FREE or a surface, none shared: 31 for 2 fingers on 5 surfaces."""
    modes = []
    for mode in product(range(FREE, n_surfaces), repeat=n_fingers):
        used = [s for s in mode if s != FREE]
        if len(used) == len(set(used)):
            modes.append(mode)
    return tuple(modes)


def transition_allowed(prev: Mode, nxt: Mode, *, can_break: bool) -> bool:
    """The rules of Appendix A for the mode change at a segment boundary.

    At most one finger changes; a finger in contact stays or breaks (never jumps to another surface);
    a free finger may land on any surface the other finger does not hold; breaking needs
    ``can_break`` (zero desired acceleration at the first step of the new segment).
    """
    changed = [i for i, (a, b) in enumerate(zip(prev, nxt, strict=True)) if a != b]
    if len(changed) > 1:
        return False
    if not changed:
        return True
    a, b = prev[changed[0]], nxt[changed[0]]
    if a != FREE:
        return b == FREE and can_break
    return True


@cache
def successors(prev: Mode, can_break: bool, n_surfaces: int = 5) -> tuple[Mode, ...]:
    """The modes that may follow ``prev``, in a fixed order."""
    return tuple(
        m for m in all_modes(len(prev), n_surfaces) if transition_allowed(prev, m, can_break=can_break)
    )
