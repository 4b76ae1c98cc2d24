"""Stand-in for Quanser's SDK package (tests only; the real one comes with Quanser's installers)."""
