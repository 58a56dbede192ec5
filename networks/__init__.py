"""Networks for SUMO: generated corridors (plain XML, cached netconvert builds), user networks,
and the track databases derived from either.

The default corridor is the dissertation's LRT example (Thurston, §4.2: 15 miles with a station
each mile; §3.2 and Appendix C: 50 mph maximum authorised speed).
"""

from networks.build import BuiltNetwork, build_network, default_corridor
from networks.lrt import CorridorSpec, PlainXml, write_plain_xml
from networks.trackdb import track_database
from networks.user import UserDirection, UserLine, load_user_line, user_network

__all__ = [
    "BuiltNetwork",
    "CorridorSpec",
    "PlainXml",
    "UserDirection",
    "UserLine",
    "build_network",
    "default_corridor",
    "load_user_line",
    "track_database",
    "user_network",
    "write_plain_xml",
]
