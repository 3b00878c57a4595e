"""Analysis: what a design or a gridded LPV system does, without designing anything.

Fine-grid verification, H-infinity norms, margins and loops at a frozen sweep, rate-bounded
induced-L2 bounds, switching certificates, LPV simulation and the re-checks of stored designs.
"""
