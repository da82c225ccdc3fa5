"""The co-simulation core: the component protocol, the master, FMU import and export, system
files, specs and observers.

``component`` (the protocol, port types and the one conversion of values by type),
``master`` (owns time), ``algorithms`` (the Jacobi and Gauss-Seidel stepping schemes),
``ordering`` (data-flow order, algebraic loops), ``run_result``, ``observers``, ``spec``,
``system`` (TOML system files), ``fmu`` with ``fmu_archive``, ``fmu_status`` and
``fmu_calls`` (FMUs as components), ``export`` (FMUs of native components).

Nothing here knows the robot or the controllers; plug-ins reach it through a resolver that
the caller passes in.
"""
