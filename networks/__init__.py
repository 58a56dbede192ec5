"""Corridor networks for SUMO: plain-XML generation, cached netconvert builds, track databases.

The default corridor is the dissertation's LRT example (Thurston, §4.2: 15 miles with a station
each mile; §3.2 and Appendix C: 50 mph maximum authorised speed).
"""

from networks.build import BuiltNetwork, build_network, default_corridor
from networks.lrt import CorridorSpec, PlainXml, write_plain_xml
from networks.trackdb import track_database

__all__ = [
    "BuiltNetwork",
    "CorridorSpec",
    "PlainXml",
    "build_network",
    "default_corridor",
    "track_database",
    "write_plain_xml",
]
