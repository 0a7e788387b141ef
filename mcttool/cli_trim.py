"""Sub-commands ``trim``, ``linearize``, ``simulate`` and ``study`` (registered by cli_plant)."""

from __future__ import annotations


def register(sub) -> None:
    """Add the trim/linearize/simulate/study sub-commands."""
    return None
