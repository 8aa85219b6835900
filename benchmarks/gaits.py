"""Named gaits on the commands that walk (``bench energy --gaits``, ``bench closed-loop
--gaits``, ``reproduce --gait``, ``bench timing --gait``, a sweep grid's ``gait``): each is
checked against the config before any work, and a row names a config walked in one as
:attr:`dynamics.Config.name` does, ``LABEL/GAIT``.

A named gait is one :func:`dynamics.config.gait_names` lists (``[gaits.NAME]`` tables, and
for a URDF robot every derived gait: stand, wave, trot, pace, bound), or :data:`OWN_GAIT`,
the config as it loads without one (its ``[gait]``; a URDF robot's wave walk).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from footforce import dynamics
from footforce.dynamics.config import gait_names
from footforce.errors import ConfigError

#: the gait of a config loaded without a name (its ``[gait]``; closed_loop.csv's ``gait`` column)
OWN_GAIT = "default"


def check_gaits(config: str | Path, gaits: Sequence[str]) -> list[str]:
    """``gaits`` as a list if each is a named gait of the preset or file ``config`` (or
    :data:`OWN_GAIT`), else a ConfigError naming the config, the gait and the gaits it has.
    Reads the config's TOML files only (no robot is built): a check before any work."""
    named = gait_names(config)
    for gait in gaits:
        if gait != OWN_GAIT and gait not in named:
            raise ConfigError(f"config {str(config)!r} has no gait {gait!r}; it has {named + [OWN_GAIT]}")
    return list(gaits)


def gait_label(label: str, gait: str | None) -> str:
    """How a row names ``label`` (a config as given) walked in ``gait``: ``LABEL/GAIT``, as
    :attr:`dynamics.Config.name`; ``label`` itself for None or :data:`OWN_GAIT`."""
    return label if gait in (None, OWN_GAIT) else f"{label}/{gait}"


def load_in_gait(config: str | Path, gait: str | None, **options) -> dynamics.Config:
    """:func:`dynamics.load_config` of ``config`` in ``gait`` (None or :data:`OWN_GAIT`:
    without a name); ``options`` are load_config's."""
    return dynamics.load_config(config, gait=None if gait in (None, OWN_GAIT) else gait, **options)
