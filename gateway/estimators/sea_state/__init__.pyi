# The public names of the package, loaded on first use (lazy_loader.attach_stub reads
# this file at run time; mypy reads it for the types).
from .fusion import SeaStateFuser as SeaStateFuser
from .fusion import fuse_sea_state as fuse_sea_state
from .fusion import inverse_variance as inverse_variance
from .params import SeaStateParams as SeaStateParams
from .results import SOURCES as SOURCES
from .results import SeaState as SeaState
from .results import SourceFigures as SourceFigures
from .sources import GpsReading as GpsReading
from .sources import gps_figures as gps_figures
from .sources import motion_figures as motion_figures
from .sources import resolve_gps as resolve_gps
from .sources import welch_dof as welch_dof
