"""One sea state from both wave estimators, ``/waves/sea_state``.

:mod:`.params` (settings, standard library only), :mod:`.results` (the sea state and one
source's figures), :mod:`.sources` (each source's sigmas from its own uncertainty, the GPS
ambiguities the motion-RAO estimate decides), :mod:`.fusion` (the inverse-variance fusion:
:func:`fuse_sea_state`, the sans-I/O :class:`SeaStateFuser`). The public names are importable
from here; they load on first use (``__init__.pyi`` lists them), so that importing the
parameters loads no NumPy.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach_stub(__name__, __file__)
