"""Alias of :mod:`gcs_tools.runners.inprocess`, where the in-process runner lives since issue 24
(the same module object, so that code importing or patching ``gcs_tools.inprocess`` keeps working)."""

import sys

from gcs_tools.runners import inprocess as _runner

sys.modules[__name__] = _runner
