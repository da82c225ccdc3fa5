"""The co-simulation core: the component protocol, the master, FMU import and export, system
files, specs and observers.

Nothing here knows the robot or the controllers; plug-ins reach it through a resolver that
the caller passes in.
"""
