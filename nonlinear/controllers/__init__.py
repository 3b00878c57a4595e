"""The nonlinear controllers: computed-torque PD, ESO-FT (ref [13]) and PT-ADP (the paper).

:mod:`nonlinear.controllers.base` defines the interface every controller implements; the
registry of all methods, nonlinear and linear, is :mod:`hmv.registry`.
"""
