"""The LRT corridor variants the network tests build, and their golden numbers and tolerances.

Golden numbers are the dissertation's LRT example (Thurston §4.2: 15 miles, a station each mile;
§3.2 / Appendix C: 50 mph MAS = 22.352 m/s).  Imported as a plain module by
test_network_generation, test_network_build and test_network_sumo.
"""

from __future__ import annotations

import dataclasses
import hashlib

from networks.build import default_corridor
from networks.lrt import STARTER_SIGNAL_OFFSET_M, CorridorSpec, plain_xml_texts

MILE_M = 1609.344  # station spacing, §4.2
MAS_MPS = 22.352  # 50 mph, §3.2
SPACING_TOL_M = 0.5  # a 0.1 m internal lane per junction
ODOMETER_TOL_M = 0.01  # measured agreement: ~1e-11 m
JUNCTION_LANE_M = 0.1  # SUMO's internal lane at a junction of two straight edges
QUARTER_MILE_BLOCKS = dataclasses.replace(default_corridor(), block_length_m=MILE_M / 4)
SBD_BLOCK_M = 1077.1885  # quickstart 3-aspect block: worst-case IEEE 1698 SBD at the MAS (runspec)
SBD_BLOCKS = dataclasses.replace(default_corridor(), block_length_m=SBD_BLOCK_M)
# the third signal stands on Station 2 (up) / Station 15 (down), 1609.344 m after the first station
SIGNAL_OFFSETS_M = (0.0, 700.0, MILE_M - STARTER_SIGNAL_OFFSET_M, 4000.0)
LISTED_SIGNALS = dataclasses.replace(default_corridor(), signal_offsets_m=SIGNAL_OFFSETS_M)
# 1 % up from Station 1 to Station 2, level beyond (chainage, elevation)
GRADED_SIGNALLED = dataclasses.replace(
    QUARTER_MILE_BLOCKS, elevation_profile_m=((0.0, 0.0), (MILE_M, 0.01 * MILE_M))
)


def xml_digest(spec: CorridorSpec) -> str:
    """A digest of a corridor's generated plain XML and routes (unchanged-output checks)."""
    texts, routes = plain_xml_texts(spec)
    digest = hashlib.sha256()
    for key in sorted(texts):
        digest.update(f"{key}\0{texts[key]}\0".encode())
    digest.update(repr(sorted(routes.items())).encode())
    return digest.hexdigest()[:16]
