"""The names of a drag's channels: the columns of ``series.csv`` and ``fast.csv`` that
``inputs/drag.in`` writes and more than one part of the package reads (the run readers, the
events, the archive, the diagnosis's recordings and simulated drags).

The deck is where the names come from (its ``variable series index ...`` list and the title
of its ``fix fast``); tests/python/test_schema.py checks every name here against it.
"""
from __future__ import annotations

TIME = "time_s"  #: time since the drag's start [s]
TETHER_X = "tether_x_m"  #: the tether point's x (the spring's far end) [m]
INTRUDER_X = "intruder_x_m"  #: the intruder's centre, x [m]
INTRUDER_Z = "intruder_z_m"  #: the intruder's centre, z [m]
INTRUDER_VX = "intruder_vx_m_s"  #: the intruder's velocity along the drag [m/s]
TENSION = "tension_N"  #: the spring's tension T [N]
SPIN = "intruder_wy_rad_s"  #: the intruder's spin about y, the axis it rolls about [rad/s]

#: fast.csv: the spring's channels at the events' rate (drag.in's ``fix fast``), in its order
FAST_COLUMNS = (TIME, TETHER_X, INTRUDER_X, INTRUDER_VX, TENSION)
#: what makes a CSV a drag's series (or a load-cell recording): time and tension
TENSION_TRACE = (TIME, TENSION)
#: the positions a recording may hold besides the tension, both or neither
POSITIONS = (TETHER_X, INTRUDER_X)
