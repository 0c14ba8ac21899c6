"""The official MOT17 protocols, re-exported from their core home :mod:`socialtrack_plugins.data.protocols`."""
from socialtrack_plugins.data.protocols import (  # noqa: F401
    BOTSORT_MOT17,
    BYTETRACK_MOT17,
    PROTOCOLS,
    Protocol,
    uavdt_protocol,
)

__all__ = ["BOTSORT_MOT17", "BYTETRACK_MOT17", "PROTOCOLS", "Protocol", "uavdt_protocol"]
