"""Synthesis: the LMI and Riccati designs of the scheduled controllers.

State feedback by LMIs (ref [9] regional, rate-bounded ``pdlf``), gain-scheduled LQR and
rate-bounded output feedback on a grid; each returns a design with its certificate.
"""
