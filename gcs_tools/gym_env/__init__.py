"""Gymnasium environments on the real autopilot and simulator session (docs/gym.md). Importing
this package registers the ids (``gymnasium.make('difftraj_sitl/Hover-v0')``, or without the
import ``gymnasium.make('gcs_tools.gym_env:difftraj_sitl/Hover-v0')``). Needs the ``gym`` extra."""

from __future__ import annotations

import gymnasium

ENTRY_POINT = "gcs_tools.gym_env.env:SitlEnv"
IDS = {"difftraj_sitl/Hover-v0": {"task": "hover"}, "difftraj_sitl/Track-v0": {"task": "circle"}}

for _id, _kwargs in IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(_id, entry_point=ENTRY_POINT, kwargs=_kwargs)
