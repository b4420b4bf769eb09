"""Alias of :mod:`gcs_tools.runners.plan`, where the scenario plan lives since issue 24 (the same
module object)."""

import sys

from gcs_tools.runners import plan as _plan

sys.modules[__name__] = _plan
