"""Deprecated path (one release of grace): this module moved to :mod:`consistnav_bt.engine.blackboard`.

Import from :mod:`consistnav_bt.leaves` instead. Importing ``consistnav_bt.blackboard`` warns
(``DeprecationWarning``); its names are the very same objects, so code written against the
old path keeps working. ``docs/architecture.md`` lists every old path and its new one.
"""

import importlib as _importlib
import sys as _sys
import warnings as _warnings

_warnings.warn("consistnav_bt.blackboard is deprecated and will be removed in the next release; "
               "import from consistnav_bt.leaves (its blackboard) instead", DeprecationWarning, stacklevel=2)
# the old name is the new module itself: same objects, same state, no copy to drift
_sys.modules[__name__] = _importlib.import_module("consistnav_bt.engine.blackboard")
