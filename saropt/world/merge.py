"""Merging nested mappings: the one rule for profiles, study overrides and option presets."""

from __future__ import annotations

import copy

__all__ = ["deep_merge"]


def deep_merge(base: dict, over: dict) -> dict:
    """A new mapping: ``base`` updated by ``over``; where both hold a mapping under a key they
    merge key by key, anything else in ``over`` replaces.  Neither argument is changed, and
    the result shares no mutable value with them."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out
