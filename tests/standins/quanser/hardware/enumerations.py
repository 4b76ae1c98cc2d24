"""Stand-in for ``quanser.hardware.enumerations`` (tests only)."""


class BufferOverflowMode:
    ERROR_ON_OVERFLOW = 0
    OVERWRITE_ON_OVERFLOW = 1
    DISCARD_ON_OVERFLOW = 2
    WAIT_ON_OVERFLOW = 3
    SYNCHRONIZED = 4
